//! The error of building a scene: where in the file (line, column, key, or
//! the flag that gave the value) and what is wrong. Every such error is bad
//! input: the command line exits with code 2.

use std::fmt;
use std::path::PathBuf;

/// A number for an error message: plain in [1e-4, 1e9), else in
/// scientific notation (not 300 digits of 1e300).
pub(crate) fn show(v: f64) -> String {
    if v == 0.0 || (1e-4..1e9).contains(&v.abs()) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A scene error: where (file, line, column, key) and what.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    /// The scene file (or `<demo>`).
    pub file: PathBuf,
    /// 1-based line and column, when known.
    pub position: Option<(usize, usize)>,
    /// The key path, e.g. `shapes[2].radius`, when known.
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.position {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": ")?;
        if let Some(k) = &self.key {
            write!(f, "key '{k}': ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for SceneError {}

/// The name of `candidates` closest to `name` by edit distance, if it is
/// close enough to be a likely typo: an optimal-string-alignment
/// (Damerau–Levenshtein) distance of at most 1 for names of 3 to 5
/// characters, 2 for 6 to 8, 3 beyond, none for shorter names (ties: the
/// first candidate), or the same name up to case, `-` and `_`.
pub(crate) fn closest<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let fold = |s: &str| s.to_lowercase().replace('-', "_");
    let limit = match name.chars().count() {
        0..=2 => 0,
        3..=5 => 1,
        6..=8 => 2,
        _ => 3,
    };
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        if c == name {
            continue;
        }
        let d = if fold(c) == fold(name) {
            0
        } else {
            strsim::osa_distance(&fold(name), &fold(c))
        };
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// `" (did you mean 'x'?)"` for the closest of `candidates`, or nothing.
pub(crate) fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> String {
    closest(name, candidates)
        .map(|c| format!(" (did you mean '{c}'?)"))
        .unwrap_or_default()
}

/// A parse error of the scene file in plain words: serde's type names
/// (`i64`, `f64`, `a sequence`, `a map`) become "an integer", "a
/// number", "an array", "a table"; a quoted number says that the quotes
/// make it a string; an unknown key gets a "did you mean" and the list of
/// allowed keys.
pub(crate) fn plain_parse_message(msg: &str) -> String {
    let msg = msg.trim_end();
    if let Some(rest) = msg.strip_prefix("unknown field `") {
        let Some((name, rest)) = rest.split_once('`') else {
            return msg.to_string();
        };
        let allowed: Vec<&str> = rest.split('`').skip(1).step_by(2).collect();
        let mut out = format!(
            "unknown key '{name}'{}",
            did_you_mean(name, allowed.iter().copied())
        );
        if allowed.is_empty() {
            out += " (this table takes no keys)";
        } else {
            out += &format!(" (allowed: {})", allowed.join(", "));
        }
        return out;
    }
    for prefix in ["invalid type: ", "invalid value: "] {
        if let Some(rest) = msg.strip_prefix(prefix)
            && let Some((found, expected)) = rest.rsplit_once(", expected ")
        {
            let expected = plain_expected(expected);
            if let Some(s) = found
                .strip_prefix("string \"")
                .and_then(|s| s.strip_suffix('"'))
                && s.trim().parse::<f64>().is_ok()
                && !expected.contains("string")
            {
                return format!(
                    "expected {expected}, found the string \"{s}\": the quotes make it a string; write {} without them",
                    s.trim()
                );
            }
            return format!("expected {expected}, found {}", plain_found(found));
        }
    }
    if let Some(rest) = msg.strip_prefix("invalid length ")
        && let Some((n, expected)) = rest.split_once(", expected ")
    {
        return format!(
            "expected {}, found {n} value{}",
            plain_expected(expected),
            if n == "1" { "" } else { "s" }
        );
    }
    msg.to_string()
}

/// serde's description of an expected value, in plain words.
fn plain_expected(e: &str) -> String {
    let e = e.trim();
    match e {
        "i8" | "i16" | "i32" | "i64" | "u8" | "u16" | "u32" | "u64" | "usize" | "isize" => {
            "an integer".into()
        }
        "f32" | "f64" => "a number".into(),
        "a boolean" => "true or false".into(),
        "a sequence" => "an array".into(),
        "a map" => "a table".into(),
        _ => e.strip_prefix("expected ").unwrap_or(e).to_string(),
    }
}

/// serde's description of a value found, in plain words.
fn plain_found(f: &str) -> String {
    let inner = |p: &str| f.strip_prefix(p).map(|s| s.trim_matches('`').to_string());
    if let Some(v) = inner("integer ") {
        format!("the integer {v}")
    } else if let Some(v) = inner("floating point ") {
        format!("the number {v}")
    } else if let Some(v) = inner("boolean ") {
        v
    } else if let Some(v) = f.strip_prefix("string ") {
        format!("the string {v}")
    } else {
        match f {
            "sequence" => "an array".into(),
            "map" => "a table".into(),
            other => other.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_finds_typos_and_not_strangers() {
        let c = ["width", "height", "filter", "filter_sigma"];
        assert_eq!(closest("widht", c), Some("width"));
        assert_eq!(closest("heigth", c), Some("height"));
        assert_eq!(closest("filter-sigma", c), Some("filter_sigma"));
        assert_eq!(closest("zoom", c), None);
        assert_eq!(closest("gausian", ["box", "gaussian"]), Some("gaussian"));
        assert_eq!(
            closest("spot", ["point", "directional", "environment"]),
            None
        );
        assert_eq!(closest("space", ["even", "odd", "scale"]), None);
        assert_eq!(closest("b", ["a"]), None);
    }

    #[test]
    fn parse_messages_in_plain_words() {
        assert_eq!(
            plain_parse_message("invalid type: string \"64\", expected i64"),
            "expected an integer, found the string \"64\": the quotes make it a string; write 64 without them"
        );
        assert_eq!(
            plain_parse_message("invalid type: floating point `1.5`, expected i64"),
            "expected an integer, found the number 1.5"
        );
        assert_eq!(
            plain_parse_message("invalid type: string \"a\", expected f64"),
            "expected a number, found the string \"a\""
        );
        assert_eq!(
            plain_parse_message("invalid length 2, expected an array of 3 numbers"),
            "expected an array of 3 numbers, found 2 values"
        );
        assert_eq!(
            plain_parse_message("unknown field `widht`, expected one of `width`, `height`"),
            "unknown key 'widht' (did you mean 'width'?) (allowed: width, height)"
        );
    }
}
