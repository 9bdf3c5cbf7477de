//! Comma-separated command-line lists: `--spp 1,2,4`, `--sampler a,b`,
//! `--aov depth,coc`. One parser for the items, then one per item kind;
//! a value listed twice is an error (compared by value: `1,01` is 1 twice).

use crate::sampling::sampler::SamplerKind;

/// A list that does not parse.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ListError {
    /// An empty item in the middle (`1,,2`).
    #[error("empty item in the list '{list}'")]
    EmptyItem { list: String },
    /// A value named twice.
    #[error("{value} is listed twice in '{list}'")]
    Repeated { value: String, list: String },
    /// A sample count that is not an integer in `1..=max`.
    #[error("bad sample count '{item}' (expected an integer from 1 to {max})")]
    BadCount { item: String, max: u32 },
    #[error("empty sample-count list")]
    NoCounts,
    /// A name that is not in [`SamplerKind::NAMES`].
    #[error("unknown sampler '{item}' (expected one of: {})", SamplerKind::NAMES.join(", "))]
    UnknownSampler { item: String },
    #[error("empty sampler list")]
    NoSamplers,
}

/// The items of a comma-separated command-line list (`a,b,c`; spaces
/// around items are ignored, one trailing comma is allowed). An empty item
/// in the middle (`1,,2`) is an error; an empty string is no items.
pub fn list_items(s: &str) -> Result<Vec<&str>, ListError> {
    let mut items: Vec<&str> = s.split(',').map(|t| t.trim()).collect();
    if items.last() == Some(&"") {
        items.pop();
    }
    if items.iter().any(|t| t.is_empty()) {
        return Err(ListError::EmptyItem { list: s.into() });
    }
    Ok(items)
}

/// A list parsed from `s` must not name a value twice (`1,01` is 1 twice).
fn no_repeats<T: PartialEq + std::fmt::Debug>(v: &[T], s: &str) -> Result<(), ListError> {
    match (1..v.len()).find(|&i| v[..i].contains(&v[i])) {
        Some(i) => Err(ListError::Repeated {
            value: format!("{:?}", v[i]),
            list: s.into(),
        }),
        None => Ok(()),
    }
}

/// Parses a comma-separated list of sample counts (`1,2,4`), each
/// `1..=max`.
pub fn parse_spp_list(s: &str, max: u32) -> Result<Vec<u32>, ListError> {
    let v = list_items(s)?
        .into_iter()
        .map(|t| match t.parse::<u32>() {
            Ok(n) if (1..=max).contains(&n) => Ok(n),
            _ => Err(ListError::BadCount {
                item: t.into(),
                max,
            }),
        })
        .collect::<Result<Vec<u32>, ListError>>()?;
    if v.is_empty() {
        return Err(ListError::NoCounts);
    }
    no_repeats(&v, s)?;
    Ok(v)
}

/// Parses a comma-separated list of sampler names.
pub fn parse_sampler_list(s: &str) -> Result<Vec<SamplerKind>, ListError> {
    let v = list_items(s)?
        .into_iter()
        .map(|t| {
            SamplerKind::from_name(t).ok_or_else(|| ListError::UnknownSampler { item: t.into() })
        })
        .collect::<Result<Vec<SamplerKind>, ListError>>()?;
    if v.is_empty() {
        return Err(ListError::NoSamplers);
    }
    no_repeats(&v, s)?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn list_parsing() {
        assert_eq!(parse_spp_list("1, 2,4", 16).unwrap(), vec![1, 2, 4]);
        assert!(parse_spp_list("0", 16).is_err());
        assert!(parse_spp_list("x", 16).is_err());
        assert_eq!(
            parse_sampler_list("sobol,independent").unwrap(),
            vec![SamplerKind::Sobol, SamplerKind::Independent]
        );
        assert!(parse_sampler_list("nope").is_err());
    }

    #[test]
    fn list_messages() {
        let e = |r: Result<Vec<u32>, ListError>| r.unwrap_err().to_string();
        assert_eq!(
            e(parse_spp_list("1,,2", 16)),
            "empty item in the list '1,,2'"
        );
        assert_eq!(
            e(parse_spp_list("1, 01", 16)),
            "1 is listed twice in '1, 01'"
        );
        assert_eq!(
            e(parse_spp_list("0", 16)),
            "bad sample count '0' (expected an integer from 1 to 16)"
        );
        assert_eq!(e(parse_spp_list("", 16)), "empty sample-count list");
        assert_eq!(
            parse_sampler_list("sobol,sobol").unwrap_err().to_string(),
            format!("{:?} is listed twice in 'sobol,sobol'", SamplerKind::Sobol)
        );
    }
}
