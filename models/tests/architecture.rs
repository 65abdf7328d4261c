//! The floor plan of `models`, checked: the import graph between its modules (one per file) has
//! no cycle, and `lti/` imports nothing of the project.
//!
//! The graph is read from the source text: every `crate::a::b` and `super::b` path outside the
//! `#[cfg(test)]` module and outside comments is an edge from the file to the module it names.
//! A wing's `mod.rs` only declares its files and re-exports their items, so a path through a
//! re-export (`crate::plant::Plant`) is an edge to the file the item lives in (`plant/linear`),
//! and `mod.rs` itself is no node of the graph.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Module paths (`"plant/linear"`) and the text of their non-test, non-comment code.
fn sources() -> BTreeMap<String, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    collect(&root, &mut files);
    files
        .into_iter()
        .map(|f| {
            let rel = f.strip_prefix(&root).unwrap().with_extension("");
            let name = rel.to_str().unwrap().trim_end_matches("/mod").to_string();
            let text = std::fs::read_to_string(&f).unwrap();
            let code = text.split("#[cfg(test)]\nmod tests").next().unwrap();
            let code: Vec<&str> = code.lines().map(|l| l.split("//").next().unwrap()).collect();
            (name, code.join("\n"))
        })
        .collect()
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            collect(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Which file each name a wing's `mod.rs` re-exports comes from: `("plant", "Plant") -> "plant/linear"`.
fn reexports(src: &BTreeMap<String, String>) -> BTreeMap<(String, String), String> {
    let mut map = BTreeMap::new();
    for (module, code) in src {
        for line in code.lines().filter_map(|l| l.trim().strip_prefix("pub use ")) {
            let Some((sub, names)) = line.trim_end_matches(';').split_once("::") else { continue };
            for name in names.trim_matches(|c| c == '{' || c == '}').split(',') {
                map.insert((module.clone(), name.trim().to_string()), format!("{module}/{sub}"));
            }
        }
    }
    map
}

/// The module a path `segments` (after `crate::`) names: the longest prefix that is a module,
/// followed through a wing's re-export when it stops at the wing.
fn resolve(
    segments: &[&str],
    src: &BTreeMap<String, String>,
    re: &BTreeMap<(String, String), String>,
) -> Option<String> {
    for n in (1..=segments.len()).rev() {
        let module = segments[..n].join("/");
        if src.contains_key(&module) {
            if let Some(item) = segments.get(n) {
                if let Some(file) = re.get(&(module.clone(), item.to_string())) {
                    return Some(file.clone());
                }
            }
            return Some(module);
        }
    }
    None
}

/// The edges of the import graph: module -> modules it names.
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = sources();
    let re = reexports(&src);
    let mut edges = BTreeMap::new();
    for (module, code) in &src {
        // `super::` of `a/b.rs` is `a`; of a wing's `mod.rs` or of a top-level file, the crate.
        let parent: Vec<&str> = module.rsplit_once('/').map_or(Vec::new(), |(p, _)| p.split('/').collect());
        let mut out = BTreeSet::new();
        for (anchor, rest) in references(code) {
            let mut segments = if anchor == "super" { parent.clone() } else { Vec::new() };
            segments.extend(rest);
            if let Some(target) = resolve(&segments, &src, &re).filter(|t| t != module) {
                out.insert(target);
            }
        }
        edges.insert(module.clone(), out);
    }
    edges
}

/// Every `crate::a::b`, `$crate::a::b`, `super::b` path in `code`, with brace lists expanded:
/// `crate::plant::{Param, Plant}` gives `crate::plant::Param` and `crate::plant::Plant`.
fn references(code: &str) -> Vec<(&'static str, Vec<&str>)> {
    let mut all = Vec::new();
    for anchor in ["crate::", "super::"] {
        let mut rest = code;
        while let Some(i) = rest.find(anchor) {
            let before = rest[..i].chars().last();
            let after = &rest[i + anchor.len()..];
            rest = after;
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            let end = after.find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':')).unwrap_or(after.len());
            let path: Vec<&str> = after[..end].split("::").filter(|s| !s.is_empty()).collect();
            let name = if anchor == "crate::" { "crate" } else { "super" };
            if after[end..].starts_with('{') {
                let close = after[end..].find('}').map_or(after.len(), |j| end + j);
                let items = after[end + 1..close].split(',').map(str::trim).filter(|s| !s.is_empty());
                all.extend(items.map(|item| {
                    let mut p = path.clone();
                    p.extend(item.split("::").map(|s| s.split_whitespace().next().unwrap_or("")));
                    (name, p)
                }));
            } else {
                all.push((name, path));
            }
        }
    }
    all
}

/// A cycle of `edges`, if there is one (depth-first search).
fn find_cycle(edges: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = stack.iter().position(|n| n == node) {
            let mut cycle = stack[i..].to_vec();
            cycle.push(node.to_string());
            return Some(cycle);
        }
        if done.contains(node) {
            return None;
        }
        stack.push(node.to_string());
        for next in edges.get(node).into_iter().flatten() {
            if let Some(c) = visit(next, edges, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(node.to_string());
        None
    }
    let mut done = BTreeSet::new();
    edges.keys().find_map(|n| visit(n, edges, &mut Vec::new(), &mut done))
}

#[test]
fn the_module_graph_has_no_cycle() {
    let edges = graph();
    assert!(edges.len() > 30, "the graph should hold every file of models/src: {:?}", edges.keys());
    // The graph sees real imports: the engine uses the bounds and the plant samplers.
    assert!(edges["qft/engine"].contains("qft/bounds"), "{:?}", edges["qft/engine"]);
    assert!(edges["qft/templates"].contains("plant/samplers"), "{:?}", edges["qft/templates"]);
    assert_eq!(find_cycle(&edges), None);
}

#[test]
fn a_wing_mod_rs_only_declares_and_reexports() {
    // So that the graph above sees every import: a relative path in a `mod.rs` (`sub::item`)
    // would be an edge this scan cannot see.
    let src = sources();
    for wing in ["lti", "plant", "qft", "fmi2", "fmu"] {
        for line in src[wing].lines().map(str::trim).filter(|l| !l.is_empty()) {
            let ok = ["pub mod ", "mod ", "pub use ", "#[cfg("].iter().any(|p| line.starts_with(p));
            assert!(ok, "{wing}/mod.rs holds code: `{line}`; put it in a file of its own");
        }
    }
}

#[test]
fn lti_imports_nothing_of_the_project() {
    for (module, targets) in graph().iter().filter(|(m, _)| m.starts_with("lti")) {
        let outside: Vec<_> = targets.iter().filter(|t| !t.starts_with("lti")).collect();
        assert!(outside.is_empty(), "{module} imports {outside:?}");
    }
}

#[test]
fn wings_import_only_what_their_mod_rs_allows() {
    // Wing -> the wings (and leaves) it may import, as each `mod.rs` says.
    let allowed: [(&str, &[&str]); 5] = [
        ("lti", &[]),
        ("plant", &["lti", "files"]),
        ("qft", &["lti", "plant", "paper", "files"]),
        ("fmi2", &[]),
        ("fmu", &["lti", "plant", "qft", "compensator", "fmi2"]),
    ];
    let wing = |m: &str| m.split('/').next().unwrap().to_string();
    for (module, targets) in graph() {
        let Some((_, may)) = allowed.iter().find(|(w, _)| *w == wing(&module)) else { continue };
        for t in targets.iter().filter(|t| wing(t) != wing(&module)) {
            assert!(may.contains(&wing(t).as_str()), "{module} imports {t}, outside what its wing may import");
        }
    }
}
