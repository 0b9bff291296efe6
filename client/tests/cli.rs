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
    for fig in ["fig3_com_paths.svg", "fig4_body_model.svg", "fig5_momentum.svg", "fig6_walking-0-45.svg"] {
        let svg = std::fs::read_to_string(a.join("plots").join(fig)).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("<text"), "{fig}");
    }
    let fig4 = std::fs::read_to_string(a.join("plots/fig4_body_model.svg")).unwrap();
    assert!(fig4.contains("CoM (") && fig4.contains("bone CoM"), "Fig. 4 marks the CoMs");
    let fig6 = std::fs::read_to_string(a.join("plots/fig6_walking-0-45.svg")).unwrap();
    assert!(fig6.contains("combined, 1/k"), "Fig. 6 shows the combined path");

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

/// Three synthetic recordings of one condition (subjects 1-3) in `dir`.
fn three_recordings(dir: &std::path::Path) -> Vec<pushoff_skill::Recording> {
    let config = pushoff_skill::SynthConfig::default();
    let subjects = config.subjects();
    let condition = pushoff_proto::Condition::study_grid()[1];
    (0..3)
        .map(|s| {
            let (rec, truth) = pushoff_skill::synthesize_push(&config, &subjects[s], s, &condition, 1).unwrap();
            pushoff_skill::write_recording(&dir.join(format!("{}.mcap", rec.name)), &rec, Some(&truth)).unwrap();
            rec
        })
        .collect()
}

fn run(args: &[&std::ffi::OsStr]) -> (bool, String, String) {
    let start = std::time::Instant::now();
    let out = pushoff().args(args).output().unwrap();
    // No hang: every refusal below comes back in seconds (a tiny cut-off used to spin forever).
    assert!(start.elapsed() < std::time::Duration::from_secs(60), "{args:?} took {:?}", start.elapsed());
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn careless_and_hostile_recordings_and_options_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let recs = dir.path().join("recs");
    std::fs::create_dir_all(&recs).unwrap();
    let made = three_recordings(&recs);
    let out = dir.path().join("a");
    let os = |s: &str| std::ffi::OsString::from(s);

    // A tiny cut-off (it used to hang the filter's SVD) and a bad threshold are refused at once.
    for (flag, value, needle) in [("--cutoff-hz", "1e-7", "--cutoff-hz"), ("--threshold-n", "0", "--threshold-n")] {
        let (ok, _, err) = run(&[
            os("analyze").as_os_str(),
            recs.as_os_str(),
            os("--out").as_os_str(),
            out.as_os_str(),
            os(flag).as_os_str(),
            os(value).as_os_str(),
        ]);
        assert!(!ok && err.contains(needle) && err.contains("analysis setting"), "{flag} {value}: {err}");
    }

    // A copy of a recording under another file name is counted once, and said so.
    std::fs::copy(recs.join(format!("{}.mcap", made[0].name)), recs.join("zz-copy.mcap")).unwrap();
    let lib = dir.path().join("s.json");
    let (ok, _, err) = run(&[os("fit").as_os_str(), recs.as_os_str(), os("--out").as_os_str(), lib.as_os_str()]);
    assert!(ok, "{err}");
    assert!(err.contains("zz-copy.mcap") && err.contains("is already in") && err.contains("counted once"), "{err}");
    let library =
        <pushoff_proto::SkillLibrary as pushoff_proto::Message>::from_json(&std::fs::read(&lib).unwrap()).unwrap();
    assert_eq!((library.n_recordings, library.skills[0].n_pushes), (3, 3));
    // The library says what it came from, not a path of this machine.
    assert_eq!(library.source, "3 recordings (pushoff synth seed 1) from folder recs");
    std::fs::remove_file(recs.join("zz-copy.mcap")).unwrap();

    // A recording with a huge but finite wall pose (1e308) is skipped naming the file and the
    // field; Table I and the library stay finite.
    let mut huge = made[1].clone();
    huge.world_from_wall.translation_m[0] = 1e308;
    let bad = recs.join("huge.mcap");
    std::fs::write(&bad, pushoff_skill::recording_to_mcap(&huge, None).unwrap()).unwrap();
    let (ok, _, err) = run(&[os("analyze").as_os_str(), recs.as_os_str(), os("--out").as_os_str(), out.as_os_str()]);
    assert!(ok, "{err}");
    assert!(err.contains("huge.mcap") && err.contains("world_from_wall.translation_m = 1e308 is beyond"), "{err}");
    let table = std::fs::read_to_string(out.join("table1.csv")).unwrap();
    assert!(!table.contains("NaN") && !table.contains("inf"), "{table}");
    let (ok, _, err) = run(&[
        os("analyze").as_os_str(),
        recs.as_os_str(),
        os("--out").as_os_str(),
        out.as_os_str(),
        os("--strict").as_os_str(),
    ]);
    assert!(!ok && err.contains("huge.mcap"), "{err}");
}

#[test]
fn import_c3d_never_overwrites_its_own_input() {
    let dir = tempfile::tempdir().unwrap();
    let c3d = dir.path().join("trial.c3d");
    std::fs::write(&c3d, b"a C3D file the user cares about").unwrap();
    let map = dir.path().join("map.toml");
    std::fs::write(&map, "# a map\n").unwrap();
    for target in [&c3d, &map] {
        let out =
            pushoff().arg("import-c3d").arg(&c3d).arg("--map").arg(&map).arg("--out").arg(target).output().unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("would overwrite its own input"), "{err}");
    }
    assert_eq!(std::fs::read(&c3d).unwrap(), b"a C3D file the user cares about");
    assert_eq!(std::fs::read_to_string(&map).unwrap(), "# a map\n");
}

#[test]
fn query_and_trajectory_refuse_bad_speeds_rates_and_frames_before_asking() {
    let run = |args: &[&str]| {
        let out = pushoff().args(args).args(["--connect", "tcp/127.0.0.1:9", "--timeout-ms", "200"]).output().unwrap();
        assert!(!out.status.success(), "{args:?}");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let base = ["--robot", "ballbot", "--entry", "0", "--exit", "45"];
    let with = |cmd: &str, extra: &[&str]| {
        let mut v = vec![cmd];
        v.extend_from_slice(&base);
        v.extend_from_slice(extra);
        run(&v)
    };
    let e = with("trajectory", &["--speed", "-1"]);
    assert!(e.contains("--speed: speed_mps = -1 is outside [0.5, 3]"), "{e}");
    let e = with("query", &["--speed", "fast"]);
    assert!(e.contains("unknown speed \"fast\" (expected walking, jogging or a speed in m/s)"), "{e}");
    let e = with("trajectory", &["--speed", "1.6", "--rate-hz", "0"]);
    assert!(e.contains("rate_hz = 0 is outside [1, 2000]"), "{e}");
    let e = with("trajectory", &["--speed", "walking", "--frame", "moon"]);
    assert!(e.contains("unknown frame \"moon\""), "{e}");
    // A good request goes on to the network, where nobody listens.
    let e = with("trajectory", &["--speed", "1.6"]);
    assert!(e.contains("cannot open the zenoh session"), "{e}");
}

/// A real C3D file from `../shared/data/c3d`.
fn sample_c3d(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/c3d").join(name)
}

/// `inspect-c3d` says what a file holds; with `--map` which labels it lacks (failing then);
/// `--draft-map` prints a map on standard output and nothing else; `import-c3d`'s missing-label
/// error points at `inspect-c3d`.
#[test]
fn inspect_c3d_describes_a_file_checks_a_map_and_drafts_one() {
    let file = sample_c3d("sample00_Vicon_pyCGM2_CGM24_Walking01.c3d");
    let out = pushoff().arg("inspect-c3d").arg(&file).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains(
            "493 frames at 100 Hz (4.93 s), 171 points in \"mm\", 6 analog channels at 1000 Hz, 1 force platform\n"
        ),
        "{text}"
    );
    assert!(text.contains("\"LHJC_CGM_2.4\"") && text.contains("analog: \"Force.Fx1\""), "{text}");
    assert!(text.contains("platform 1: TYPE-2, analog channels [1, 2, 3, 4, 5, 6], peak |Fz| 1034.8 N"), "{text}");

    let pig = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/label-maps/plug-in-gait.toml");
    let out = pushoff().arg("inspect-c3d").arg(&file).arg("--map").arg(&pig).output().unwrap();
    assert!(!out.status.success());
    let (text, err) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("  RHand = \"RFIN\": the file lacks \"RFIN\"\n"), "{text}");
    assert!(text.contains("  RKnee = \"RKNE\": found\n"), "{text}");
    assert!(
        err.contains("plug-in-gait.toml does not fit") && err.contains("16 labels missing, 0 joints unmapped"),
        "{err}"
    );

    // The same as one JSON object, for scripts.
    let out = pushoff().arg("inspect-c3d").arg(&file).arg("--map").arg(&pig).arg("--json").output().unwrap();
    assert!(!out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((v["info"]["n_points"].as_u64(), v["fits"].as_bool()), (Some(171), Some(false)));
    assert_eq!(v["info"]["analog_labels"][0], "Force.Fx1");
    let rhand = v["fit"]["joints"].as_array().unwrap().iter().find(|j| j["joint"] == "RHand").unwrap();
    assert_eq!(rhand["missing"], serde_json::json!(["RFIN"]));
    let out = pushoff().arg("inspect-c3d").arg(&file).arg("--json").output().unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["fit"].is_null() && v["info"]["platforms"][0]["plate_type"] == 2, "{v}");

    let dir = tempfile::tempdir().unwrap();
    let out = pushoff().arg("inspect-c3d").arg(&file).arg("--draft-map").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let draft = dir.path().join("draft.toml");
    std::fs::write(&draft, &out.stdout).unwrap();
    let map = pushoff_skill::LabelMap::load(&draft).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(map.joints["RAnkle"], ["RAJC_CGM_2.4"]);
    let out = pushoff().arg("inspect-c3d").arg(&file).arg("--map").arg(&draft).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("0 labels missing, 10 joints unmapped, 0 wall problems"), "{err}");

    let out = pushoff()
        .arg("import-c3d")
        .arg(&file)
        .arg("--map")
        .arg(&pig)
        .arg("--out")
        .arg(dir.path().join("x.mcap"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("POINT:LABELS has no \"LFHD\""), "{err}");
    assert!(err.contains("`pushoff inspect-c3d ") && err.contains("lists the file's labels beside the map's"), "{err}");
    assert!(!dir.path().join("x.mcap").exists());
}

/// `import-c3d --trials`: every row of a session's sheet imported with one map, each with its
/// own subject and condition; a row that fails is named by its line and the others are kept;
/// two files of one stem are refused before anything is written.
#[test]
fn import_c3d_imports_a_trial_sheet_keeping_what_imports() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("session");
    std::fs::create_dir_all(session.join("day2")).unwrap();
    let ist = sample_c3d("sample00_IST_Gait_with_EMG.c3d");
    std::fs::copy(&ist, session.join("ist1.c3d")).unwrap();
    std::fs::copy(&ist, session.join("day2").join("ist2.c3d")).unwrap();
    let map = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/label-maps/ist-gait-type4-plate.toml");
    let sheet = session.join("trials.csv");
    std::fs::write(
        &sheet,
        "file,subject,mass_kg,height_m,sex,condition,repetition,notes\n\
         ist1.c3d,P07,64.0,1.70,female,walking-0-45,1,\n\
         day2/ist2.c3d,P07,64.0,1.70,female,jogging-45-90,2,\n\
         lost.c3d,P08,80,1.80,male,walking-0-30,1,the file went missing\n",
    )
    .unwrap();
    let out_dir = dir.path().join("recordings");
    let run = |sheet: &std::path::Path| {
        pushoff()
            .arg("import-c3d")
            .arg("--map")
            .arg(&map)
            .arg("--trials")
            .arg(sheet)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap()
    };
    let out = run(&sheet);
    let (text, err) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(!out.status.success());
    assert!(
        text.contains("import-c3d: 2 of 3 trials of ") && text.contains("subject P07, condition jogging-45-90"),
        "{text}"
    );
    assert!(err.contains("trials.csv:4: ") && err.contains("lost.c3d"), "{err}");
    assert!(err.contains("1 of 3 trials failed (lines 4 of "), "{err}");
    let read = |name: &str| pushoff_skill::read_recording(&out_dir.join(name)).unwrap().0;
    let (a, b) = (read("ist1.mcap"), read("ist2.mcap"));
    assert_eq!((a.subject.id.as_str(), a.subject.mass_kg, a.repetition), ("P07", 64.0, 1));
    assert_eq!(
        (a.condition.to_string(), b.condition.to_string(), b.repetition),
        ("walking-0-45".into(), "jogging-45-90".into(), 2)
    );
    assert_eq!(std::fs::read_dir(&out_dir).unwrap().count(), 2);

    let twice = session.join("twice.csv");
    std::fs::write(
        &twice,
        "file,subject,mass_kg,height_m,sex,condition,repetition\n\
         ist1.c3d,P07,64,1.7,female,walking-0-45,1\n\
         other/ist1.c3d,P07,64,1.7,female,walking-0-45,2\n",
    )
    .unwrap();
    std::fs::remove_dir_all(&out_dir).unwrap();
    let out = run(&twice);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("lines 2 and 3 would both import into"), "{err}");
    assert!(!out_dir.exists());
}
