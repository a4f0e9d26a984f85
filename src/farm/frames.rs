//! Frame lists as render farms write them, `1..100`, `1..100x3`, `1,3,7` (and mixtures:
//! `1..10,20,30..40x5`), and output names with a run of `#` replaced by the zero-padded
//! frame number (`out/frame_####.png`).

use super::tiles::SpecError;
use std::path::{Path, PathBuf};

/// Parses a frame list: comma-separated items, each `N`, `A..B` (inclusive) or `A..BxS`
/// (every S-th frame from A up to B). Frames in the order given, repeats dropped.
pub fn parse_frames(text: &str) -> Result<Vec<u32>, SpecError> {
    let mut out: Vec<u32> = Vec::new();
    let mut at = 0usize;
    for item in text.split(',') {
        let col = at + 1 + (item.len() - item.trim_start().len());
        at += item.len() + 1;
        let item = item.trim();
        let err = |offset: usize, message: String| SpecError {
            message,
            column: col + offset,
        };
        let num = |s: &str, offset: usize, what: &str| -> Result<u32, SpecError> {
            s.parse::<u32>()
                .map_err(|_| err(offset, format!("`{s}` is not a {what}")))
        };
        if item.is_empty() {
            return Err(err(0, "an empty frame item".into()));
        }
        let frames: Vec<u32> = match item.split_once("..") {
            None => vec![num(item, 0, "frame number")?],
            Some((a, rest)) => {
                let first = num(a, 0, "frame number")?;
                let (b, step) = match rest.split_once('x') {
                    None => (rest, None),
                    Some((b, s)) => (b, Some((s, a.len() + 2 + b.len() + 1))),
                };
                let last = num(b, a.len() + 2, "frame number")?;
                let step = match step {
                    None => 1,
                    Some((s, offset)) => {
                        let s = num(s, offset, "step")?;
                        if s == 0 {
                            return Err(err(offset, "the step must be at least 1".into()));
                        }
                        s
                    }
                };
                if last < first {
                    return Err(err(
                        a.len() + 2,
                        format!("the range {first}..{last} runs backwards"),
                    ));
                }
                (first..=last).step_by(step as usize).collect()
            }
        };
        for f in frames {
            if !out.contains(&f) {
                out.push(f);
            }
        }
    }
    Ok(out)
}

/// Whether `path` holds a run of `#` to number frames with.
pub fn has_frame_pattern(path: &Path) -> bool {
    path.file_name()
        .is_some_and(|n| n.to_string_lossy().contains('#'))
}

/// `pattern` with its file name's last run of `#` replaced by `frame`, zero-padded to the
/// run's length (`frame_####.png`, 7 → `frame_0007.png`; longer numbers are not cut).
/// A name without `#` is returned as it is.
pub fn frame_path(pattern: &Path, frame: u32) -> PathBuf {
    let Some(name) = pattern
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
    else {
        return pattern.to_path_buf();
    };
    let Some(end) = name.rfind('#') else {
        return pattern.to_path_buf();
    };
    let start = name[..end].rfind(|c| c != '#').map_or(0, |i| i + 1);
    let width = end + 1 - start;
    let replaced = format!("{}{frame:0width$}{}", &name[..start], &name[end + 1..]);
    pattern.with_file_name(replaced)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_steps_and_lists() {
        assert_eq!(parse_frames("1..5"), Ok(vec![1, 2, 3, 4, 5]));
        assert_eq!(parse_frames("1..10x3"), Ok(vec![1, 4, 7, 10]));
        assert_eq!(parse_frames("1,3,7"), Ok(vec![1, 3, 7]));
        assert_eq!(parse_frames("4, 1..3,2"), Ok(vec![4, 1, 2, 3]));
        assert_eq!(parse_frames("7"), Ok(vec![7]));
    }

    #[test]
    fn bad_lists_name_the_column() {
        assert_eq!(parse_frames("1..x").unwrap_err().column, 4);
        assert_eq!(parse_frames("1,,3").unwrap_err().column, 3);
        assert_eq!(parse_frames("1,5..2").unwrap_err().column, 6);
        assert_eq!(parse_frames("1..9x0").unwrap_err().column, 6);
        assert_eq!(parse_frames("a").unwrap_err().column, 1);
    }

    #[test]
    fn frame_numbers_fill_the_last_run_of_hashes() {
        let p = |s: &str, f| frame_path(Path::new(s), f).to_string_lossy().into_owned();
        assert_eq!(p("out/frame_####.png", 7), "out/frame_0007.png");
        assert_eq!(p("f#.exr", 123), "f123.exr");
        assert_eq!(p("a##_b###.png", 5), "a##_b005.png");
        assert_eq!(p("still.png", 5), "still.png");
        assert!(has_frame_pattern(Path::new("x/f_##.png")));
        assert!(!has_frame_pattern(Path::new("x#/f.png")));
    }
}
