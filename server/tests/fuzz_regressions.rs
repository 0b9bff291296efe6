//! Inputs `pushoff-server fuzz` found (panics, slow parses), kept: every file of
//! `tests/fuzz-regressions/` (named `{target}-{kind}-{hash}.bin`) runs through its target and
//! must neither panic nor take longer than the fuzzer's default bound; and a short seeded fuzz
//! of every target finds nothing.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use pushoff_server::fuzz;

#[test]
fn kept_inputs_no_longer_panic_and_a_short_fuzz_of_every_target_finds_nothing() {
    let scratch = tempfile::tempdir().unwrap();
    let targets = fuzz::targets(None, scratch.path()).unwrap();
    assert_eq!(targets.iter().map(|t| t.name).collect::<Vec<_>>(), fuzz::TARGETS);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-regressions");
    let mut kept = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let Some(name) = path.file_name().and_then(|n| n.to_str()).filter(|n| n.ends_with(".bin")) else { continue };
        let target = targets
            .iter()
            .find(|t| name.starts_with(&format!("{}-", t.name)))
            .unwrap_or_else(|| panic!("{name}: no target"));
        let took = fuzz::run_one(target, &std::fs::read(&path).unwrap())
            .unwrap_or_else(|p| panic!("{name} panics again: {p}"));
        assert!(took < Duration::from_secs(1), "{name} took {took:?}");
        kept += 1;
    }
    eprintln!("{kept} kept inputs pass");
    // Every target has seeds (but C3D, which takes the lab's files from --corpus), and a short
    // seeded run of each finds no panic.
    let out = tempfile::tempdir().unwrap();
    for t in &targets {
        assert!(t.name == "c3d" || !t.seeds.is_empty(), "{} has no seeds", t.name);
        let row = fuzz::fuzz(t, Duration::from_millis(300), 7, Duration::from_secs(2), out.path()).unwrap();
        assert!(row.executions > 0);
        assert_eq!((row.panics, row.slow), (0, 0), "{row:?}");
    }
}
