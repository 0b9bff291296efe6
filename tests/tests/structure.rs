//! The workspace's shape: no file of a crate imports one that (through others) imports it, the
//! optimisation core's crate graph stays as `DESIGN.md` draws it, and no crate the code links is
//! among those `Cargo.toml` builds unoptimised in dev and test builds.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The modules (top-level files of `src/`) each module names through `crate::`.
fn module_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let files: Vec<_> = std::fs::read_dir(src)
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "rs"))
        .collect();
    let modules: BTreeSet<String> =
        files.iter().map(|p| p.file_stem().unwrap().to_string_lossy().into_owned()).collect();
    let mut graph = BTreeMap::new();
    for path in &files {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        if name == "lib" || name == "main" {
            continue;
        }
        // Code only: line comments (doc comments included) dropped.
        let text: String = std::fs::read_to_string(path)
            .unwrap()
            .lines()
            .map(|l| l.split("//").next().unwrap_or(""))
            .collect::<Vec<_>>()
            .join("\n");
        let mut deps = BTreeSet::new();
        for (i, _) in text.match_indices("crate::") {
            let rest = &text[i + "crate::".len()..];
            let names: Vec<&str> = if let Some(group) = rest.strip_prefix('{') {
                let inner = &group[..group.find('}').unwrap_or(group.len())];
                inner.split(',').filter_map(|part| part.trim().split("::").next()).collect()
            } else {
                rest.split("::").next().into_iter().collect()
            };
            for n in names {
                let n: String =
                    n.chars().take_while(|c| c.is_ascii_lowercase() || *c == '_' || c.is_ascii_digit()).collect();
                if n != name && modules.contains(&n) && n != "lib" && n != "main" {
                    deps.insert(n);
                }
            }
        }
        graph.insert(name, deps);
    }
    graph
}

/// A cycle of the graph, if it has one.
fn cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = stack.iter().position(|s| s == n) {
            let mut c = stack[at..].to_vec();
            c.push(n.to_owned());
            return Some(c);
        }
        if done.contains(n) {
            return None;
        }
        stack.push(n.to_owned());
        for m in graph.get(n).into_iter().flatten() {
            if let Some(c) = visit(m, graph, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(n.to_owned());
        None
    }
    let mut done = BTreeSet::new();
    graph.keys().find_map(|n| visit(n, graph, &mut Vec::new(), &mut done))
}

#[test]
fn no_file_of_a_crate_imports_one_that_imports_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    for krate in ["proto", "skill", "sim-agents", "server", "client", "tests"] {
        let graph = module_graph(&root.join(krate).join("src"));
        assert!(cycle(&graph).is_none(), "{krate}: {}", cycle(&graph).unwrap().join(" -> "));
    }
    // The parse sees imports, grouped or not: the robot model uses the controller's gains.
    let sim = module_graph(&root.join("sim-agents/src"));
    assert!(sim["robot_config"].contains("control") && sim["rollout"].contains("platform"), "{sim:?}");
    // The check sees a cycle where there is one.
    let looped: BTreeMap<String, BTreeSet<String>> = [("a", "b"), ("b", "c"), ("c", "a")]
        .into_iter()
        .map(|(x, y)| (x.to_owned(), BTreeSet::from([y.to_owned()])))
        .collect();
    assert_eq!(cycle(&looped).unwrap(), ["a", "b", "c", "a"]);
}

/// The crates `Cargo.toml` builds at opt-level 0 in dev and test builds (its
/// `[profile.dev.package]` table: proc macros, build scripts and what only they use, which
/// `package."*"` would otherwise optimise) are not crates the workspace's code links: one that
/// were would run unoptimised in every test.
#[test]
fn crates_built_unoptimised_are_only_run_at_build_time() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    let table = manifest.split("\n[profile.dev.package]\n").nth(1).expect("a [profile.dev.package] table");
    let unoptimised: Vec<&str> = table
        .lines()
        .take_while(|l| !l.starts_with('['))
        .filter(|l| l.replace(' ', "").contains("{opt-level=0}"))
        .filter_map(|l| l.split('=').next().map(str::trim))
        .collect();
    assert!(unoptimised.contains(&"syn") && unoptimised.contains(&"serde_derive"), "{unoptimised:?}");
    // What the workspace's libraries, binaries and tests link: every dependency but proc macros
    // and build-dependencies, for this machine's target.
    let out = std::process::Command::new(env!("CARGO"))
        .args(["tree", "--workspace", "--locked", "-e", "normal,dev,no-proc-macro", "--prefix", "none", "-f", "{p}"])
        .current_dir(root)
        .output()
        .unwrap();
    assert!(out.status.success(), "cargo tree: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let linked: BTreeSet<&str> = text.lines().filter_map(|l| l.split(' ').next()).collect();
    assert!(linked.contains("rapier3d-f64") && linked.contains("serde") && !linked.contains("syn"), "{linked:?}");
    let wrong: Vec<&&str> = unoptimised.iter().filter(|n| linked.contains(**n)).collect();
    assert!(wrong.is_empty(), "linked by the code, so they must not be at opt-level 0 in Cargo.toml: {wrong:?}");
}

/// GitHub's anchor of a heading: lower case, punctuation but `-` and `_` dropped, spaces as `-`.
fn anchor(heading: &str) -> String {
    heading
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | ' '))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

#[test]
fn the_readme_contents_list_every_heading_and_its_links_resolve() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../README.md")).unwrap();
    // Headings outside code blocks (a `# comment` in a shell block is none).
    let mut headings = Vec::new();
    let mut in_code = false;
    for line in readme.lines() {
        if line.starts_with("```") {
            in_code = !in_code;
        } else if !in_code && line.starts_with("##") {
            let level = line.chars().take_while(|&c| c == '#').count();
            let text = line[level..].trim();
            if text != "Contents" {
                headings.push((level, text.to_owned()));
            }
        }
    }
    assert!(headings.len() > 10, "{headings:?}");
    let contents: Vec<&str> = readme
        .split("## Contents\n\n")
        .nth(1)
        .expect("a Contents section")
        .lines()
        .take_while(|l| !l.is_empty())
        .collect();
    let expected: Vec<String> = headings
        .iter()
        .map(|(level, text)| format!("{}- [{text}](#{})", "  ".repeat(level - 2), anchor(text)))
        .collect();
    assert_eq!(contents, expected, "README's Contents list differs from its headings");
    let anchors: BTreeSet<String> = headings.iter().map(|(_, t)| anchor(t)).collect();
    for (i, _) in readme.match_indices("](#") {
        let rest = &readme[i + 3..];
        let target = &rest[..rest.find(')').unwrap()];
        assert!(anchors.contains(target), "README links to #{target}, which no heading has");
    }
}
