//! The architecture as a test (docs/design.md §1): the crate graph goes one way, the core
//! pulls in no I/O or middleware crate, and no crate's top-level modules import each
//! other in a cycle.
//!
//! - A crate that depends on one above it fails [`crates_depend_only_on_the_crates_below_them`]
//!   (and, where it closes a loop, cargo itself refuses to build);
//! - a crate the core must not have (iceoryx2, zenoh, clap, zip, parquet, indicatif,
//!   signal-hook, …), even pulled in through another dependency, fails
//!   [`the_core_depends_on_no_io_middleware_or_cli_crate`], read from `Cargo.lock`;
//! - an import cycle between the top-level modules of any crate (say `run` uses
//!   `config` and `config` uses `run`) fails [`no_crate_has_an_import_cycle_between_its_top_level_modules`].

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The workspace's crates, bottom up, with the workspace crates each may depend on.
const LAYERS: &[(&str, &[&str])] = &[
    ("swarmshow-core", &[]),
    ("swarmshow-files", &[]),
    (
        "swarmshow-transport",
        &["swarmshow-core", "swarmshow-files"],
    ),
    ("swarmshow-formats", &["swarmshow-core", "swarmshow-files"]),
    (
        "swarmshow-runtime",
        &[
            "swarmshow-core",
            "swarmshow-files",
            "swarmshow-transport",
            "swarmshow-formats",
        ],
    ),
    (
        "swarmshow-tools",
        &[
            "swarmshow-core",
            "swarmshow-files",
            "swarmshow-transport",
            "swarmshow-formats",
            "swarmshow-runtime",
        ],
    ),
];

/// Crates the core must not reach, directly or through another dependency. (The lock
/// file lists every platform's dependencies, so a low-level crate such as `libc`, which
/// the standard library's neighbours pull in on some targets, is not listed.)
const NOT_IN_CORE: &[&str] = &[
    "iceoryx2",
    "zenoh",
    "clap",
    "zip",
    "parquet",
    "indicatif",
    "signal-hook",
    "plotters",
    "crossbeam-channel",
];

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn manifest(dir: &Path) -> toml::Table {
    let path = dir.join("Cargo.toml");
    toml::from_str(&read(&path)).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The workspace crates a manifest names in `[dependencies]` (dev-dependencies may
/// reach up: a test can use what it tests from above).
fn workspace_deps(m: &toml::Table) -> BTreeSet<String> {
    m.get("dependencies")
        .and_then(|d| d.as_table())
        .map(|d| {
            d.keys()
                .filter(|k| k.starts_with("swarmshow"))
                .cloned()
                .collect()
        })
        .unwrap_or_default()
}

/// Crate directory of each workspace crate, by package name.
fn crate_dirs() -> BTreeMap<String, PathBuf> {
    let mut dirs = BTreeMap::new();
    for entry in std::fs::read_dir(repo().join("crates")).expect("crates/") {
        let dir = entry.expect("entry").path();
        if dir.join("Cargo.toml").is_file() {
            let m = manifest(&dir);
            let name = m["package"]["name"].as_str().expect("name").to_string();
            dirs.insert(name, dir);
        }
    }
    dirs
}

#[test]
fn crates_depend_only_on_the_crates_below_them() {
    let dirs = crate_dirs();
    let known: BTreeSet<&str> = LAYERS.iter().map(|(n, _)| *n).collect();
    let found: BTreeSet<&str> = dirs.keys().map(String::as_str).collect();
    assert_eq!(
        found, known,
        "every crate under crates/ has a place in LAYERS, and every layer a crate"
    );
    for (name, allowed) in LAYERS {
        let deps = workspace_deps(&manifest(&dirs[*name]));
        let wrong: Vec<&String> = deps
            .iter()
            .filter(|d| !allowed.contains(&d.as_str()))
            .collect();
        assert!(
            wrong.is_empty(),
            "{name} depends on {wrong:?}; it may depend only on {allowed:?} (docs/design.md §1)"
        );
    }
}

/// Every package `root` reaches through its dependencies in `Cargo.lock`.
fn closure(lock: &toml::Table, root: &str) -> BTreeSet<String> {
    let packages = lock["package"].as_array().expect("[[package]]");
    let deps_of = |name: &str| -> Vec<String> {
        packages
            .iter()
            .filter(|p| p["name"].as_str() == Some(name))
            .flat_map(|p| {
                p.get("dependencies")
                    .and_then(|d| d.as_array())
                    .cloned()
                    .unwrap_or_default()
            })
            // "name" or "name version" or "name version (source)"
            .filter_map(|d| {
                d.as_str()
                    .map(|s| s.split(' ').next().unwrap_or(s).to_string())
            })
            .collect()
    };
    let mut seen = BTreeSet::new();
    let mut todo = vec![root.to_string()];
    while let Some(p) = todo.pop() {
        for d in deps_of(&p) {
            if seen.insert(d.clone()) {
                todo.push(d);
            }
        }
    }
    seen
}

#[test]
fn the_core_depends_on_no_io_middleware_or_cli_crate() {
    let lock: toml::Table = toml::from_str(&read(&repo().join("Cargo.lock"))).expect("Cargo.lock");
    let core = closure(&lock, "swarmshow-core");
    assert!(core.contains("nalgebra"), "the closure was read: {core:?}");
    let bad: Vec<&&str> = NOT_IN_CORE.iter().filter(|c| core.contains(**c)).collect();
    assert!(bad.is_empty(), "swarmshow-core reaches {bad:?}");
    // And the crates above do reach them, so the test reads the lock file right.
    let runtime = closure(&lock, "swarmshow-runtime");
    for c in ["iceoryx2", "indicatif", "signal-hook", "zip"] {
        assert!(runtime.contains(c), "swarmshow-runtime should reach {c}");
    }
}

/// The top-level module of `rel` (a path under `src/`), or None for the crate root.
fn top_module(rel: &Path) -> Option<String> {
    let first = rel.components().next()?.as_os_str().to_str()?.to_string();
    match first.strip_suffix(".rs") {
        Some("lib" | "main") => None,
        Some(m) => Some(m.to_string()),
        None => Some(first),
    }
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("dir") {
        let p = entry.expect("entry").path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The names `text` uses as `crate::NAME`, also inside `use crate::{a::X, b}` groups.
/// Test modules (from the first `#[cfg(test)]` on) and line comments are left out.
fn crate_refs(text: &str) -> BTreeSet<String> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let code: String = code
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n");
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut refs = BTreeSet::new();
    for (i, _) in code.match_indices("crate::") {
        if i > 0 && code[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_') {
            continue; // `swarmshow_crate::`, not `crate::`
        }
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            // Top-level items of the group: split at commas outside nested braces.
            let mut depth = 0;
            let mut item = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        refs.insert(ident(item.trim()));
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                item.push(c);
            }
            refs.insert(ident(item.trim()));
        } else {
            refs.insert(ident(rest));
        }
    }
    refs
}

/// The strongly connected groups of more than one module (Tarjan's algorithm).
fn cycles(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct Tarjan<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    impl<'a> Tarjan<'a> {
        fn visit(&mut self, v: &'a str) {
            let i = self.index.len();
            self.index.insert(v, i);
            self.low.insert(v, i);
            self.stack.push(v);
            self.on.insert(v);
            for w in &self.edges[v] {
                let w = w.as_str();
                if !self.index.contains_key(w) {
                    self.visit(w);
                    let lw = self.low[w];
                    let lv = self.low.get_mut(v).expect("visited");
                    *lv = (*lv).min(lw);
                } else if self.on.contains(w) {
                    let iw = self.index[w];
                    let lv = self.low.get_mut(v).expect("visited");
                    *lv = (*lv).min(iw);
                }
            }
            if self.low[v] == self.index[v] {
                let mut group = Vec::new();
                while let Some(w) = self.stack.pop() {
                    self.on.remove(w);
                    group.push(w.to_string());
                    if w == v {
                        break;
                    }
                }
                if group.len() > 1 {
                    group.sort();
                    self.out.push(group);
                }
            }
        }
    }
    let mut t = Tarjan {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in edges.keys() {
        if !t.index.contains_key(v.as_str()) {
            t.visit(v);
        }
    }
    t.out
}

/// The module graph of the crate whose sources are under `src`.
fn module_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeSet<String> = files
        .iter()
        .filter_map(|f| top_module(f.strip_prefix(src).expect("under src")))
        .collect();
    let mut edges: BTreeMap<String, BTreeSet<String>> = modules
        .iter()
        .map(|m| (m.clone(), BTreeSet::new()))
        .collect();
    for f in &files {
        let Some(from) = top_module(f.strip_prefix(src).expect("under src")) else {
            continue;
        };
        for to in crate_refs(&read(f)) {
            if to != from && modules.contains(&to) {
                edges.get_mut(&from).expect("module").insert(to);
            }
        }
    }
    edges
}

#[test]
fn no_crate_has_an_import_cycle_between_its_top_level_modules() {
    let mut srcs: Vec<(String, PathBuf)> = crate_dirs()
        .into_iter()
        .map(|(name, dir)| (name, dir.join("src")))
        .collect();
    srcs.push(("swarmshow".into(), repo().join("src")));
    srcs.push(("swarmshow (bin)".into(), repo().join("bins/swarmshow")));
    let mut found = Vec::new();
    for (name, src) in &srcs {
        let graph = module_graph(src);
        assert!(
            !graph.is_empty() || name.starts_with("swarmshow"),
            "{name}: no modules"
        );
        for group in cycles(&graph) {
            found.push(format!("{name}: {}", group.join(" ↔ ")));
        }
    }
    assert!(found.is_empty(), "import cycles: {found:#?}");
}

#[test]
fn the_cycle_finder_finds_a_cycle_and_the_reference_reader_reads_groups() {
    // The checks above pass on a clean tree; this shows they would fail on a bad one.
    let refs = crate_refs(
        "use crate::{config::{A, B}, run::X, Vec3};\nlet y = crate::log::f(); // crate::view\n\
         use swarmshow_crate::nope;\n#[cfg(test)]\nuse crate::analysis;",
    );
    let want: BTreeSet<String> = ["config", "run", "Vec3", "log"].map(String::from).into();
    assert_eq!(refs, want);
    let graph: BTreeMap<String, BTreeSet<String>> = [
        ("a", vec!["b"]),
        ("b", vec!["c"]),
        ("c", vec!["a"]),
        ("d", vec!["a"]),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.into_iter().map(String::from).collect()))
    .collect();
    assert_eq!(cycles(&graph), vec![vec!["a", "b", "c"]]);
}
