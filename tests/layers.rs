//! The crate's layers import downward only (docs/architecture.md has the picture): each
//! top-level module of `src/` has a floor, and a `crate::` path in a module may name only
//! modules on lower floors (its own submodules aside). Doc links count: a doc that points up
//! is a dependency a reader follows. Also: no code or test reads outside the repository.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Floor of every top-level module, bottom up: leaves (facts shared with the shaders, limits,
/// errors, file helpers), GPU plumbing and probe decoding, then the pipeline in its order.
const FLOORS: &[(&str, u32)] = &[
    ("codes", 0),
    ("limits", 0),
    ("error", 1),
    ("files", 2),
    ("gpu", 3),
    ("probe", 3),
    ("ibl", 4),
    ("scene", 5),
    ("bake", 6),
    ("render", 6),
    ("post", 6),
    ("quality", 7),
    ("session", 8),
    ("output", 9),
    ("bench", 10),
    ("app", 10),
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The top-level module a file of `src/` belongs to (`src/probe/hdr.rs` → `probe`); `None` for
/// the crate root and the binary.
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel.components().next()?.as_os_str().to_str()?.to_string();
    let name = first.strip_suffix(".rs").unwrap_or(&first).to_string();
    (name != "lib" && name != "main").then_some(name)
}

/// Every `crate::NAME` in the text, with its line number: code and doc comments, not `//`
/// remarks (which name files freely).
fn crate_paths(text: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if t.starts_with("//") && !t.starts_with("///") && !t.starts_with("//!") {
            continue;
        }
        let mut rest = line;
        while let Some(at) = rest.find("crate::") {
            let before = rest[..at].chars().next_back();
            rest = &rest[at + "crate::".len()..];
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue; // `$crate::` or an identifier ending in `crate`
            }
            let name: String = rest.chars().take_while(|c| c.is_ascii_lowercase() || *c == '_').collect();
            // `crate::name!` is a macro exported at the crate root, not a module
            if !name.is_empty() && !rest[name.len()..].starts_with('!') {
                found.push((i + 1, name));
            }
        }
    }
    found
}

/// Every import that runs up or sideways, as `file:line: a (floor) -> b (floor)`.
fn violations(src: &Path) -> Vec<String> {
    let floors: BTreeMap<&str, u32> = FLOORS.iter().copied().collect();
    let mut files = Vec::new();
    rust_files(src, &mut files);
    files.sort();
    let mut bad = Vec::new();
    for file in files {
        let Some(module) = module_of(src, &file) else { continue };
        let Some(&floor) = floors.get(module.as_str()) else {
            bad.push(format!("{}: module `{module}` has no floor in tests/layers.rs FLOORS", file.display()));
            continue;
        };
        let text = std::fs::read_to_string(&file).unwrap();
        for (line, target) in crate_paths(&text) {
            if target == module {
                continue;
            }
            match floors.get(target.as_str()) {
                Some(&to) if to < floor => {}
                Some(&to) => {
                    bad.push(format!("{}:{line}: {module} (floor {floor}) -> {target} (floor {to})", file.display()))
                }
                None => bad.push(format!("{}:{line}: {module} -> unknown module `{target}`", file.display())),
            }
        }
    }
    bad
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

#[test]
fn layers_import_downward_only() {
    let bad = violations(&src());
    assert!(bad.is_empty(), "imports that do not run downward:\n{}", bad.join("\n"));
}

/// Every module of src/ is in the table, and the table names no module that is gone.
#[test]
fn every_module_has_a_floor() {
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    let mut modules: Vec<String> = files.iter().filter_map(|f| module_of(&src(), f)).collect();
    modules.sort();
    modules.dedup();
    let mut table: Vec<String> = FLOORS.iter().map(|f| f.0.to_string()).collect();
    table.sort();
    assert_eq!(modules, table);
}

/// The check itself: an upward import, a sideways one and an unplaced module are caught; a
/// downward one, a submodule's own path and a `//` remark are not.
#[test]
fn the_check_catches_an_upward_import() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-tmp/layers-check");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("probe")).unwrap();
    std::fs::write(dir.join("probe/mod.rs"), "use crate::error::Error;\nuse crate::probe::x;\n// crate::app\n")
        .unwrap();
    std::fs::write(dir.join("gpu.rs"), "use crate::codes::Layout;\n").unwrap();
    assert!(violations(&dir).is_empty(), "{:?}", violations(&dir));

    std::fs::write(dir.join("probe/hdr.rs"), "fn f() { crate::scene::Mesh::x() }\n").unwrap();
    std::fs::write(dir.join("gpu.rs"), "/// See [`crate::probe::Layout`].\n").unwrap();
    std::fs::write(dir.join("newcomer.rs"), "\n").unwrap();
    let bad = violations(&dir);
    assert_eq!(bad.len(), 3, "{bad:?}");
    assert!(bad[0].contains("gpu.rs:1: gpu (floor 3) -> probe (floor 3)"), "{bad:?}");
    assert!(bad[1].contains("newcomer"), "{bad:?}");
    assert!(bad[2].contains("hdr.rs:1: probe (floor 3) -> scene (floor 5)"), "{bad:?}");
}

/// Tests and tools read only what the repository ships or makes: nothing under src/, tests/,
/// examples/ or pytools/ names the development folder beside the clone.
#[test]
fn nothing_reads_outside_the_repository() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // spelt out so that this file does not match itself
    let needle: String = ['.', '.', '/', 's', 'h', 'a', 'r', 'e', 'd'].iter().collect();
    let mut hits = Vec::new();
    for dir in ["src", "tests", "examples", "pytools/pytools", "pytools/tests"] {
        let mut stack = vec![root.join(dir)];
        while let Some(d) = stack.pop() {
            for entry in std::fs::read_dir(&d).unwrap() {
                let p = entry.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else if p.extension().is_some_and(|e| e == "rs" || e == "py" || e == "toml") {
                    let text = std::fs::read_to_string(&p).unwrap_or_default();
                    let joined = text.replace("\" / \"", "/").replace("\", \"", "/");
                    if joined.contains(&needle) {
                        hits.push(p.display().to_string());
                    }
                }
            }
        }
    }
    assert!(
        hits.is_empty(),
        "these read the development folder beside the clone (copy the input into assets/): {hits:?}"
    );
}
