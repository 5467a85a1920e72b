//! Contract: every scenario and show storyboard in `config/` loads and validates, and every file in
//! `tests/fixtures/bad_config/` is refused with a message that names the offending
//! field (each fixture states the field it expects in its first line,
//! `# expect: FIELD`). Capacity limits that need large files are generated here.

use std::path::{Path, PathBuf};

use swarmshow::config::{ConfigError, Scenario};

fn toml_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            toml_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "toml") {
            out.push(p);
        }
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn every_config_file_loads_and_validates() {
    let mut files = Vec::new();
    toml_files(&root().join("config"), &mut files);
    assert!(
        files.iter().any(|f| f.ends_with("paper.toml")),
        "config/paper.toml is missing"
    );
    let mut storyboards = 0;
    for f in &files {
        // A show storyboard is a list of `[[steps]]`; everything else is a scenario.
        let text = std::fs::read_to_string(f).expect("read");
        let value: toml::Value =
            toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        if value.get("steps").is_some() {
            storyboards += 1;
            if let Err(e) = swarmshow::show::files::load_storyboard(f) {
                panic!("{e}");
            }
        } else if value.get("show").is_some() {
            // A show scenario: its drones and graph come from the show it names.
            match swarmshow::show::fly::load_scenario(f, swarmshow::workers::Workers::Here) {
                Ok((s, show)) => assert_eq!(Some(s.n()), show.map(|s| s.len())),
                Err(e) => panic!("{e}"),
            }
        } else if let Err(e) = Scenario::load(f) {
            panic!("{e}");
        }
    }
    assert!(
        storyboards >= 2,
        "config/shows has {storyboards} storyboards"
    );
}

#[test]
fn the_minimal_fixture_is_valid() {
    // The bad fixtures are this file with one change each, so each refusal below is
    // caused by exactly that change.
    Scenario::load(&root().join("tests/fixtures/good_minimal.toml")).expect("valid base");
}

#[test]
fn every_bad_file_is_refused_naming_its_field() {
    let mut files = Vec::new();
    toml_files(&root().join("tests/fixtures/bad_config"), &mut files);
    assert!(
        files.len() >= 10,
        "expected the bad-config fixtures, found {}",
        files.len()
    );
    for f in &files {
        let text = std::fs::read_to_string(f).expect("fixture readable");
        let field = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: first line must be `# expect: FIELD`", f.display()))
            .trim()
            .to_string();
        match Scenario::load(f) {
            Ok(_) => panic!(
                "{} was accepted; expected an error naming {field}",
                f.display()
            ),
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains(&field),
                    "{}: message does not name `{field}`: {msg}",
                    f.display()
                );
                assert!(
                    msg.contains(&f.display().to_string()),
                    "message does not name the file: {msg}"
                );
                if let ConfigError::Invalid { field: got, .. } = &e {
                    assert_eq!(got, &field, "{}", f.display());
                }
            }
        }
    }
}

fn minimal() -> String {
    std::fs::read_to_string(root().join("tests/fixtures/good_minimal.toml")).expect("base")
}

/// Replace the drones and graph sections of the minimal scenario with `n` drones on a
/// line 2 m apart, the given edges and drone 0 pinned.
fn with_swarm(n: usize, edges: &[(usize, usize)]) -> String {
    let base = minimal();
    let head = base.split("[graph]").next().expect("graph section");
    let mut s = head.to_string();
    let list: Vec<String> = edges
        .iter()
        .map(|(a, b)| format!("{{ a = {a}, b = {b} }}"))
        .collect();
    let mut pinning = vec!["0.0"; n];
    pinning[0] = "1.0";
    s += &format!(
        "[graph]\nedges = [{}]\npinning = [{}]\n\n",
        list.join(", "),
        pinning.join(", ")
    );
    for i in 0..n {
        s += &format!("[[drones]]\noffset = [{}.0, 0.0, 0.0]\n\n", 2 * i);
    }
    s += "[airspace]\nmin = [-1000.0, -10.0, 0.0]\nmax = [10.0, 10.0, 10.0]\n\n";
    s += "[leader]\nwaypoints = [[0.0, 0.0, 5.0], [5.0, 0.0, 5.0]]\n";
    s
}

#[test]
fn too_many_drones_for_the_messages_is_refused() {
    let n = swarmshow::msg::MAX_DRONES + 1;
    let edges: Vec<_> = (1..n).map(|i| (i - 1, i)).collect();
    let err = Scenario::from_toml(&with_swarm(n, &edges), "generated.toml").unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("drones") && msg.contains(&n.to_string()),
        "{msg}"
    );
}

#[test]
fn too_many_neighbours_for_the_messages_is_refused() {
    let n = swarmshow::msg::MAX_NEIGHBOURS + 2;
    let edges: Vec<_> = (1..n).map(|i| (0, i)).collect();
    let err = Scenario::from_toml(&with_swarm(n, &edges), "generated.toml").unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("graph.edges") && msg.contains("neighbours"),
        "{msg}"
    );
    // One fewer neighbour fits.
    let edges: Vec<_> = (1..n - 1).map(|i| (0, i)).collect();
    Scenario::from_toml(&with_swarm(n - 1, &edges), "generated.toml").expect("fits");
}
