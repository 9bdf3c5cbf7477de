//! The key map is written once ([`KEY_MAP`]): the help box is made from
//! it, and docs/viewer.md's key table must say the same.

use crate::view::help_lines;
use crate::view::input::KEY_MAP;

/// The rows of docs/viewer.md's key table (the one headed `| input |`),
/// each its cells trimmed, backticks removed and `\|` read as `|`.
fn docs_key_rows() -> Vec<Vec<String>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/viewer.md");
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip_while(|l| !l.starts_with("| input |"))
        .skip(2) // the header and its rule
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let l = l.replace("\\|", "\u{1}");
            let inner = l.trim().trim_start_matches('|').trim_end_matches('|');
            inner
                .split('|')
                .map(|c| c.replace('`', "").replace('\u{1}', "|").trim().to_string())
                .collect()
        })
        .collect()
}

#[test]
fn docs_key_table_is_the_key_map() {
    let rows = docs_key_rows();
    let docs: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| {
            assert_eq!(r.len(), 3, "input | what it does | details: {r:?}");
            (r[0].as_str(), r[1].as_str())
        })
        .collect();
    assert_eq!(docs, KEY_MAP, "docs/viewer.md's key table against KEY_MAP");
}

#[test]
fn help_lines_show_every_entry_once_in_order() {
    let lines = help_lines();
    assert!(lines.iter().all(|l| l.chars().count() <= 60), "{lines:?}");
    let items: Vec<String> = lines
        .iter()
        .flat_map(|l| l.split("; ").map(str::to_string))
        .collect();
    let want: Vec<String> = KEY_MAP.iter().map(|(k, a)| format!("{k}: {a}")).collect();
    assert_eq!(items, want);
}
