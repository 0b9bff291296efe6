//! The human-side pipeline across crates: synthetic recordings through MCAP files, analysis and
//! fit, to a skill library that the wire contract decodes and validates.

// Test helpers outside #[test] functions may unwrap too: a panic is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use pushoff_proto::{Condition, Message as _, SkillLibrary};
use pushoff_skill::{
    AnalysisSettings, SynthConfig, analyze, fit_library, read_recording, synthesize_push, write_recording,
};

#[test]
fn recordings_to_files_to_skills_to_json() {
    let dir = tempfile::tempdir().unwrap();
    let config = SynthConfig { seed: 11, ..SynthConfig::default() };
    let subjects = config.subjects();
    let condition: Condition = "jogging-45-60".parse().unwrap();
    let mut analyses = Vec::new();
    for (s, sub) in subjects.iter().enumerate().take(4) {
        let (rec, truth) = synthesize_push(&config, sub, s, &condition, 1).unwrap();
        let path = dir.path().join(format!("{}.mcap", rec.name));
        write_recording(&path, &rec, Some(&truth)).unwrap();
        let (back, back_truth) = read_recording(&path).unwrap();
        assert_eq!(
            back_truth.unwrap().wall_normal_impulse_n_s.to_bits(),
            truth.wall_normal_impulse_n_s.to_bits(),
            "lossless"
        );
        analyses.push(analyze(&back, &AnalysisSettings::default()).unwrap());
    }
    let lib = fit_library(&analyses, "pipeline test", AnalysisSettings::default().describe()).unwrap();
    let json = lib.to_json();
    let decoded = SkillLibrary::from_json(&json).unwrap();
    assert_eq!(decoded, lib);
    let skill = decoded.get(&condition).unwrap();
    assert_eq!(skill.n_pushes, 4);
    // Force offsets push the hand target further into the wall (the wall is on the right).
    let stiff = skill.xi_push(0.5, 0.0);
    let soft = skill.xi_push(0.5, 0.002);
    assert!(soft[1] < stiff[1]);
}
