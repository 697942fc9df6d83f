//! The layout rule of every crate: no two of its modules import each other.
//! Shared types live in one module that the others import; a crate root (or
//! a parent module) defines nothing that a module it imports from imports
//! back. Re-exporting a child's items (`pub use child::…`, the façade of a
//! parent) is not an import: the parent's code does not depend on them.
//!
//! The sources are read as text: `crate::a::…`, `super::…` and a parent's
//! `child::…` paths (also inside `use crate::{…}` groups) outside comments,
//! re-exports and the test module are the imports.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module's path inside its crate (empty: the crate root).
type ModulePath = Vec<String>;

fn workspace() -> PathBuf {
    let tests = Path::new(env!("CARGO_MANIFEST_DIR"));
    tests.parent().unwrap_or(tests).to_path_buf()
}

fn rust_files(dir: &Path, found: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, found);
        } else if path.extension().is_some_and(|e| e == "rs") {
            found.push(path);
        }
    }
}

fn module_path(src: &Path, file: &Path) -> ModulePath {
    let relative = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: ModulePath = relative
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// The code of a file without comment lines, re-exports and its test
/// module.
fn code(text: &str) -> String {
    let mut kept = String::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let trimmed = line.trim_start();
        if trimmed == "#[cfg(test)]"
            && lines
                .peek()
                .is_some_and(|next| next.trim_start().starts_with("mod tests"))
        {
            break;
        }
        let reexport = ["pub use ", "pub(crate) use ", "pub(super) use "]
            .iter()
            .any(|p| trimmed.starts_with(p));
        if reexport {
            // A re-export may continue over lines, up to its `;`.
            let mut statement = line;
            while !statement.trim_end().ends_with(';') {
                match lines.next() {
                    Some(next) => statement = next,
                    None => break,
                }
            }
            continue;
        }
        if !trimmed.starts_with("//") {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    kept
}

/// The identifier paths that follow each occurrence of `prefix` (a
/// `{…}` group gives one path per entry).
fn paths_after(code: &str, prefix: &str) -> Vec<Vec<String>> {
    let is_ident = |c: char| c.is_alphanumeric() || c == '_';
    let mut paths = Vec::new();
    for (at, _) in code.match_indices(prefix) {
        if code[..at].ends_with(|c: char| is_ident(c) || c == ':') {
            continue;
        }
        let rest = &code[at + prefix.len()..];
        let entries: Vec<&str> = match rest.strip_prefix('{') {
            Some(group) => group[..group.find('}').unwrap_or(group.len())]
                .split(',')
                .collect(),
            None => vec![rest],
        };
        for entry in entries {
            let entry = entry.trim_start();
            let end = entry
                .find(|c: char| !(is_ident(c) || c == ':'))
                .unwrap_or(entry.len());
            let path: Vec<String> = entry[..end]
                .split("::")
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .collect();
            if !path.is_empty() {
                paths.push(path);
            }
        }
    }
    paths
}

/// Items a file defines at its top level (`pub`, `pub(crate)` or private).
fn top_level_items(code: &str) -> BTreeSet<String> {
    let mut items = BTreeSet::new();
    for line in code.lines() {
        let line = line
            .strip_prefix("pub(crate) ")
            .or_else(|| line.strip_prefix("pub "))
            .unwrap_or(line);
        for keyword in [
            "struct ", "enum ", "fn ", "const ", "static ", "trait ", "type ",
        ] {
            if let Some(rest) = line.strip_prefix(keyword) {
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                items.insert(name);
            }
        }
    }
    items
}

/// The pairs of modules of the crate in `src` that import each other.
fn two_way_imports(src: &Path) -> Vec<(ModulePath, ModulePath)> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeMap<ModulePath, String> = files
        .iter()
        .map(|file| {
            let text = std::fs::read_to_string(file).unwrap();
            (module_path(src, file), code(&text))
        })
        .collect();
    let root_items = modules
        .get(&Vec::new())
        .map(|c| top_level_items(c))
        .unwrap_or_default();
    let mut edges = BTreeSet::new();
    for (module, code) in &modules {
        let mut targets: Vec<Vec<String>> = paths_after(code, "crate::");
        let parent = &module[..module.len().saturating_sub(1)];
        targets.extend(paths_after(code, "super::").into_iter().map(|path| {
            let mut full = parent.to_vec();
            full.extend(path);
            full
        }));
        for child in modules
            .keys()
            .filter(|m| m.len() == module.len() + 1 && m.starts_with(module))
        {
            let name = child.last().unwrap();
            targets.extend(
                paths_after(code, &format!("{name}::"))
                    .into_iter()
                    .map(|path| {
                        let mut full = child.clone();
                        full.extend(path);
                        full
                    }),
            );
        }
        for target in targets {
            // The longest module prefix of the path is the module it
            // imports from; an item of the root is an import of the root.
            let imported = (1..=target.len())
                .rev()
                .map(|n| target[..n].to_vec())
                .find(|prefix| modules.contains_key(prefix))
                .or_else(|| root_items.contains(&target[0]).then(Vec::new));
            if let Some(imported) = imported.filter(|m| m != module) {
                edges.insert((module.clone(), imported));
            }
        }
    }
    edges
        .iter()
        .filter(|(a, b)| a < b && edges.contains(&(b.clone(), a.clone())))
        .cloned()
        .collect()
}

#[test]
fn no_two_modules_of_a_crate_import_each_other() {
    let mut crates = Vec::new();
    for group in ["shared", "services"] {
        for entry in std::fs::read_dir(workspace().join(group)).unwrap() {
            let dir = entry.unwrap().path();
            if dir.join("Cargo.toml").exists() && dir.join("src").is_dir() {
                crates.push(dir.join("src"));
            }
        }
    }
    assert!(crates.len() > 10, "{crates:?}");
    let cycles: Vec<String> = crates
        .iter()
        .flat_map(|src| {
            two_way_imports(src).into_iter().map(move |(a, b)| {
                format!("{}: {} <-> {}", src.display(), a.join("::"), b.join("::"))
            })
        })
        .collect();
    assert!(
        cycles.is_empty(),
        "modules that import each other:\n{}",
        cycles.join("\n")
    );
}

#[test]
fn the_checker_sees_a_cycle_through_a_group_import_and_the_root() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::write(
        src.join("lib.rs"),
        "mod a;\nmod b;\npub use b::{\n    Thing,\n};\npub struct Shared;\nfn run() { a::go(); }\n",
    )
    .unwrap();
    std::fs::write(
        src.join("a.rs"),
        "use crate::{b::Thing, Shared};\npub fn go() {}\n",
    )
    .unwrap();
    std::fs::write(
        src.join("b.rs"),
        "// use crate::a::go; (a comment)\nuse crate::a::go;\nuse crate::Shared;\npub struct Thing;\n",
    )
    .unwrap();
    let mut cycles = two_way_imports(src);
    cycles.sort();
    let names: Vec<(String, String)> = cycles
        .into_iter()
        .map(|(a, b)| (a.join("::"), b.join("::")))
        .collect();
    assert_eq!(
        names,
        [
            ("".to_string(), "a".to_string()),
            ("a".to_string(), "b".to_string())
        ]
    );
}
