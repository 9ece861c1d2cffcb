//! The architecture's invariants, checked on the source tree (ARCHITECTURE.md, "Invariants"):
//! the library's layers import only downwards, sibling modules form no cycles, only `src/api/`
//! knows axum, no library module imports the CLI, no source file is over 700 lines, and every
//! module opens with a `//!` doc. The physics' independence of tokio and sqlx is checked by
//! `scripts/check-architecture.sh` with `cargo tree`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The library's top-level modules, lowest layer first; a module may import from lower layers
/// and from itself, never from its own layer's other modules or from above.
const LAYERS: &[(&str, u32)] = &[
    ("plot", 0),
    ("comfort", 1),
    ("env", 2),
    ("agent", 3),
    ("train", 4),
    ("config", 4),
    ("experiment", 5),
    ("service", 5),
    ("api", 6),
    ("cli", 7),
];

/// The longest a source file may be.
const MAX_LINES: usize = 700;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap().flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// The non-test part of a source file: everything before its `#[cfg(test)]` module.
fn non_test(text: &str) -> &str {
    text.find("#[cfg(test)]\nmod tests").map_or(text, |i| &text[..i])
}

/// The identifiers that follow `prefix` in `text` (`crate::` → `agent`, `env`, …).
fn paths_after<'a>(text: &'a str, prefix: &str) -> Vec<&'a str> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find(prefix) {
        let before = rest[..i].chars().next_back();
        rest = &rest[i + prefix.len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let end = rest
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        out.push(&rest[..end]);
    }
    out
}

/// The top-level module a library file belongs to (`src/agent/ddpg/mod.rs` → `agent`).
fn top_module(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel
        .components()
        .next()?
        .as_os_str()
        .to_string_lossy()
        .into_owned();
    let name = first.trim_end_matches(".rs").to_owned();
    (name != "lib" && name != "main").then_some(name)
}

fn layer(name: &str) -> Option<u32> {
    LAYERS.iter().find(|(n, _)| *n == name).map(|(_, l)| *l)
}

#[test]
fn every_top_level_module_has_a_layer() {
    let src = root().join("src");
    let tops: BTreeSet<String> = rust_files(&src)
        .iter()
        .filter_map(|f| top_module(&src, f))
        .collect();
    for top in &tops {
        assert!(
            layer(top).is_some(),
            "src/{top} has no layer in tests/it/architecture.rs: add it to LAYERS"
        );
    }
}

#[test]
fn library_modules_import_only_from_lower_layers() {
    let src = root().join("src");
    let mut violations = Vec::new();
    for file in rust_files(&src) {
        let Some(top) = top_module(&src, &file) else {
            continue;
        };
        let Some(own) = layer(&top) else { continue };
        let text = std::fs::read_to_string(&file).unwrap();
        for target in paths_after(non_test(&text), "crate::") {
            let Some(theirs) = layer(target) else { continue };
            if target != top && theirs >= own {
                violations.push(format!(
                    "{} imports crate::{target}",
                    file.strip_prefix(root()).unwrap().display()
                ));
            }
        }
    }
    violations.sort();
    violations.dedup();
    assert!(
        violations.is_empty(),
        "imports of a layer not below the importer's:\n{}",
        violations.join("\n")
    );
}

/// Sibling modules directly under `dir` (files and folders) and which siblings each references.
fn sibling_graph(dir: &Path, parent_path: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut siblings = BTreeSet::new();
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        if name == "mod" || (path.is_file() && path.extension().is_none_or(|e| e != "rs")) {
            continue;
        }
        siblings.insert(name);
    }
    let mut graph = BTreeMap::new();
    for name in &siblings {
        let as_file = dir.join(format!("{name}.rs"));
        let files = if as_file.is_file() {
            vec![as_file.clone()]
        } else {
            rust_files(&dir.join(name))
        };
        let mut refs = BTreeSet::new();
        for file in files {
            let text = std::fs::read_to_string(&file).unwrap();
            let text = non_test(&text);
            let mut targets = paths_after(text, &format!("{parent_path}::"));
            if file == as_file || file.ends_with(format!("{name}/mod.rs")) {
                targets.extend(paths_after(text, "super::"));
                // `use super::{a, b}` names several siblings at once.
                for group in text.split("super::{").skip(1) {
                    let inner = &group[..group.find('}').unwrap_or(0)];
                    targets.extend(
                        inner
                            .split(',')
                            .map(|p| p.trim().split("::").next().unwrap_or("")),
                    );
                }
            }
            refs.extend(
                targets
                    .into_iter()
                    .filter(|t| t != name && siblings.contains(*t))
                    .map(str::to_owned),
            );
        }
        graph.insert(name.clone(), refs);
    }
    graph
}

fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|n| n == node) {
            let mut cycle = path[i..].to_vec();
            cycle.push(node.to_owned());
            return Some(cycle);
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.to_owned());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(cycle) = visit(next, graph, path, done) {
                return Some(cycle);
            }
        }
        path.pop();
        done.insert(node.to_owned());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|n| visit(n, graph, &mut Vec::new(), &mut done))
}

#[test]
fn sibling_modules_form_no_cycles() {
    let src = root().join("src");
    let mut cycles = Vec::new();
    for (top, _) in LAYERS {
        let dir = src.join(top);
        if dir.is_dir() {
            if let Some(cycle) = find_cycle(&sibling_graph(&dir, &format!("crate::{top}"))) {
                cycles.push(format!("{top}: {}", cycle.join(" → ")));
            }
        }
    }
    assert!(cycles.is_empty(), "module cycles:\n{}", cycles.join("\n"));
}

#[test]
fn the_cycle_check_finds_a_cycle() {
    let mut graph = BTreeMap::new();
    graph.insert("a".to_owned(), BTreeSet::from(["b".to_owned()]));
    graph.insert("b".to_owned(), BTreeSet::from(["a".to_owned()]));
    assert_eq!(find_cycle(&graph).unwrap(), ["a", "b", "a"]);
    graph.insert("b".to_owned(), BTreeSet::new());
    assert_eq!(find_cycle(&graph), None);
}

#[test]
fn only_the_api_and_the_service_benchmark_know_axum_and_nothing_imports_the_cli() {
    let src = root().join("src");
    let mut violations = Vec::new();
    for file in rust_files(&src) {
        let rel = file
            .strip_prefix(root())
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let text = std::fs::read_to_string(&file).unwrap();
        let http_allowed = rel.starts_with("src/api/") || rel.starts_with("src/cli/bench");
        if !http_allowed && text.contains("axum") {
            violations.push(format!("{rel} names axum"));
        }
        if !rel.starts_with("src/cli/") && rel != "src/main.rs" && text.contains("crate::cli") {
            violations.push(format!("{rel} imports crate::cli"));
        }
    }
    assert!(violations.is_empty(), "{}", violations.join("\n"));
}

#[test]
fn no_source_file_is_over_the_line_limit_and_every_one_has_a_module_doc() {
    let mut problems = Vec::new();
    for dir in ["src", "simulator/src"] {
        for file in rust_files(&root().join(dir)) {
            let rel = file.strip_prefix(root()).unwrap().display().to_string();
            let text = std::fs::read_to_string(&file).unwrap();
            let lines = text.lines().count();
            if lines > MAX_LINES {
                problems.push(format!("{rel}: {lines} lines (at most {MAX_LINES})"));
            }
            if !text.trim_start().starts_with("//!") {
                problems.push(format!("{rel}: no //! module doc at the top"));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
