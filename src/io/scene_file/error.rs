//! Errors that point at the scene file: file, line, column, what was expected, and a hint.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// A problem with a scene file, located where possible.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneFileError {
    pub path: PathBuf,
    /// 1-based line and column (in characters) of the offending text.
    pub location: Option<(usize, usize)>,
    pub message: String,
    /// A suggestion such as "did you mean `radius`?".
    pub help: Option<String>,
    /// The offending line and the span under it to underline (character columns).
    /// Boxed to keep `Result<_, SceneFileError>` small on the happy path.
    snippet: Option<Box<(String, usize, usize)>>,
}

impl std::error::Error for SceneFileError {}

impl SceneFileError {
    /// An error with no place in the file (it cannot be read, say).
    pub fn unlocated(path: &Path, message: impl Into<String>) -> Self {
        Self {
            path: path.to_path_buf(),
            location: None,
            message: message.into(),
            help: None,
            snippet: None,
        }
    }

    /// An error at byte range `span` of `source`.
    pub fn at(path: &Path, source: &str, span: Range<usize>, message: impl Into<String>) -> Self {
        let start = span.start.min(source.len());
        let line_start = source[..start].rfind('\n').map_or(0, |i| i + 1);
        let line_end = source[start..]
            .find('\n')
            .map_or(source.len(), |i| start + i);
        let line_no = source[..start].matches('\n').count() + 1;
        let col = source[line_start..start].chars().count() + 1;
        let end = span.end.clamp(start, line_end);
        let width = source[start..end].chars().count().max(1);
        let text = source[line_start..line_end]
            .trim_end_matches('\r')
            .to_string();
        Self {
            path: path.to_path_buf(),
            location: Some((line_no, col)),
            message: message.into(),
            help: None,
            snippet: Some(Box::new((text, col, width))),
        }
    }

    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
}

impl fmt::Display for SceneFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let path = self.path.display();
        match self.location {
            Some((line, col)) => writeln!(f, "{path}:{line}:{col}: {}", self.message)?,
            None => writeln!(f, "{path}: {}", self.message)?,
        }
        if let (Some(snippet), Some((line, _))) = (&self.snippet, self.location) {
            let (text, col, width) = &**snippet;
            let gutter = line.to_string().len();
            writeln!(f, "{:gutter$} |", "")?;
            writeln!(f, "{line} | {text}")?;
            writeln!(
                f,
                "{:gutter$} | {}{}",
                "",
                " ".repeat(col - 1),
                "^".repeat(*width)
            )?;
        }
        if let Some(help) = &self.help {
            writeln!(f, "  = help: {help}")?;
        }
        Ok(())
    }
}

/// The closest of `candidates` to `word`, if close enough to be a likely typo.
pub fn suggest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (word.chars().count() / 3).max(2);
    candidates
        .into_iter()
        .map(|c| (edit_distance(word, c), c))
        .filter(|&(d, _)| d <= limit)
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + (ca != cb) as usize).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locates_and_underlines() {
        let src = "a = 1\nradus = 2.0\n";
        let e = SceneFileError::at(Path::new("s.toml"), src, 6..11, "unknown key `radus`")
            .with_help("did you mean `radius`?");
        assert_eq!(e.location, Some((2, 1)));
        let text = e.to_string();
        assert!(
            text.starts_with("s.toml:2:1: unknown key `radus`"),
            "{text}"
        );
        assert!(text.contains("2 | radus = 2.0\n  | ^^^^^"), "{text}");
        assert!(text.contains("did you mean `radius`?"));
    }

    #[test]
    fn suggestions_are_close_words_only() {
        assert_eq!(suggest("radus", ["center", "radius"]), Some("radius"));
        assert_eq!(suggest("colour", ["color", "pattern"]), Some("color"));
        assert_eq!(suggest("zzzzzz", ["color", "pattern"]), None);
    }
}
