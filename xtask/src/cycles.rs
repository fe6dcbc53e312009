//! The module-cycle check of `cargo xtask lint`: within each crate, the
//! module files and the `crate::`, `super::` and `self::` paths they name
//! form a graph; two files that name each other, or any longer loop, is a
//! cycle (a strongly connected component of more than one file, found with
//! Tarjan's algorithm). Paths are read from the text: comments and
//! `#[cfg(test)]` items are left out, as are `tests.rs` files and `tests/`
//! folders, since tests may reach anywhere. A path is resolved to the
//! longest prefix of it that is a module file, else the crate root.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The `src/` folders of every crate, from the repository root.
pub const CRATES: [&str; 8] = ["engine/src", "synth/src", "pcm/src", "lex/src", "src", "intro64k/src", "xtask/src", "packer/stub/src"];

/// A crate's module files: each file's module path (`["subdivision",
/// "refine"]`, empty for the root) and its text.
pub struct Crate {
    pub files: Vec<(Vec<String>, String)>,
}

impl Crate {
    /// Reads the module files under `src` (a crate's `src/` folder), named
    /// relative to it.
    pub fn read(src: &Path) -> Result<Crate, String> {
        let mut paths = Vec::new();
        walk(src, &mut paths)?;
        paths.sort();
        let mut files = Vec::new();
        for path in paths {
            let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            let relative = path.strip_prefix(src).unwrap_or(&path);
            files.push((module_path(relative), text));
        }
        Ok(Crate { files })
    }

    /// Every cycle, as the module paths of its files (`a::b`, `crate` for
    /// the root), sorted.
    pub fn cycles(&self) -> Vec<Vec<String>> {
        let modules: Vec<&[String]> = self.files.iter().map(|(m, _)| m.as_slice()).collect();
        let edges: Vec<BTreeSet<usize>> = self
            .files
            .iter()
            .enumerate()
            .map(|(i, (here, text))| {
                named_paths(here, text).iter().filter_map(|p| resolve(&modules, p)).filter(|&j| j != i).collect()
            })
            .collect();
        let mut cycles: Vec<Vec<String>> = strongly_connected(&edges)
            .into_iter()
            .filter(|c| c.len() > 1)
            .map(|c| {
                let mut names: Vec<String> = c.iter().map(|&i| display(modules[i])).collect();
                names.sort();
                names
            })
            .collect();
        cycles.sort();
        cycles
    }
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for entry in entries {
        let path = entry.map_err(|e| format!("{}: {e}", dir.display()))?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if path.is_dir() {
            if name != "tests" {
                walk(&path, out)?;
            }
        } else if name.ends_with(".rs") && name != "tests.rs" {
            out.push(path);
        }
    }
    Ok(())
}

/// `subdivision/refine.rs` is `subdivision::refine`, `subdivision/mod.rs`
/// is `subdivision`, `lib.rs` and `main.rs` are the root.
fn module_path(relative: &Path) -> Vec<String> {
    let mut parts: Vec<String> = relative.with_extension("").iter().map(|p| p.to_string_lossy().into_owned()).collect();
    if parts.last().is_some_and(|p| p == "mod") || parts == ["lib"] || parts == ["main"] {
        parts.pop();
    }
    parts
}

fn display(module: &[String]) -> String {
    if module.is_empty() { "crate".into() } else { module.join("::") }
}

/// The file of the longest prefix of `path` that is a module, else the root.
fn resolve(modules: &[&[String]], path: &[String]) -> Option<usize> {
    (0..=path.len()).rev().find_map(|k| modules.iter().position(|m| *m == &path[..k]))
}

/// The module paths (from the crate root) that the file of module `here`
/// names through `crate::`, `super::` or `self::`, outside comments and
/// `#[cfg(test)]` items.
fn named_paths(here: &[String], text: &str) -> Vec<Vec<String>> {
    let code = without_tests(&without_comments(text));
    let b = code.as_bytes();
    let mut paths = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let start_of_word = i == 0 || !is_ident(b[i - 1]) && b[i - 1] != b':';
        let head = ["crate", "super", "self"].into_iter().find(|h| start_of_word && code[i..].starts_with(h) && code[i + h.len()..].starts_with("::"));
        let Some(head) = head else {
            i += 1;
            continue;
        };
        let base: Vec<String> = match head {
            "crate" => Vec::new(),
            "super" => here[..here.len().saturating_sub(1)].to_vec(),
            _ => here.to_vec(),
        };
        i = tree(b, i + head.len(), base, &mut paths);
    }
    paths
}

/// Reads a path's tail from `::` at `i` on (segments, and `{a, b::c}`
/// groups, nested), adding every path it names to `out`; returns the index
/// after it.
fn tree(b: &[u8], mut i: usize, mut path: Vec<String>, out: &mut Vec<Vec<String>>) -> usize {
    while b[i..].starts_with(b"::") {
        i = skip_space(b, i + 2);
        if b.get(i) == Some(&b'{') {
            i += 1;
            loop {
                i = skip_space(b, i);
                match b.get(i) {
                    None => return i,
                    Some(b'}') => return i + 1,
                    Some(b',') => i += 1,
                    Some(_) => {
                        let (word, after) = ident(b, i);
                        if word.is_empty() {
                            i += 1; // `*` or anything else: the group's module itself
                            out.push(path.clone());
                            continue;
                        }
                        let mut inner = path.clone();
                        step(&mut inner, word);
                        out.push(inner.clone());
                        i = tree(b, after, inner, out);
                        // `x as y`: skip the alias.
                        let j = skip_space(b, i);
                        if b[j..].starts_with(b"as ") {
                            i = ident(b, skip_space(b, j + 3)).1;
                        }
                    }
                }
            }
        }
        let (word, after) = ident(b, i);
        if word.is_empty() {
            break;
        }
        step(&mut path, word);
        i = after;
    }
    out.push(path);
    i
}

/// One segment further along a module path: `super` goes up, `self` stays.
fn step(path: &mut Vec<String>, word: String) {
    match word.as_str() {
        "super" => {
            path.pop();
        }
        "self" => {}
        _ => path.push(word),
    }
}

fn is_ident(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

fn ident(b: &[u8], i: usize) -> (String, usize) {
    let end = (i..b.len()).find(|&j| !is_ident(b[j])).unwrap_or(b.len());
    (String::from_utf8_lossy(&b[i..end]).into_owned(), end)
}

fn skip_space(b: &[u8], i: usize) -> usize {
    (i..b.len()).find(|&j| !b[j].is_ascii_whitespace()).unwrap_or(b.len())
}

/// `text` with `//` and `/* */` comments blanked and string literals emptied.
fn without_comments(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            let end = text[i + 2..].find("*/").map_or(b.len(), |e| i + 2 + e + 2);
            i = end;
        } else if b[i..].starts_with(b"r#\"") {
            let end = text[i + 3..].find("\"#").map_or(b.len(), |e| i + 3 + e + 2);
            out.extend_from_slice(b"\"\"");
            i = end;
        } else if b[i] == b'\'' && (b.get(i + 2) == Some(&b'\'') || b.get(i + 1) == Some(&b'\\')) {
            // A character literal (`'"'`, `'\''`), not a lifetime.
            let end = if b[i + 1] == b'\\' { (i + 3..b.len()).find(|&j| b[j] == b'\'').map_or(b.len(), |j| j + 1) } else { i + 3 };
            out.extend_from_slice(b"' '");
            i = end;
        } else if b[i] == b'"' {
            out.push(b'"');
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            out.push(b'"');
            i += 1;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// `code` without the items marked `#[cfg(test)]`: up to the matching
/// brace of their body, or their `;`.
fn without_tests(code: &str) -> String {
    let mut out = String::with_capacity(code.len());
    let mut rest = code;
    while let Some(at) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..at]);
        let item = &rest[at + "#[cfg(test)]".len()..];
        let (mut depth, mut end) = (0usize, item.len());
        for (j, c) in item.char_indices() {
            match c {
                ';' if depth == 0 => {
                    end = j + 1;
                    break;
                }
                '{' => depth += 1,
                '}' => {
                    depth = depth.saturating_sub(1);
                    if depth == 0 {
                        end = j + 1;
                        break;
                    }
                }
                _ => {}
            }
        }
        rest = &item[end..];
    }
    out.push_str(rest);
    out
}

/// Tarjan's strongly connected components of the graph `edges` (node `i`
/// points to `edges[i]`).
fn strongly_connected(edges: &[BTreeSet<usize>]) -> Vec<Vec<usize>> {
    struct State<'a> {
        edges: &'a [BTreeSet<usize>],
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        on_stack: Vec<bool>,
        stack: Vec<usize>,
        next: usize,
        found: Vec<Vec<usize>>,
    }
    fn visit(s: &mut State, v: usize) {
        s.index[v] = Some(s.next);
        s.low[v] = s.next;
        s.next += 1;
        s.stack.push(v);
        s.on_stack[v] = true;
        for &w in s.edges[v].iter() {
            match s.index[w] {
                None => {
                    visit(s, w);
                    s.low[v] = s.low[v].min(s.low[w]);
                }
                Some(iw) if s.on_stack[w] => s.low[v] = s.low[v].min(iw),
                Some(_) => {}
            }
        }
        if Some(s.low[v]) == s.index[v] {
            let mut component = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack[w] = false;
                component.push(w);
                if w == v {
                    break;
                }
            }
            s.found.push(component);
        }
    }
    let n = edges.len();
    let mut s = State { edges, index: vec![None; n], low: vec![0; n], on_stack: vec![false; n], stack: Vec::new(), next: 0, found: Vec::new() };
    for v in 0..n {
        if s.index[v].is_none() {
            visit(&mut s, v);
        }
    }
    s.found
}

/// Checks every crate under `root`: prints each cycle, and fails if there
/// is one.
pub fn check(root: &Path) -> Result<(), String> {
    let mut found = Vec::new();
    for src in CRATES {
        for cycle in Crate::read(&root.join(src))?.cycles() {
            let line = format!("{src}: {}", cycle.join(", "));
            eprintln!("module cycle: {line}");
            found.push(line);
        }
    }
    if found.is_empty() { Ok(()) } else { Err(format!("{} module cycle(s): {}", found.len(), found.join("; "))) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn krate(files: &[(&str, &str)]) -> Crate {
        Crate { files: files.iter().map(|(p, t)| (module_path(Path::new(p)), t.to_string())).collect() }
    }

    #[test]
    fn two_modules_that_name_each_other_are_a_cycle() {
        let c = krate(&[
            ("lib.rs", "mod a; mod b; mod c;"),
            ("a.rs", "use crate::b::Thing;"),
            ("b.rs", "pub struct Thing; fn f() { crate::a::g() }"),
            ("c.rs", "use crate::a::X;"),
        ]);
        assert_eq!(c.cycles(), [["a", "b"]]);
    }

    #[test]
    fn longer_loops_groups_super_and_self_are_followed() {
        let c = krate(&[
            ("lib.rs", ""),
            ("x/mod.rs", "use self::{p::P, q::{self, Q}};"),
            ("x/p.rs", "use super::r::R;"),
            ("x/r.rs", "use crate::x::q::Q as Alias;"),
            ("x/q.rs", "use super::super::x::p;"),
        ]);
        assert_eq!(c.cycles(), [["x::p", "x::q", "x::r"]]);
    }

    #[test]
    fn a_tree_has_no_cycle_and_tests_and_comments_do_not_count() {
        let c = krate(&[
            ("lib.rs", "pub mod a; pub mod b;"),
            ("a.rs", "use crate::b::B; // crate::b and back"),
            ("b/mod.rs", "pub struct B;\n/* use crate::a::A; */\n#[cfg(test)]\nmod tests { use crate::a::A; }\nconst S: &str = \"crate::a::A\";"),
        ]);
        assert!(c.cycles().is_empty(), "{:?}", c.cycles());
        // A path to something the root defines is an edge to the root.
        let rooted = krate(&[("lib.rs", "use crate::a::f;\npub struct R;"), ("a.rs", "use crate::R;")]);
        assert_eq!(rooted.cycles(), [["a", "crate"]]);
        // Code after a quote in a character literal is still read.
        let quoted = krate(&[("lib.rs", ""), ("a.rs", "use crate::b::B;"), ("b.rs", "const Q: u8 = b'\"'; const E: char = '\\''; fn f() { crate::a::g() }")]);
        assert_eq!(quoted.cycles(), [["a", "b"]]);
    }

    #[test]
    fn the_repository_has_no_cycle_but_the_known_ones() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        check(root).unwrap();
    }
}
