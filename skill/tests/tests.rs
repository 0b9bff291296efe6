//! Integration tests of the human side, grouped by topic: synthetic study against its ground
//! truth, calibration against the paper's Table I, determinism, bad input, and the real C3D files.

// Test helpers outside #[test] functions may unwrap too: a panic is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use std::path::{Path, PathBuf};

use pushoff_proto::Condition;
use pushoff_skill::*;

fn small_config() -> SynthConfig {
    SynthConfig::default()
}

/// Two subjects (one female, one male), every condition, one repetition.
fn small_study() -> Vec<(Recording, GroundTruth)> {
    let config = small_config();
    let subjects = config.subjects();
    let mut out = Vec::new();
    for (s, subject) in subjects.iter().enumerate().take(2) {
        for c in Condition::study_grid() {
            out.push(synthesize_push(&config, subject, s, &c, 1).unwrap());
        }
    }
    out
}

mod truth {
    use super::*;

    #[test]
    fn com_is_recovered_within_5_mm_rms() {
        for (rec, truth) in small_study() {
            let a = analyze(&rec, &AnalysisSettings::default()).unwrap();
            let n = a.com_m.len();
            assert_eq!(n, truth.com_m.len());
            let sse: f64 =
                a.com_m.iter().zip(&truth.com_m).map(|(x, y)| (0..3).map(|k| (x[k] - y[k]).powi(2)).sum::<f64>()).sum();
            let rms = (sse / n as f64).sqrt();
            assert!(rms < 0.005, "{}: CoM RMS error {:.2} mm", rec.name, rms * 1e3);
        }
    }

    #[test]
    fn skeleton_cylinder_com_is_the_simulated_com_before_noise() {
        let config = SynthConfig { joint_noise_m: 0.0, ..small_config() };
        let subjects = config.subjects();
        let (rec, truth) = synthesize_push(&config, &subjects[4], 4, &Condition::study_grid()[8], 2).unwrap();
        let model = MassModel::new(&rec.subject, ComMode::CylinderCentre);
        let joints = rec.joints_in_wall().unwrap();
        let worst = joints
            .iter()
            .zip(&truth.com_m)
            .map(|(j, c)| {
                let m = model.com(j);
                (0..3).map(|k| (m[k] - c[k]).abs()).fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        // Joint centres are stored to 0.01 mm.
        assert!(worst < 2e-5, "worst {worst}");
    }

    #[test]
    fn hand_stays_on_the_wall_during_contact() {
        let config = SynthConfig { joint_noise_m: 0.0, ..small_config() };
        let subjects = config.subjects();
        for c in [Condition::study_grid()[3], Condition::study_grid()[17]] {
            let (rec, truth) = synthesize_push(&config, &subjects[1], 1, &c, 1).unwrap();
            let joints = rec.joints_in_wall().unwrap();
            let inside: Vec<[f64; 3]> = joints
                .iter()
                .enumerate()
                .filter(|(i, _)| {
                    let t = rec.mocap_time_s(*i);
                    t >= truth.contact_s[0] && t <= truth.contact_s[1]
                })
                .map(|(_, j)| j[Joint::RHand.index()])
                .collect();
            assert!(inside.len() > 20);
            for p in &inside {
                assert!(p[1].abs() < 1e-4, "{}: hand {p:?} is off the wall", rec.name);
                assert!(dist(*p, inside[0]) < 1e-4, "{}: hand slides", rec.name);
            }
        }
    }

    #[test]
    fn wall_impulse_within_1_percent_of_truth() {
        for (rec, truth) in small_study() {
            let a = analyze(&rec, &AnalysisSettings::default()).unwrap();
            let rel = (a.jn_n_s - truth.wall_normal_impulse_n_s).abs() / truth.wall_normal_impulse_n_s;
            assert!(rel < 0.01, "{}: J_n {} vs truth {}", rec.name, a.jn_n_s, truth.wall_normal_impulse_n_s);
            assert!((a.contact_s[0] - truth.contact_s[0]).abs() < 0.03, "{}: t0", rec.name);
            assert!((a.contact_s[1] - truth.contact_s[1]).abs() < 0.03, "{}: tf", rec.name);
            let rel_dp = (a.dptn_n_s - truth.delta_p_tn_n_s).abs() / truth.delta_p_tn_n_s.abs();
            assert!(rel_dp < 0.05, "{}: Dp_tn {} vs truth {}", rec.name, a.dptn_n_s, truth.delta_p_tn_n_s);
        }
    }

    #[test]
    fn impulse_momentum_balance_with_known_foot_forces() {
        // m (v(tb) - v(ta)) from the analysed (filtered mocap) velocity equals the integral of the
        // measured wall force plus the true foot forces plus gravity, horizontally and vertically.
        for (rec, truth) in small_study().into_iter().step_by(3) {
            let a = analyze(&rec, &AnalysisSettings::default()).unwrap();
            let rate = rec.mocap_rate_hz;
            let ia = ((a.contact_s[0] - 0.2) * rate).round() as usize;
            let ib = ((a.contact_s[1] + 0.2) * rate).round() as usize;
            let (ta, tb) = (rec.mocap_time_s(ia), rec.mocap_time_s(ib));
            let m = rec.subject.mass_kg;
            let dp: Vec<f64> = (0..3).map(|k| m * (a.velocity_mps[ib][k] - a.velocity_mps[ia][k])).collect();
            let dt = 1.0 / rec.wall_rate_hz;
            let mut imp = [0.0; 3];
            for i in 0..rec.wall.len() {
                let t = rec.wall_time_s(i);
                if t < ta || t >= tb {
                    continue;
                }
                for k in 0..3 {
                    imp[k] += truth.foot_force_n[i][k] * dt;
                }
                imp[2] -= m * GRAVITY_MPS2 * dt;
            }
            // The wall's part: the sensor (force on the wall, offset from the first 0.2 s) negated.
            let base: Vec<f64> =
                (0..3).map(|k| rec.wall[..200].iter().map(|w| w.force_n[k]).sum::<f64>() / 200.0).collect();
            for i in 0..rec.wall.len() {
                let t = rec.wall_time_s(i);
                if t < ta || t >= tb {
                    continue;
                }
                for k in 0..3 {
                    imp[k] -= (rec.wall[i].force_n[k] - base[k]) * dt;
                }
            }
            let scale = dp.iter().map(|v| v.abs()).fold(0.0, f64::max).max(10.0);
            for k in 0..3 {
                assert!(
                    (dp[k] - imp[k]).abs() < 0.03 * scale,
                    "{} axis {k}: m dv = {:.2}, impulse = {:.2}",
                    rec.name,
                    dp[k],
                    imp[k]
                );
            }
        }
    }
}

mod calibration {
    use super::*;

    #[test]
    fn every_condition_within_15_percent_of_table_i() {
        let study = synthesize_study(&SynthConfig::default()).unwrap();
        assert_eq!(study.len(), 594);
        let analyses: Vec<PushAnalysis> =
            study.iter().map(|(r, _)| analyze(r, &AnalysisSettings::default()).unwrap()).collect();
        let rows = table1(&analyses);
        assert_eq!(rows.len(), 18);
        for r in &rows {
            let p = paper_row(&r.condition).unwrap();
            for (what, ours, paper) in [
                ("peak force", r.fw_max_mean_n, p.fw_max_mean_n),
                ("J_n", r.jn_mean_n_s, p.jn_mean_n_s),
                ("Dp_tn", r.dptn_mean_n_s, p.dptn_mean_n_s),
            ] {
                let rel = rel_diff_pct(ours, paper).abs();
                assert!(rel < 15.0, "{} {what}: ours {ours:.1}, paper {paper:.1} ({rel:.1} %)", r.condition);
            }
        }
        // The library fits all 18 conditions with 33 pushes from 11 subjects each.
        let lib = fit_library(&analyses, "test", vec![]).unwrap();
        assert_eq!(lib.skills.len(), 18);
        for s in &lib.skills {
            assert_eq!((s.n_pushes, s.n_subjects), (33, 11));
            s.validate().unwrap();
            // The exit direction the humans achieved is close to the condition's exit angle.
            assert!((s.targets.push_off_angle_deg - s.condition.exit_deg).abs() < 8.0, "{}", s.condition);
            // The hand pushes on the right (-y in B) and the force points into the wall.
            assert!(s.hand_in_com.eval(0.5)[1] < -0.2);
            assert!(s.force_in_com.eval(0.5)[1] < -50.0);
        }
        let csv = table1_csv(&rows);
        assert_eq!(csv.lines().next().unwrap(), TABLE1_COLUMNS.join(","));
        assert_eq!(csv.lines().count(), 19);
    }
}

mod determinism {
    use super::*;

    #[test]
    fn same_seed_same_bytes_other_seed_other_bytes() {
        let make = |seed| {
            let config = SynthConfig { seed, ..SynthConfig::default() };
            let subjects = config.subjects();
            let (rec, truth) = synthesize_push(&config, &subjects[3], 3, &Condition::study_grid()[12], 3).unwrap();
            recording_to_mcap(&rec, Some(&truth)).unwrap()
        };
        assert_eq!(make(7), make(7));
        assert_ne!(make(7), make(8));
    }
}

mod bad_input {
    use super::*;

    fn one() -> Recording {
        let config = SynthConfig::default();
        let subjects = config.subjects();
        synthesize_push(&config, &subjects[0], 0, &Condition::study_grid()[0], 1).unwrap().0
    }

    #[test]
    fn nan_frames_missing_joints_and_bad_mass_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let mut rec = one();
        rec.joints_m[17][8] = [f64::NAN, 0.0, 0.0];
        let path = dir.path().join("nan.mcap");
        write_recording(&path, &rec, None).unwrap();
        let err = read_recording(&path).unwrap_err().to_string();
        assert!(
            err.contains("nan.mcap") && err.contains("NaN") && err.contains("frame 17") && err.contains("RHand"),
            "{err}"
        );

        let mut rec = one();
        let k = rec.joint_names.iter().position(|n| n == "LKnee").unwrap();
        rec.joint_names.remove(k);
        for row in &mut rec.joints_m {
            row.remove(k);
        }
        let path = dir.path().join("missing.mcap");
        write_recording(&path, &rec, None).unwrap();
        let err = read_recording(&path).unwrap_err().to_string();
        assert!(err.contains("missing.mcap") && err.contains("LKnee"), "{err}");

        for mass in [0.0, -70.0] {
            let mut rec = one();
            rec.subject.mass_kg = mass;
            let path = dir.path().join("mass.mcap");
            write_recording(&path, &rec, None).unwrap();
            let err = read_recording(&path).unwrap_err().to_string();
            assert!(err.contains("mass.mcap") && err.contains("mass_kg"), "{err}");
            assert!(analyze(&rec, &AnalysisSettings::default()).is_err());
        }
    }

    #[test]
    fn truncated_mcap_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("whole.mcap");
        write_recording(&path, &one(), None).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
        let err = read_recording(&cut).unwrap_err().to_string();
        assert!(err.contains("cut.mcap") && err.contains("MCAP"), "{err}");
        let err = read_recording(&dir.path().join("absent.mcap")).unwrap_err().to_string();
        assert!(err.contains("absent.mcap"), "{err}");
    }

    #[test]
    fn no_contact_is_named() {
        let mut rec = one();
        for w in &mut rec.wall {
            *w = Wrench::default();
        }
        let err = analyze(&rec, &AnalysisSettings::default()).unwrap_err().to_string();
        assert!(err.contains(&rec.name) && err.contains("no hand-wall contact"), "{err}");
    }
}

mod c3d_files {
    use super::*;

    fn data(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/c3d").join(name)
    }

    /// (file, frames, rate, points, analog channels, analog rate, [(type, peak Fz)]) as the
    /// folder's README lists them.
    #[allow(clippy::type_complexity)]
    const EXPECTED: [(&str, usize, f64, usize, usize, f64, &[(u8, f64)]); 6] = [
        ("sample01_Eb015pi.c3d", 450, 50.0, 26, 16, 200.0, &[(2, 838.0), (2, 836.0)]),
        ("sample00_Vicon_pyCGM2_CGM24_Walking01.c3d", 493, 100.0, 171, 6, 1000.0, &[(2, 1035.0)]),
        ("sample25_analogfpscale03.c3d", 358, 120.0, 18, 28, 1080.0, &[(2, 48.0), (2, 631.0)]),
        ("sample00_IST_Gait_with_EMG.c3d", 134, 60.0, 24, 32, 1080.0, &[(4, 710.0), (4, 710.0)]),
        ("sample10_TYPE-3.c3d", 515, 60.0, 21, 28, 60.0, &[(3, f64::NAN), (3, f64::NAN), (2, f64::NAN), (2, f64::NAN)]),
        ("sample13_Dance1.c3d", 498, 65.04, 40, 8, 65.04, &[]),
    ];

    #[test]
    fn six_real_files_load_as_their_readme_lists() {
        for (file, frames, rate, points, analog, arate, plates) in EXPECTED {
            let info = inspect_c3d(&data(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
            assert_eq!(info.frames, frames, "{file}");
            assert!((info.point_rate_hz - rate).abs() < 0.01, "{file}: {}", info.point_rate_hz);
            assert_eq!(info.n_points, points, "{file}");
            assert_eq!(info.n_analog, analog, "{file}");
            assert!((info.analog_rate_hz - arate).abs() < 0.01, "{file}");
            assert_eq!(info.platforms.len(), plates.len(), "{file}");
            for (p, (ty, peak)) in info.platforms.iter().zip(plates) {
                assert_eq!(p.plate_type, *ty, "{file}");
                assert_eq!(p.calibrated, *ty == 4, "{file}");
                if peak.is_finite() {
                    assert!(
                        (p.peak_fz_n - peak).abs() / peak < 0.02,
                        "{file} platform {}: peak Fz {} vs {peak}",
                        p.index,
                        p.peak_fz_n
                    );
                } else {
                    assert!(p.peak_fz_n > 100.0 && p.peak_fz_n < 3000.0, "{file}: {}", p.peak_fz_n);
                }
            }
        }
    }

    fn map_for(labels: &[&str], wall: &str) -> String {
        // Every joint mapped to real labels of the file (a lower-body capture has no arms: the
        // test only proves the import path, not anatomy).
        let mut s = String::from("max_gap_frames = 500\n");
        s.push_str("[joints]\n");
        for (k, j) in Joint::ALL.iter().enumerate() {
            s.push_str(&format!(
                "{} = [\"{}\", \"{}\"]\n",
                j.name(),
                labels[k % labels.len()],
                labels[(k + 1) % labels.len()]
            ));
        }
        s.push_str(wall);
        s.push_str("\n[subject]\nid = \"P01\"\nmass_kg = 70.0\nheight_m = 1.75\nsex = \"male\"\n[condition]\nname = \"walking-0-45\"\n");
        s
    }

    const WALL_PLATFORM_1: &str =
        "[wall]\nplatform = 1\norigin_m = [0.0, 0.0, 0.0]\nalong = [1.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\n";

    // In analogfpscale03 the subject stands on platform 2 (peak 631 N; platform 1 sees 48 N).
    const WALL_PLATFORM_2: &str =
        "[wall]\nplatform = 2\norigin_m = [0.0, 0.0, 0.0]\nalong = [1.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\n";

    #[test]
    fn import_builds_valid_recordings_and_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let cases: [(&str, &str, &[&str], &str); 4] = [
            ("sample01_Eb015pi.c3d", "", &["RFT1", "RFT2", "LFT1", "PV1", "RSK1"], WALL_PLATFORM_1),
            (
                "sample25_analogfpscale03.c3d",
                "label_prefix = \"IS070607:\"\n",
                &["LASI", "RASI", "LPSI", "RPSI", "LKNE"],
                WALL_PLATFORM_2,
            ),
            ("sample00_IST_Gait_with_EMG.c3d", "", &["RASI", "LASI", "VSAC", "RTOE", "LTOE"], WALL_PLATFORM_1),
            ("sample10_TYPE-3.c3d", "", &["RASI", "LASI", "SACR", "RANK", "LANK"], WALL_PLATFORM_1),
        ];
        for (file, prefix, labels, wall) in cases {
            let text = format!("{prefix}{}", map_for(labels, wall));
            let map_path = dir.path().join("map.toml");
            let map = LabelMap::parse(&map_path, &text).unwrap();
            let rec = import_c3d(&data(file), &map, &map_path).unwrap_or_else(|e| panic!("{file}: {e}"));
            assert_eq!(rec.joint_names.len(), 19);
            // Points are in metres (a lab is a few metres across).
            assert!(rec.joints_m.iter().flatten().all(|p| p.iter().all(|v| v.abs() < 20.0)), "{file}");
            // The floor plate is the "wall" here: W's y is the lab's up, and standing on the plate
            // pushes into it (negative y force, several hundred newtons).
            let min_fy = rec.wall.iter().map(|w| w.force_n[1]).fold(f64::INFINITY, f64::min);
            assert!(min_fy < -300.0, "{file}: min Fy {min_fy}");
            let out = dir.path().join("r.mcap");
            write_recording(&out, &rec, None).unwrap();
            assert_eq!(read_recording(&out).unwrap().0, rec, "{file}");
        }
    }

    #[test]
    fn import_errors_name_the_parameter_or_label() {
        let dir = tempfile::tempdir().unwrap();
        let map_path = dir.path().join("map.toml");
        // No force platform in Dance1.
        let map = LabelMap::parse(&map_path, &map_for(&["Channel101", "Channel102"], WALL_PLATFORM_1)).unwrap();
        let err = import_c3d(&data("sample13_Dance1.c3d"), &map, &map_path).unwrap_err().to_string();
        assert!(err.contains("FORCE_PLATFORM:USED is 0"), "{err}");
        // A label the file does not have.
        let map = LabelMap::parse(&map_path, &map_for(&["RFT1", "NOPE"], WALL_PLATFORM_1)).unwrap();
        let err = import_c3d(&data("sample01_Eb015pi.c3d"), &map, &map_path).unwrap_err().to_string();
        assert!(err.contains("POINT:LABELS has no \"NOPE\""), "{err}");
        // A marker gap longer than allowed (LFT1 is missing for the first 25 frames).
        let text = map_for(&["LFT1", "RFT2"], WALL_PLATFORM_1).replace("max_gap_frames = 500", "max_gap_frames = 10");
        let map = LabelMap::parse(&map_path, &text).unwrap();
        let err = import_c3d(&data("sample01_Eb015pi.c3d"), &map, &map_path).unwrap_err().to_string();
        assert!(err.contains("\"LFT1\" is missing in frames 0-24"), "{err}");
        // A joint left out of the map.
        let text = map_for(&["RFT1", "RFT2"], WALL_PLATFORM_1).replace("RHand = ", "# RHand = ");
        let map = LabelMap::parse(&map_path, &text).unwrap();
        let err = import_c3d(&data("sample01_Eb015pi.c3d"), &map, &map_path).unwrap_err().to_string();
        assert!(err.contains("map.toml") && err.contains("joints.RHand"), "{err}");
        // Zero mass.
        let text = map_for(&["RFT1", "RFT2"], WALL_PLATFORM_1).replace("mass_kg = 70.0", "mass_kg = 0.0");
        let map = LabelMap::parse(&map_path, &text).unwrap();
        let err = import_c3d(&data("sample01_Eb015pi.c3d"), &map, &map_path).unwrap_err().to_string();
        assert!(err.contains("mass_kg"), "{err}");
        // A broken map.
        let err = LabelMap::parse(&map_path, "[joints\n").unwrap_err().to_string();
        assert!(err.contains("map.toml") && err.contains("bad label map"), "{err}");
    }

    fn example_map(name: &str) -> (PathBuf, LabelMap) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/label-maps").join(name);
        let map = LabelMap::load(&path).unwrap_or_else(|e| panic!("{e}"));
        for j in Joint::ALL {
            assert!(map.joints.get(j.name()).is_some_and(|l| !l.is_empty()), "{name}: {} unmapped", j.name());
        }
        (path, map)
    }

    #[test]
    fn shipped_example_label_maps_import() {
        // The TYPE-4 plate sample imports with its example map; the plate's 6x6 calibration
        // gives newtons (the subject's weight, several hundred N, into the "wall").
        let (path, map) = example_map("ist-gait-type4-plate.toml");
        let rec = import_c3d(&data("sample00_IST_Gait_with_EMG.c3d"), &map, &path).unwrap();
        assert_eq!(rec.source, "C3D file sample00_IST_Gait_with_EMG.c3d");
        let min_fy = rec.wall.iter().map(|w| w.force_n[1]).fold(f64::INFINITY, f64::min);
        assert!((-1000.0..-400.0).contains(&min_fy), "min Fy {min_fy}");
        // The Plug-in Gait map names the full-body marker set; no sample is a full-body capture,
        // so a lower-body Vicon file is refused naming every marker it lacks, joint by joint.
        let (path, map) = example_map("plug-in-gait.toml");
        let err = import_c3d(&data("sample00_Vicon_pyCGM2_CGM24_Walking01.c3d"), &map, &path).unwrap_err().to_string();
        assert!(err.contains("POINT:LABELS has no \"LFHD\", \"RFHD\", \"LBHD\", \"RBHD\" (mapped to HeadTop), \"C7\", \"CLAV\" (mapped to Neck)"), "{err}");
        assert!(err.contains("and those of 4 more joints (16 labels of the map missing)"), "{err}");
        // The same, joint by joint, from what the file holds: the lower body is there.
        let fit = fit_label_map(&inspect_c3d(&data("sample00_Vicon_pyCGM2_CGM24_Walking01.c3d")).unwrap(), &map);
        assert!(!fit.fits());
        let lacking: Vec<&str> = fit.joints.iter().filter(|j| !j.missing.is_empty()).map(|j| j.joint).collect();
        assert_eq!(
            lacking,
            ["HeadTop", "Neck", "RShoulder", "LShoulder", "RElbow", "LElbow", "RWrist", "LWrist", "RHand", "LHand"]
        );
        assert_eq!(fit.joints.iter().map(|j| j.missing.len()).sum::<usize>(), 16);
        assert!(fit.wall.is_empty(), "{:?}", fit.wall);
    }

    /// A trial sheet gives each trial its subject and condition in place of the map's (which may
    /// leave them out); its errors name the line and the field.
    #[test]
    fn a_trial_sheet_gives_each_import_its_subject_and_condition() {
        let dir = tempfile::tempdir().unwrap();
        let sheet_path = dir.path().join("session").join("trials.csv");
        let text = "# a session\n\nFile,Subject,mass_kg,height_m,sex,condition,repetition,notes\n\
                    ist.c3d, \"P07\" ,64.0,1.70,female,walking-0-45,2,first try\n\
                    /data/b.c3d,P08,80,1.8,male,jogging-45-90,1,\n";
        let sheet = TrialSheet::parse(&sheet_path, text).unwrap();
        assert_eq!(sheet.trials.len(), 2);
        let t = &sheet.trials[0];
        assert_eq!((t.line, t.file.clone()), (4, dir.path().join("session").join("ist.c3d")));
        assert_eq!((t.subject.id.as_str(), t.subject.mass_kg, t.subject.sex.as_str()), ("P07", Some(64.0), "female"));
        assert_eq!((t.condition.name.as_str(), t.condition.repetition), ("walking-0-45", 2));
        assert_eq!(sheet.trials[1].file, PathBuf::from("/data/b.c3d"));
        // A map without [subject] and [condition] is refused alone, and imports with a trial's.
        let map_path = dir.path().join("map.toml");
        let bare = map_for(&["RASI", "LASI", "VSAC"], WALL_PLATFORM_1);
        let bare = &bare[..bare.find("\n[subject]").unwrap()];
        let map = LabelMap::parse(&map_path, bare).unwrap();
        let err = import_c3d(&data("sample00_IST_Gait_with_EMG.c3d"), &map, &map_path).unwrap_err().to_string();
        assert!(err.contains("the map has no [subject] table") && err.contains("--trials"), "{err}");
        let rec = import_c3d(&data("sample00_IST_Gait_with_EMG.c3d"), &t.label_map(&map), &map_path).unwrap();
        assert_eq!((rec.subject.id.as_str(), rec.subject.mass_kg, rec.repetition), ("P07", 64.0, 2));
        assert_eq!(rec.condition.to_string(), "walking-0-45");
        // Errors name the line and what is wrong.
        let header = "file,subject,mass_kg,height_m,sex,condition,repetition\n";
        for (row, want) in [
            (
                "a.c3d,P1,70,1.7,other,walking-0-45,1",
                "trials.csv:2: bad trial sheet: sex = \"other\" must be female or male",
            ),
            ("a.c3d,P1,-70,1.7,male,walking-0-45,1", ":2: bad trial sheet: mass_kg = \"-70\" is not a positive number"),
            (
                "a.c3d,P1,70,1.7,male,walking-0-45,0",
                ":2: bad trial sheet: repetition = \"0\" is not a whole number from 1",
            ),
            ("a.c3d,P1,70,1.7,male,sprinting-0-45,1", ":2: bad trial sheet: condition: unknown speed \"sprinting\""),
            // The subject checked as the import checks it: over 500 kg.
            ("a.c3d,P1,7000,1.7,male,walking-0-45,1", ":2: bad trial sheet: subject.mass_kg = 7000"),
            (",P1,70,1.7,male,walking-0-45,1", ":2: bad trial sheet: file is empty"),
            ("a.c3d,P1,70,1.7", ":2: bad trial sheet: repetition is empty"),
            ("", ":1: bad trial sheet: no trials below the header"),
        ] {
            let err = TrialSheet::parse(&sheet_path, &format!("{header}{row}\n")).unwrap_err().to_string();
            assert!(err.contains(want), "{row}: {err}");
        }
        let err = TrialSheet::parse(&sheet_path, "file,subject,mass_kg\na,b,1\n").unwrap_err().to_string();
        assert!(
            err.contains(":1: bad trial sheet: no column \"height_m\" (a trial sheet needs file, subject,"),
            "{err}"
        );
        let err = TrialSheet::parse(&sheet_path, "# nothing\n").unwrap_err().to_string();
        assert!(err.contains("no header row"), "{err}");
        // As a spreadsheet exports it: a byte-order mark, Windows line ends; or semicolons.
        let excel = format!("\u{feff}{}\r\n{}\r\n", header.trim_end(), "a.c3d,P1,70,1.7,F,walking-0-45,1");
        let sheet = TrialSheet::parse(&sheet_path, &excel).unwrap();
        assert_eq!((sheet.trials[0].condition.repetition, sheet.trials[0].subject.sex.as_str()), (1, "F"));
        let err = TrialSheet::parse(&sheet_path, &excel.replace(',', ";")).unwrap_err().to_string();
        assert!(err.contains(":1: bad trial sheet: fields are separated by ';'"), "{err}");
    }

    /// A label map checked against a file without reading its frames: labels with the map's
    /// prefix, unmapped joints, a platform or analog channels the file does not have.
    #[test]
    fn a_label_map_is_checked_against_what_the_file_holds() {
        let info = inspect_c3d(&data("sample25_analogfpscale03.c3d")).unwrap();
        let path = Path::new("map.toml");
        let text = format!("label_prefix = \"IS070607:\"\n{}", map_for(&["LASI", "RASI", "LKNE"], WALL_PLATFORM_2));
        let fit = fit_label_map(&info, &LabelMap::parse(path, &text).unwrap());
        assert!(fit.fits(), "{fit:?}");
        assert_eq!(
            fit.joints[0].labels.as_deref(),
            Some(&["IS070607:LASI".to_owned(), "IS070607:RASI".to_owned()][..])
        );
        // Without the prefix no label is found; a joint left out is unmapped.
        let text = map_for(&["LASI", "RASI"], WALL_PLATFORM_2).replace("RHand = ", "# RHand = ");
        let fit = fit_label_map(&info, &LabelMap::parse(path, &text).unwrap());
        assert!(!fit.fits());
        assert!(fit.joints.iter().filter(|j| j.joint != "RHand").all(|j| j.missing.len() == 2), "{fit:?}");
        assert!(fit.joints.iter().any(|j| j.joint == "RHand" && j.labels.is_none()));
        // A third platform, and analog channels of which one is not in the file.
        let text = map_for(&["LASI"], WALL_PLATFORM_2).replace("platform = 2", "platform = 3");
        let fit = fit_label_map(&info, &LabelMap::parse(path, &text).unwrap());
        assert_eq!(fit.wall, ["wall.platform = 3, but the file has 2 force platforms"]);
        let text = map_for(&["LASI"], WALL_PLATFORM_2)
            .replace("platform = 2", "channels = [\"Fx1\", \"Fy1\", \"Fz1\", \"Mx1\", \"My1\", \"Nope\"]");
        let fit = fit_label_map(&info, &LabelMap::parse(path, &text).unwrap());
        assert_eq!(fit.wall, ["ANALOG:LABELS has no \"Nope\" (in wall.channels)"]);
    }

    /// A drafted map parses, maps what the file's names allow (the subject prefix found, pyCGM2's
    /// joint centres preferred to markers about the joint), leaves the rest unmapped with a
    /// comment, and once those are filled in, imports.
    #[test]
    fn a_drafted_label_map_maps_what_the_file_names_and_imports_once_completed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("draft.toml");
        // pyCGM2's output: the lower body's joint centres, no upper body.
        let file = data("sample00_Vicon_pyCGM2_CGM24_Walking01.c3d");
        let info = inspect_c3d(&file).unwrap();
        let draft = draft_label_map(&info, "walk.c3d");
        let map = LabelMap::parse(&path, &draft).unwrap_or_else(|e| panic!("{e}\n{draft}"));
        assert_eq!(map.joints["Pelvis"], ["LHJC_CGM_2.4", "RHJC_CGM_2.4"]);
        assert_eq!(map.joints["RKnee"], ["RKJC_CGM_2.4"]);
        assert_eq!(map.joints["RToe"], ["RTOE"]);
        assert!(!map.joints.contains_key("RHand"), "{draft}");
        assert!(draft.contains("# RHand = []   # none of RFIN in this file"), "{draft}");
        assert!(draft.contains("# 10 joints above are not mapped yet"), "{draft}");
        assert!(draft.contains("#   1: TYPE-2, analog channels [1, 2, 3, 4, 5, 6], peak |Fz| 1035 N"), "{draft}");
        let fit = fit_label_map(&info, &map);
        assert!(fit.joints.iter().all(|j| j.missing.is_empty()) && fit.wall.is_empty(), "{fit:?}");
        let err = import_c3d(&file, &map, &path).unwrap_err().to_string();
        assert!(err.contains("joints.HeadTop is not mapped"), "{err}");
        // The upper body filled in (on the pelvis, as the IST example map does) and the wall
        // set to the floor plate: it imports.
        let mut text = draft.clone();
        for j in ["HeadTop", "Neck", "RShoulder", "LShoulder", "RElbow", "LElbow", "RWrist", "LWrist", "RHand", "LHand"]
        {
            text = text.replace(&format!("# {j} = []"), &format!("{j} = [\"LASI\"] #"));
        }
        let text = text
            .replace("normal = [0.0, -1.0, 0.0]", "normal = [0.0, 0.0, 1.0]")
            .replace("max_gap_frames = 10 ", "max_gap_frames = 500");
        let map = LabelMap::parse(&path, &text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert!(fit_label_map(&info, &map).fits());
        let rec = import_c3d(&file, &map, &path).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(rec.joint_names.len(), 19);
        // A subject prefix most labels carry is found, and the names matched behind it.
        let draft = draft_label_map(&inspect_c3d(&data("sample25_analogfpscale03.c3d")).unwrap(), "s25.c3d");
        let map = LabelMap::parse(&path, &draft).unwrap();
        assert_eq!(map.label_prefix, "IS070607:");
        assert_eq!(map.joints["Pelvis"], ["LASI", "RASI", "LPSI", "RPSI"]);
        assert_eq!(map.wall.platform, Some(1));
        // A file without a force platform: the wall is left to the user, its analog labels listed.
        let draft = draft_label_map(&inspect_c3d(&data("sample13_Dance1.c3d")).unwrap(), "dance.c3d");
        let map = LabelMap::parse(&path, &draft).unwrap();
        assert_eq!((map.wall.platform, map.wall.channels.as_ref()), (None, None));
        assert!(draft.contains("# Its analog labels: Channel1, Channel2"), "{draft}");
    }

    #[test]
    fn caught_reader_panics_print_nothing() {
        // One corrupt byte in the parameter section of Eb015pi (byte 3090 set to 149) makes the
        // c3dio reader panic. The error names the file, and the panic's own message does not
        // reach stderr (checked in a child process running this test, whose stderr we read).
        if let Some(file) = std::env::var_os("PUSHOFF_PANIC_CHILD") {
            let err = inspect_c3d(Path::new(&file)).unwrap_err().to_string();
            println!("error: {err}");
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let mut bytes = std::fs::read(data("sample01_Eb015pi.c3d")).unwrap();
        bytes[3090] = 149;
        let corrupt = dir.path().join("corrupt.c3d");
        std::fs::write(&corrupt, &bytes).unwrap();
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "c3d_files::caught_reader_panics_print_nothing", "--nocapture"])
            .env("PUSHOFF_PANIC_CHILD", &corrupt)
            .output()
            .unwrap();
        let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(stdout.contains("corrupt.c3d: not a readable C3D file: the C3D reader failed"), "{stdout}");
        assert!(!stderr.contains("panicked"), "the caught panic was printed: {stderr}");
    }

    #[test]
    fn truncated_c3d_files_are_named_never_panic() {
        let dir = tempfile::tempdir().unwrap();
        for (file, ..) in EXPECTED {
            let bytes = std::fs::read(data(file)).unwrap();
            for frac in [0.0005, 0.2, 0.5, 0.97] {
                let cut = dir.path().join(format!("cut-{file}"));
                std::fs::write(&cut, &bytes[..(bytes.len() as f64 * frac) as usize]).unwrap();
                let err = inspect_c3d(&cut).unwrap_err().to_string();
                assert!(err.contains("cut-") && err.contains("C3D"), "{file} at {frac}: {err}");
            }
        }
    }
}

mod scene {
    use super::*;
    use foxglove::Decode as _;
    use foxglove::messages::SceneUpdate;

    #[test]
    fn a_recording_shows_the_person_the_com_the_wall_and_the_wall_force_in_foxglove() {
        let config = small_config();
        let subjects = config.subjects();
        let (rec, truth) = synthesize_push(&config, &subjects[0], 0, &Condition::study_grid()[1], 1).unwrap();
        let bytes = recording_to_mcap(&rec, Some(&truth)).unwrap();
        let mut schemas = std::collections::BTreeMap::new();
        let mut scenes = Vec::new();
        for msg in mcap::MessageStream::new(&bytes).unwrap() {
            let msg = msg.unwrap();
            let schema = msg.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
            schemas.insert(msg.channel.topic.clone(), (schema, msg.channel.message_encoding.clone()));
            if msg.channel.topic == pushoff_skill::scene::TOPIC_SCENE {
                scenes.push((msg.log_time, SceneUpdate::decode(&msg.data[..]).unwrap()));
            }
        }
        // Stable protocol names, not Rust paths.
        assert_eq!(schemas["/joints"].0, "pushoff.Joints");
        assert_eq!(schemas["/wall/wrench"].0, "pushoff.Wrench");
        assert_eq!(schemas["/truth/com"].0, "pushoff.TruthCom");
        assert_eq!(schemas["/scene"], ("foxglove.SceneUpdate".to_owned(), "protobuf".to_owned()));
        // About 30 frames a second over the recording.
        let span_s = rec.joints_m.len() as f64 / rec.mocap_rate_hz;
        assert!((scenes.len() as f64 - 30.0 * span_s).abs() < 3.0, "{} scenes over {span_s} s", scenes.len());
        let joints_in_wall = rec.joints_in_wall().unwrap();
        let model = MassModel::new(&rec.subject, ComMode::CylinderCentre);
        let mut arrows = 0;
        for (_, update) in &scenes {
            let person = update.entities.iter().find(|e| e.id == "person").unwrap();
            assert!(update.entities.iter().any(|e| e.id == "wall" && e.cubes.len() == 1));
            assert_eq!(person.spheres.len(), 20, "19 joints and the CoM");
            assert_eq!(person.lines[0].points.len(), 2 * BONES.len(), "one segment per bone");
            arrows += person.arrows.len();
        }
        assert!(arrows > 3, "the wall force is drawn while the hand pushes ({arrows} frames)");
        // The CoM sphere is the mass model's CoM of the frame (world frame; here world = wall).
        let (t0, first) = &scenes[0];
        let frame = ((*t0 as f64 * 1e-9 - rec.mocap_start_s) * rec.mocap_rate_hz).round() as usize;
        let com = model.com(&joints_in_wall[frame].map(|p| rec.world_from_wall.apply(p)));
        let sphere = &first.entities[0].spheres[19];
        let p = sphere.pose.as_ref().unwrap().position.as_ref().unwrap();
        assert!((p.x - com[0]).abs() < 1e-9 && (p.y - com[1]).abs() < 1e-9 && (p.z - com[2]).abs() < 1e-9);
        // And the recording still reads back unchanged.
        let (back, _) = recording_from_mcap(Path::new("mem.mcap"), &bytes).unwrap();
        assert_eq!(back, rec);
    }
}
