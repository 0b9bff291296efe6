//! The `pushoff` binary end to end: synth -> analyze -> fit, and clear errors for bad input.

// Test helpers outside #[test] functions may unwrap too: a panic is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use std::process::Command;

fn pushoff() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pushoff"))
}

#[test]
fn synth_analyze_fit_write_tables_plots_and_skills() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("d");
    let a = dir.path().join("a");
    let s = dir.path().join("s.json");
    let out = pushoff().args(["synth", "--out"]).arg(&d).args(["--seed", "3"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("wrote 594 recordings"));
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 594);

    let out = pushoff().arg("analyze").arg(&d).arg("--out").arg(&a).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(a.join("table1.csv")).unwrap();
    let paper = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../skill/data/table1.csv")).unwrap();
    assert_eq!(csv.lines().next(), paper.lines().next(), "same columns as the paper's table1.csv");
    assert_eq!(csv.lines().count(), 19);
    let md = std::fs::read_to_string(a.join("table1.md")).unwrap();
    assert!(md.contains("walking-45-60") || md.contains("| walking | 45 | 60 |"));
    for fig in ["fig3_com_paths.svg", "fig5_momentum.svg", "fig6_walking-0-45.svg"] {
        let svg = std::fs::read_to_string(a.join("plots").join(fig)).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("<text"), "{fig}");
    }

    let out = pushoff().arg("fit").arg(&d).arg("--out").arg(&s).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let lib = <pushoff_proto::SkillLibrary as pushoff_proto::Message>::from_json(&std::fs::read(&s).unwrap()).unwrap();
    assert_eq!(lib.skills.len(), 18);
    assert_eq!(lib.n_recordings, 594);
}

#[test]
fn bad_input_fails_with_a_message_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = pushoff().arg("analyze").arg(dir.path()).arg("--out").arg(dir.path().join("o")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no *.mcap recordings"));

    std::fs::write(dir.path().join("junk.mcap"), b"not an mcap file").unwrap();
    let out = pushoff().arg("fit").arg(dir.path()).arg("--out").arg(dir.path().join("s.json")).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("junk.mcap") && err.contains("MCAP"), "{err}");

    let map = dir.path().join("map.toml");
    std::fs::write(&map, "[joints]\nPelvis = [\"X\"]\n").unwrap();
    let out = pushoff()
        .arg("import-c3d")
        .arg("missing.c3d")
        .arg("--map")
        .arg(&map)
        .arg("--out")
        .arg(dir.path().join("x.mcap"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("map.toml") && err.contains("missing field"), "{err}");
}
