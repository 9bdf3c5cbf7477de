//! The layers of ARCHITECTURE.md ("Layers") hold: a top-level module of
//! `src/` imports (names a `crate::` path of) only modules of a lower
//! layer, in its non-test code. Upward edges allowed for a while are
//! listed in [`KNOWN_UPWARD`] (none since the parameter layer, issue 26);
//! a new one fails this test, and so does a listed one that has gone
//! (remove it from the list: the ratchet only tightens).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Each top-level module and its layer, bottom (0) to top.
const LAYERS: &[(&str, u32)] = &[
    ("params", 0),
    ("io", 0),
    ("denoise", 0),
    ("sampling", 0),
    ("geometry", 1),
    ("shading", 2),
    ("camera", 3),
    ("import", 3),
    ("scene", 4),
    ("render", 5),
    ("view", 6),
    ("tools", 7),
];

/// Upward edges still present, each `(from, to)`.
const KNOWN_UPWARD: &[(&str, &str)] = &[];

fn layer(m: &str) -> Option<u32> {
    LAYERS.iter().find(|(n, _)| *n == m).map(|(_, l)| *l)
}

/// `text` without its `//` comments and its `#[cfg(test)]` items (a
/// `mod … { … }` block or the next item up to its `;` or block).
fn code_of(text: &str) -> String {
    let no_comments: String = text
        .lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n");
    let mut out = String::new();
    let mut rest = no_comments.as_str();
    while let Some(i) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..i]);
        let after = &rest[i..];
        // The item ends at the first `;` before any `{`, or at the brace
        // that closes the first `{`.
        let (semi, brace) = (after.find(';'), after.find('{'));
        let end = match (semi, brace) {
            (Some(s), Some(b)) if s < b => s + 1,
            (Some(s), None) => s + 1,
            (_, Some(b)) => {
                let mut depth = 0;
                let mut end = after.len();
                for (k, c) in after[b..].char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                end = b + k + 1;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                end
            }
            (None, None) => after.len(),
        };
        rest = &after[end..];
    }
    out.push_str(rest);
    out
}

/// The top-level modules a source text names by `crate::NAME` or
/// `crate::{NAME, …}`.
fn imports(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    for (i, _) in code.match_indices("crate::") {
        let after = &code[i + "crate::".len()..];
        if let Some(group) = after.strip_prefix('{') {
            let mut depth = 0;
            let mut item_start = true;
            for (k, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => item_start = true,
                    c if c.is_whitespace() => {}
                    _ if item_start => {
                        out.insert(ident(&group[k..]));
                        item_start = false;
                    }
                    _ => {}
                }
            }
        } else {
            out.insert(ident(after));
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn no_module_imports_a_higher_layer_beyond_the_known_edges() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut edges = BTreeSet::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let name = f.file_name().unwrap().to_string_lossy();
        if name == "tests.rs" || name == "test_util.rs" {
            continue;
        }
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        if top == "lib" || top == "main" {
            continue;
        }
        let from = layer(&top).unwrap_or_else(|| {
            panic!("src/{top}: a top-level module this test does not place (add it to LAYERS)")
        });
        let code = code_of(&std::fs::read_to_string(f).unwrap());
        for m in imports(&code) {
            let Some(to) = layer(&m) else { continue };
            if m != top && to >= from {
                edges.insert((top.clone(), m, rel.display().to_string()));
            }
        }
    }
    let found: BTreeSet<(String, String)> = edges
        .iter()
        .map(|(a, b, _)| (a.clone(), b.clone()))
        .collect();
    let known: BTreeSet<(String, String)> = KNOWN_UPWARD
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    let new: Vec<String> = edges
        .iter()
        .filter(|(a, b, _)| !known.contains(&(a.clone(), b.clone())))
        .map(|(a, b, f)| format!("{a} -> {b} (src/{f})"))
        .collect();
    assert!(
        new.is_empty(),
        "imports of a module of the same or a higher layer (ARCHITECTURE.md, Layers):\n{}",
        new.join("\n")
    );
    let gone: Vec<_> = known.difference(&found).collect();
    assert!(
        gone.is_empty(),
        "known upward edges that are gone, remove them from KNOWN_UPWARD: {gone:?}"
    );
}

#[test]
fn the_import_scanner_reads_paths_groups_and_skips_tests() {
    let code = code_of(
        "use crate::io::image;\nuse crate::{render::Settings, scene};\n// crate::tools\nfn f() { crate::camera::x(); }\n#[cfg(test)]\nmod tests {\n    use crate::view;\n}\n#[cfg(test)]\nuse crate::denoise;\n",
    );
    let got: Vec<String> = imports(&code).into_iter().collect();
    assert_eq!(got, ["camera", "io", "render", "scene"]);
}
