//! Typed, located access to the parsed TOML tree. Every key a reader asks for becomes a
//! known key of its table; whatever is left at [`Table::finish`] is an unknown key,
//! reported with the nearest known one as a suggestion.

use super::error::{SceneFileError, suggest};
use crate::math::Vec3;
use std::cell::RefCell;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

pub type Result<T> = std::result::Result<T, SceneFileError>;
pub type Value<'s> = Spanned<DeValue<'s>>;

/// The file being read, for locating errors.
pub struct Source<'s> {
    pub path: &'s Path,
    pub text: &'s str,
}

impl Source<'_> {
    pub fn error(&self, span: Range<usize>, message: impl Into<String>) -> SceneFileError {
        SceneFileError::at(self.path, self.text, span, message)
    }
}

/// What a TOML value is, in the words an error message uses.
pub fn type_name(v: &DeValue) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a number",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a date",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

/// One table of the file, with the keys read from it so far.
pub struct Table<'a, 's> {
    pub src: &'a Source<'s>,
    pub table: &'a DeTable<'s>,
    pub span: Range<usize>,
    /// How messages name this table, e.g. "[camera]" or "sphere object".
    pub what: String,
    known: RefCell<Vec<&'static str>>,
}

impl<'a, 's> Table<'a, 's> {
    pub fn new(src: &'a Source<'s>, value: &'a Value<'s>, what: impl Into<String>) -> Result<Self> {
        let what = what.into();
        match value.get_ref() {
            DeValue::Table(t) => Ok(Self {
                src,
                table: t,
                span: value.span(),
                what,
                known: RefCell::new(Vec::new()),
            }),
            other => Err(src.error(
                value.span(),
                format!("{what} must be a table, found {}", type_name(other)),
            )),
        }
    }

    pub fn root(src: &'a Source<'s>, table: &'a DeTable<'s>, span: Range<usize>) -> Self {
        Self {
            src,
            table,
            span,
            what: "the scene".into(),
            known: RefCell::new(Vec::new()),
        }
    }

    /// The value of `key`, if present; `key` becomes a known key either way.
    pub fn get(&self, key: &'static str) -> Option<&'a Value<'s>> {
        self.known.borrow_mut().push(key);
        self.table.get(key)
    }

    pub fn error(&self, span: Range<usize>, message: impl Into<String>) -> SceneFileError {
        self.src.error(span, message)
    }

    /// The error for a required key that is absent, placed at the table.
    pub fn missing(&self, key: &str, expected: &str) -> SceneFileError {
        // A misspelt key is the likeliest reason: point at it.
        for (k, _) in self.table.iter() {
            let name = k.get_ref().as_ref();
            if suggest(name, [key]).is_some() {
                return self
                    .error(k.span(), format!("unknown key `{name}` in {}", self.what))
                    .with_help(format!(
                        "did you mean `{key}`? ({key} is required: {expected})"
                    ));
            }
        }
        self.error(
            self.header_span(),
            format!(
                "{} is missing the required key `{key}` ({expected})",
                self.what
            ),
        )
    }

    /// A short span at the start of the table (its header), for errors about the whole table.
    pub fn header_span(&self) -> Range<usize> {
        let end = self.src.text[self.span.start..]
            .find('\n')
            .map_or(self.src.text.len(), |i| self.span.start + i);
        self.span.start..end.min(self.span.end.max(self.span.start + 1))
    }

    pub fn required(&self, key: &'static str, expected: &str) -> Result<&'a Value<'s>> {
        self.get(key).ok_or_else(|| self.missing(key, expected))
    }

    /// Reports the first key that no reader asked for.
    pub fn finish(&self) -> Result<()> {
        let known = self.known.borrow();
        for (key, _) in self.table.iter() {
            if !known.contains(&key.get_ref().as_ref()) {
                let name = key.get_ref().as_ref();
                let mut err =
                    self.error(key.span(), format!("unknown key `{name}` in {}", self.what));
                let mut valid: Vec<&str> = known.to_vec();
                valid.sort_unstable();
                valid.dedup();
                err = match suggest(name, valid.iter().copied()) {
                    Some(s) => err.with_help(format!("did you mean `{s}`?")),
                    None => err.with_help(format!("valid keys here: {}", valid.join(", "))),
                };
                return Err(err);
            }
        }
        Ok(())
    }

    // ---- typed getters -------------------------------------------------------------------

    /// A number that must satisfy `ok`, else the error says `must` ("must be > 0").
    pub fn number_where(
        &self,
        key: &'static str,
        default: Option<f32>,
        ok: impl Fn(f32) -> bool,
        must: &str,
    ) -> Result<f32> {
        let (v, span) = match (self.get(key), default) {
            (Some(v), _) => (number(self.src, v, key)?, v.span()),
            (None, Some(d)) => return Ok(d),
            (None, None) => return Err(self.missing(key, &format!("a number that {must}"))),
        };
        if ok(v) {
            Ok(v)
        } else {
            Err(self.error(span, format!("`{key}` {must}, found {v}")))
        }
    }

    pub fn vec3(&self, key: &'static str, default: Vec3) -> Result<Vec3> {
        self.get(key)
            .map_or(Ok(default), |v| vec3(self.src, v, key))
    }

    pub fn req_vec3(&self, key: &'static str) -> Result<Vec3> {
        vec3(
            self.src,
            self.required(key, "an array of 3 numbers, [x, y, z]")?,
            key,
        )
    }

    /// A direction: three numbers, not all zero.
    pub fn req_direction(&self, key: &'static str) -> Result<Vec3> {
        let v = self.required(key, "a non-zero vector [x, y, z]")?;
        let d = vec3(self.src, v, key)?;
        if d.length_squared() > 0.0 && d.normalize().is_finite() {
            Ok(d)
        } else {
            Err(self.error(
                v.span(),
                format!("`{key}` must be a non-zero vector, found {}", fmt_vec(d)),
            ))
        }
    }

    /// A colour: three numbers ≥ 0.
    pub fn color(&self, key: &'static str, default: Vec3) -> Result<Vec3> {
        match self.get(key) {
            None => Ok(default),
            Some(v) => color(self.src, v, key),
        }
    }

    pub fn integer(&self, key: &'static str, default: u64, min: u64, max: u64) -> Result<u64> {
        let Some(v) = self.get(key) else {
            return Ok(default);
        };
        let n = match v.get_ref() {
            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix()).ok(),
            other => {
                return Err(self.error(
                    v.span(),
                    format!("`{key}` must be an integer, found {}", type_name(other)),
                ));
            }
        };
        match n {
            Some(n) if n >= min as i64 && (n as u64) <= max => Ok(n as u64),
            _ => Err(self.error(
                v.span(),
                format!(
                    "`{key}` must be an integer from {min} to {max}, found {}",
                    &self.src.text[v.span()]
                ),
            )),
        }
    }

    pub fn boolean(&self, key: &'static str, default: bool) -> Result<bool> {
        match self.get(key) {
            None => Ok(default),
            Some(v) => match v.get_ref() {
                DeValue::Boolean(b) => Ok(*b),
                other => Err(self.error(
                    v.span(),
                    format!("`{key}` must be true or false, found {}", type_name(other)),
                )),
            },
        }
    }

    /// A string value with its span.
    pub fn string(&self, key: &'static str) -> Result<Option<(&'a str, Range<usize>)>> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => match v.get_ref() {
                DeValue::String(s) => Ok(Some((s.as_ref(), v.span()))),
                other => Err(self.error(
                    v.span(),
                    format!("`{key}` must be a string, found {}", type_name(other)),
                )),
            },
        }
    }

    /// One of `names`, parsed by `parse`.
    pub fn choice<T>(
        &self,
        key: &'static str,
        names: &[&str],
        parse: impl Fn(&str) -> Option<T>,
    ) -> Result<Option<T>> {
        let Some((s, span)) = self.string(key)? else {
            return Ok(None);
        };
        match parse(s) {
            Some(t) => Ok(Some(t)),
            None => {
                let mut e = self.error(
                    span,
                    format!(
                        "unknown {key} `{s}` in {} (expected one of: {})",
                        self.what,
                        names.join(", ")
                    ),
                );
                if let Some(best) = suggest(s, names.iter().copied()) {
                    e = e.with_help(format!("did you mean `{best}`?"));
                }
                Err(e)
            }
        }
    }
}

pub fn fmt_vec(v: Vec3) -> String {
    format!("[{}, {}, {}]", v.x, v.y, v.z)
}

/// A finite number (integer or float).
pub fn number(src: &Source, v: &Value, key: &str) -> Result<f32> {
    let x = match v.get_ref() {
        DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
        DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
            .ok()
            .map(|i| i as f64),
        other => {
            return Err(src.error(
                v.span(),
                format!("`{key}` must be a number, found {}", type_name(other)),
            ));
        }
    };
    match x.map(|x| x as f32) {
        Some(x) if x.is_finite() => Ok(x),
        _ => Err(src.error(
            v.span(),
            format!(
                "`{key}` must be a finite number, found {}",
                &src.text[v.span()]
            ),
        )),
    }
}

/// An array of numbers of length `n`.
pub fn numbers(src: &Source, v: &Value, key: &str, n: usize) -> Result<Vec<f32>> {
    let expected = || format!("`{key}` must be an array of {n} numbers");
    let DeValue::Array(items) = v.get_ref() else {
        return Err(src.error(
            v.span(),
            format!("{}, found {}", expected(), type_name(v.get_ref())),
        ));
    };
    if items.len() != n {
        return Err(src.error(
            v.span(),
            format!("{}, found {} element(s)", expected(), items.len()),
        ));
    }
    items.iter().map(|x| number(src, x, key)).collect()
}

pub fn vec3(src: &Source, v: &Value, key: &str) -> Result<Vec3> {
    let n = numbers(src, v, key, 3)?;
    Ok(Vec3::new(n[0], n[1], n[2]))
}

pub fn color(src: &Source, v: &Value, key: &str) -> Result<Vec3> {
    let c = vec3(src, v, key)?;
    if c.min_element() < 0.0 {
        return Err(src.error(
            v.span(),
            format!("`{key}` must not be negative, found {}", fmt_vec(c)),
        ));
    }
    Ok(c)
}

/// The elements of an array value.
pub fn array<'a, 's>(
    src: &Source,
    v: &'a Value<'s>,
    key: &str,
    expected: &str,
) -> Result<&'a [Value<'s>]> {
    match v.get_ref() {
        DeValue::Array(items) => Ok(items),
        other => Err(src.error(
            v.span(),
            format!("`{key}` must be {expected}, found {}", type_name(other)),
        )),
    }
}
