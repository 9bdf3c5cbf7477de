//! Key paths and their positions in the scene text, for error messages.

use std::fmt;

/// A path to a key in the scene file, e.g. `shapes[2].radius`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct KeyPath(pub Vec<Segment>);

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Segment {
    Key(String),
    Index(usize),
}

impl KeyPath {
    pub fn root() -> Self {
        Self(Vec::new())
    }

    /// This path extended by a key.
    pub fn key(&self, k: &str) -> Self {
        let mut v = self.0.clone();
        v.push(Segment::Key(k.to_string()));
        Self(v)
    }

    /// This path extended by an array index.
    pub fn index(&self, i: usize) -> Self {
        let mut v = self.0.clone();
        v.push(Segment::Index(i));
        Self(v)
    }

    /// Parses `a.b[2].c` (keys without dots or brackets).
    pub fn parse(s: &str) -> Self {
        let mut out = Vec::new();
        for part in s.split('.') {
            let mut rest = part;
            if let Some(i) = rest.find('[') {
                out.push(Segment::Key(rest[..i].to_string()));
                rest = &rest[i..];
                while let Some(stripped) = rest.strip_prefix('[') {
                    let end = stripped.find(']').unwrap_or(stripped.len());
                    if let Ok(n) = stripped[..end].parse() {
                        out.push(Segment::Index(n));
                    }
                    rest = stripped.get(end + 1..).unwrap_or("");
                }
            } else if !rest.is_empty() {
                out.push(Segment::Key(rest.to_string()));
            }
        }
        Self(out)
    }
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut first = true;
        for s in &self.0 {
            match s {
                Segment::Key(k) => {
                    if !first {
                        write!(f, ".")?;
                    }
                    write!(f, "{k}")?;
                }
                Segment::Index(i) => write!(f, "[{i}]")?,
            }
            first = false;
        }
        Ok(())
    }
}

/// Finds line and column (1-based) of keys and byte offsets in the text.
pub struct Locator {
    text: String,
    doc: Option<toml_edit::ImDocument<String>>,
}

impl Locator {
    pub fn new(text: &str) -> Self {
        Self {
            text: text.to_string(),
            doc: toml_edit::ImDocument::parse(text.to_string()).ok(),
        }
    }

    /// 1-based (line, column) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let col = before.rfind('\n').map_or(offset, |i| offset - i - 1) + 1;
        (line, col)
    }

    /// Byte span of the value at `path` (or of the deepest existing
    /// ancestor, so that a missing key points at its table).
    pub fn span(&self, path: &KeyPath) -> Option<std::ops::Range<usize>> {
        let doc = self.doc.as_ref()?;
        let mut item: &toml_edit::Item = doc.as_item();
        let mut best = None;
        for seg in &path.0 {
            let next = match seg {
                Segment::Key(k) => {
                    // The key's own span is the most precise anchor.
                    if let Some(t) = item.as_table_like()
                        && let Some((key, _)) = t.get_key_value(k)
                        && let Some(s) = key.span()
                    {
                        best = Some(s);
                    }
                    item.get(k.as_str())
                }
                Segment::Index(i) => item.get(*i),
            };
            match next {
                Some(n) => {
                    if let Some(s) = n.span() {
                        if !matches!(seg, Segment::Key(_)) || best.is_none() {
                            best = Some(s);
                        }
                    } else if let Some(t) = n.as_table()
                        && let Some(s) = t.span()
                    {
                        best = Some(s);
                    }
                    item = n;
                }
                None => break,
            }
        }
        best
    }

    /// The path of the innermost key whose key or value covers byte
    /// `offset` (for errors the parser reports by position only, such as a
    /// value of the wrong type); `None` outside any key or if the text is
    /// not valid TOML.
    pub fn key_at(&self, offset: usize) -> Option<KeyPath> {
        fn covers(s: Option<std::ops::Range<usize>>, offset: usize) -> bool {
            s.is_some_and(|s| s.start <= offset && offset < s.end.max(s.start + 1))
        }
        fn walk(item: &toml_edit::Item, offset: usize, path: &mut Vec<Segment>) -> bool {
            if let Some(t) = item.as_table_like() {
                for (k, v) in t.iter() {
                    let key_span = t.get_key_value(k).and_then(|(key, _)| key.span());
                    path.push(Segment::Key(k.to_string()));
                    if walk(v, offset, path) || covers(key_span, offset) || covers(v.span(), offset)
                    {
                        return true;
                    }
                    path.pop();
                }
            } else if let Some(a) = item.as_array() {
                for (i, v) in a.iter().enumerate() {
                    path.push(Segment::Index(i));
                    if covers(v.span(), offset) {
                        return true;
                    }
                    path.pop();
                }
            } else if let Some(a) = item.as_array_of_tables() {
                for (i, t) in a.iter().enumerate() {
                    path.push(Segment::Index(i));
                    let item = toml_edit::Item::Table(t.clone());
                    if walk(&item, offset, path) {
                        return true;
                    }
                    path.pop();
                }
            }
            false
        }
        let doc = self.doc.as_ref()?;
        let mut path = Vec::new();
        walk(doc.as_item(), offset, &mut path).then_some(KeyPath(path))
    }

    /// 1-based (line, column) of `path`, if found.
    pub fn locate(&self, path: &KeyPath) -> Option<(usize, usize)> {
        self.span(path).map(|s| self.line_col(s.start))
    }

    /// The item at `path` in the text, if the text is valid TOML and holds
    /// it.
    fn item(&self, path: &KeyPath) -> Option<&toml_edit::Item> {
        let mut item: &toml_edit::Item = self.doc.as_ref()?.as_item();
        for seg in &path.0 {
            item = match seg {
                Segment::Key(k) => item.get(k.as_str()),
                Segment::Index(i) => item.get(*i),
            }?;
        }
        Some(item)
    }

    /// Whether the text gives the key (or array element) at `path`.
    pub fn has(&self, path: &KeyPath) -> bool {
        !path.0.is_empty() && self.item(path).is_some()
    }

    /// Keys present in the table at `path`, with their order in the file.
    pub fn keys(&self, path: &KeyPath) -> Vec<String> {
        self.item(path)
            .and_then(|item| item.as_table_like())
            .map(|t| t.iter().map(|(k, _)| k.to_string()).collect())
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_path_display_and_parse() {
        let p = KeyPath::root().key("shapes").index(2).key("radius");
        assert_eq!(p.to_string(), "shapes[2].radius");
        assert_eq!(KeyPath::parse("shapes[2].radius"), p);
    }

    #[test]
    fn locates_keys() {
        let text = "[film]\nwidth = 3\n\n[[shapes]]\ntype = 'sphere'\n\n[[shapes]]\ntype = 'sphere'\nradius = -1\n";
        let l = Locator::new(text);
        assert_eq!(l.locate(&KeyPath::parse("film.width")), Some((2, 1)));
        assert_eq!(l.locate(&KeyPath::parse("shapes[1].radius")), Some((9, 1)));
        // A missing key points at its table.
        let (line, _) = l.locate(&KeyPath::parse("shapes[1].center")).unwrap();
        assert!(line == 7 || line == 8, "{line}");
        assert_eq!(l.keys(&KeyPath::parse("shapes[1]")), vec!["type", "radius"]);
        assert!(l.has(&KeyPath::parse("shapes[1].radius")));
        assert!(!l.has(&KeyPath::parse("shapes[0].radius")));
        assert!(!l.has(&KeyPath::parse("shapes[2]")));
        assert!(!l.has(&KeyPath::root()));
    }

    #[test]
    fn key_at_names_the_key_of_a_position() {
        let text = "[film]\nwidth = 3\n[camera]\nposition = [0, 'a', 0]\n[[shapes]]\ntype = 'sphere'\n[[shapes]]\nradius = 'big'\n";
        let l = Locator::new(text);
        let at = |needle: &str| {
            let off = text.find(needle).unwrap();
            l.key_at(off).map(|k| k.to_string())
        };
        assert_eq!(at("3").as_deref(), Some("film.width"));
        assert_eq!(at("width").as_deref(), Some("film.width"));
        assert_eq!(at("'a'").as_deref(), Some("camera.position[1]"));
        assert_eq!(at("'big'").as_deref(), Some("shapes[1].radius"));
        assert_eq!(l.key_at(text.len() + 5).map(|k| k.to_string()), None);
    }
}
