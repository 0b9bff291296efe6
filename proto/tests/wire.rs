//! The wire format, pinned and fuzzed.
//!
//! `golden`: one JSON file per message kind under `proto/tests/golden/`, checked both ways: the
//! file decodes into the sample value, and the sample encodes into exactly the file. A failing
//! golden test means the wire format changed: that is a migration (bump the message's schema
//! version, say so in the notes, keep readers of the old version if users hold such files), not
//! a reason to regenerate the file. New message kinds get their file with
//! `PUSHOFF_BLESS=1 cargo test -p pushoff-proto --test wire`, which writes only missing files.
//!
//! `round_trip`: proptest encodes arbitrary values of every message and decodes them back.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use std::path::PathBuf;

use pushoff_proto::channels::{
    JointsMessage, Pose, RecordingHeader, ReflexModeName, RolloutCaseMessage, RolloutStateMessage, TruthComMessage,
    TruthFootMessage, TruthHeader, WrenchMessage,
};
use pushoff_proto::*;
use serde::Serialize;
use serde::de::DeserializeOwned;

fn condition(name: &str) -> Condition {
    name.parse().unwrap()
}

fn skill() -> ConditionSkill {
    let f = |a0: f64| Fourier3 { a0, a: [-20.0, 4.5, -1.25], b: [12.0, -3.0, 0.5], w_rad: 3.5 };
    ConditionSkill {
        condition: condition("walking-0-45"),
        n_pushes: 33,
        n_subjects: 11,
        hand_in_com: CubicPath {
            x: Cubic { coeffs: [0.25, -0.5, 0.125, 0.0] },
            y: Cubic { coeffs: [-0.375, 0.0625, 0.0, 0.0] },
            z: Cubic { coeffs: [0.3125, 0.0, -0.03125, 0.0] },
            rms_m: [0.01, 0.02, 0.005],
            n_samples: 1320,
        },
        force_in_com: FourierForce { x: f(10.0), y: f(-80.0), z: f(5.0), rms_n: [4.0, 8.5, 2.25], n_samples: 3333 },
        duration_s: MeanStd { mean: 0.35, std: 0.05 },
        freemotion_hand_in_com_m: [0.25, -0.375, 0.3125],
        targets: SkillTargets {
            displacement_2s_m: [1.5, 1.25],
            push_off_angle_deg: 44.5,
            heading_deg: 40.25,
            approach_speed_mps: Some(1.25),
        },
        human: HumanBody { mass_kg: 70.5, shoulder_in_com_m: [0.0, -0.1875, 0.375], arm_reach_m: 0.6875 },
    }
}

fn outcome() -> RolloutOutcome {
    RolloutOutcome {
        schema_version: OUTCOME_SCHEMA_VERSION,
        robot: "pushbot".into(),
        condition: condition("walking-0-45"),
        phi_deg: -20.5,
        inv_k: 0.005,
        cost_total: 57.25,
        cost_position: Some(0.25),
        cost_angle: Some(1725.0),
        cost_heading: Some(15.0),
        pos_error_m: Some(0.25),
        impulse_n_s: 0.625,
        max_force_n: 27.5,
        other_impulse_n_s: 1.25,
        contact_duration_s: 0.049,
        contact: true,
        fell: false,
        blew_up: false,
        first_contact_s: Some(0.501),
        steps: 2502,
        time_exponent: None,
    }
}

/// A server's state: one campaign in its first CMA-ES run (one candidate of the generation told),
/// one done.
fn state_snapshot(summary: &RobotSummary) -> snapshot::StateSnapshot {
    use snapshot::*;
    let es = CmaesState {
        config: CmaesConfig {
            campaign: "pushbot/walking-0-45/run0".into(),
            x0: vec![-0.5, 0.25],
            sigma0: 0.2,
            bounds: vec![[-1.0, 1.0], [-1.0, 1.0]],
            lambda: Some(6),
            seed: 7,
        },
        n: 2,
        lambda: 6,
        weights: vec![0.625, 0.25, 0.125],
        mu_eff: 2.25,
        c_sigma: 0.5,
        d_sigma: 1.5,
        c_c: 0.625,
        c_1: 0.125,
        c_mu: 0.0625,
        chi_n: 1.25,
        mean: vec![-0.5, 0.25],
        sigma: 0.2,
        cov: vec![1.0, 0.0, 0.0, 1.0],
        p_sigma: vec![0.0, 0.0],
        p_c: vec![0.0, 0.0],
        generation: 0,
        rng: RngState { s: [1, 2, 3, u64::MAX], spare_normal: Some(-0.75) },
        pending: vec![(vec![-0.25, 0.5], Some(57.25)), (vec![-0.75, 0.0], None)],
        evaluations: 1,
        best: Some((vec![-0.25, 0.5], 57.25)),
    };
    let stopping = Stopping {
        max_evaluations: 240,
        tol_cost: 0.5,
        stall_generations: 6,
        tol_u: 1e-3,
        max_restarts: 6,
        design_per_dim: 24,
    };
    let running = CampaignState {
        name: "pushbot/walking-0-45".parse().unwrap(),
        robot: summary.clone(),
        condition: condition("walking-0-45"),
        seed: 7,
        stopping,
        space: SpaceState::default(),
        u0: vec![-1.0, -0.5],
        k0: 0.005,
        e0: None,
        phase: PhaseState::Run {
            es: Box::new(es),
            outcomes: vec![Some(outcome()), None],
            run_best: 57.25,
            run_history: vec![],
        },
        starts: vec![vec![-0.5, 0.25], vec![-1.0, -0.5]],
        best: Some(outcome()),
        copy_and_scale: Some(RolloutOutcome { phi_deg: 0.0, cost_total: 99.5, ..outcome() }),
        history: vec![99.5, 57.25],
        used: 3,
        restarts: 0,
        generations: 1,
        reasons: vec![],
    };
    let done_outcome = RolloutOutcome { condition: condition("walking-45-0"), ..outcome() };
    let done = CampaignState {
        name: "pushbot/walking-45-0".parse().unwrap(),
        condition: condition("walking-45-0"),
        space: SpaceState { weights: [3000.0, 0.01, 1.0], time_exponent: Some([0.0, 2.0]) },
        e0: Some(0.75),
        u0: vec![-1.0, -0.5, -0.25],
        phase: PhaseState::Done,
        starts: vec![],
        best: Some(done_outcome.clone()),
        copy_and_scale: Some(done_outcome),
        history: vec![57.25],
        used: 240,
        restarts: 6,
        generations: 30,
        reasons: vec![StopReason::TolCost, StopReason::MaxEvaluations],
        ..running.clone()
    };
    StateSnapshot {
        schema_version: STATE_SNAPSHOT_SCHEMA_VERSION,
        journal_entries: 12,
        campaigns: vec![running, done],
        counters: vec![TrialCounters { issued: 4, completed: 3, ..TrialCounters::default() }, TrialCounters::default()],
        completed: vec![
            vec![
                "pushbot/walking-0-45/copy-and-scale/0/0".parse().unwrap(),
                "pushbot/walking-0-45/design/0/0".parse().unwrap(),
                "pushbot/walking-0-45/run0/0/0".parse().unwrap(),
            ],
            vec![],
        ],
        unattributed: TrialCounters::default(),
        agents_seen: vec!["lab-pc-1.0".into()],
    }
}

fn failed_outcome() -> RolloutOutcome {
    RolloutOutcome { steps: 3001, ..RolloutOutcome::failed("ballbot", condition("jogging-45-90"), 90.0, 0.0015) }
}

fn trajectory() -> PushTrajectory {
    let point = |t_s: f64, phase, w: f64| TrajectoryPoint {
        t_s,
        phase,
        hand_in_frame_m: [0.125, -0.25, -0.0625],
        hand_velocity_in_frame_mps: [0.5, -1.25, 0.0],
        hand_acceleration_in_frame_mps2: [-4.0, 2.5, 0.125],
        force_offset_in_frame_m: [0.0, -0.03125, 0.0],
        expected_force_in_frame_n: [0.0, -125.0, 0.0],
        freemotion_weight: w,
    };
    PushTrajectory {
        schema_version: TRAJECTORY_SCHEMA_VERSION,
        robot: "ballbot".into(),
        condition: condition("walking-0-45"),
        speed_mps: Some(1.5),
        interpolated: true,
        extrapolated: false,
        blend: vec![
            BlendPart { condition: condition("walking-0-45"), weight: 0.75 },
            BlendPart { condition: condition("jogging-0-45"), weight: 0.25 },
        ],
        theta: theta(),
        time_exponent: 0.5,
        revision: 7,
        force_model: ForceModel::Offset,
        kp_x_n_per_m: 4000.0,
        scale: 1.0625,
        frame: FrameInfo {
            name: TrajectoryFrame::Shoulder,
            base_link: "body".into(),
            shoulder_in_base_m: [0.0, -0.25, 0.5],
        },
        rate_hz: 500.0,
        push_duration_s: 0.375,
        blend_duration_s: 0.075,
        recovery_duration_s: 0.1875,
        freemotion_hand_in_frame_m: [0.25, -0.125, -0.25],
        approach: Approach { speed_mps: 1.5, heading_in_wall_deg: -45.0, velocity_in_wall_mps: [1.0625, -1.0625] },
        points: vec![point(0.0, TrajectoryPhase::Push, 1.0), point(0.5625, TrajectoryPhase::Recovery, 0.0)],
    }
}

fn theta() -> Theta {
    Theta {
        phi_deg: -20.5,
        inv_k: 0.005,
        cost_total: Some(57.25),
        evaluations: 241,
        source: ThetaSource::Optimised,
        time_exponent: None,
    }
}

/// A message kind: its name, its sample encoded as a file is written, and a check that decodes
/// bytes and compares them with the sample.
type Sample = (&'static str, String, Box<dyn Fn(&[u8])>);

fn samples() -> Vec<Sample> {
    fn entry<T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug + 'static>(
        name: &'static str,
        value: T,
        decode: fn(&[u8]) -> T,
    ) -> Sample {
        let encoded = serde_json::to_string_pretty(&value).unwrap() + "\n";
        let check = move |bytes: &[u8]| {
            let back = decode(bytes);
            assert_eq!(back, value, "{name}: the golden file decodes into another value");
        };
        (name, encoded, Box::new(check))
    }
    fn serde<T: DeserializeOwned>(b: &[u8]) -> T {
        serde_json::from_slice(b).unwrap()
    }
    fn msg<T: Message>(b: &[u8]) -> T {
        T::from_json(b).unwrap()
    }
    let library = SkillLibrary {
        schema_version: SKILL_LIBRARY_SCHEMA_VERSION,
        source: "synthetic study, seed 1".into(),
        n_recordings: 33,
        settings: vec!["position low-pass = Butterworth order 4 at 6 Hz, zero-phase".into()],
        skills: vec![skill()],
    };
    let answer = SkillAnswer {
        schema_version: ANSWER_SCHEMA_VERSION,
        robot: "ballbot".into(),
        condition: condition("walking-0-45"),
        speed_mps: None,
        interpolated: false,
        extrapolated: false,
        blend: vec![BlendPart { condition: condition("walking-0-45"), weight: 1.0 }],
        skill: skill(),
        theta: Some(theta()),
        revision: 7,
    };
    let status = CampaignStatus {
        schema_version: CAMPAIGN_STATUS_SCHEMA_VERSION,
        robot: "pushbot".into(),
        condition: condition("jogging-45-60"),
        generation: 12,
        evaluations: 73,
        max_evaluations: 240,
        best: Some(BestTheta {
            phi_deg: -20.5,
            inv_k: 0.005,
            cost_total: 57.25,
            pos_error_m: Some(0.25),
            time_exponent: None,
        }),
        done: false,
        trials: TrialCounters {
            issued: 80,
            completed: 73,
            reissued: 2,
            duplicates: 1,
            rejected: RejectCounts {
                unknown_trial: 1,
                not_lease_holder: 0,
                malformed: 2,
                invalid: 1,
                refused_agent: 1,
            },
            lost: 0,
            audited: 2,
            audit_failed: 1,
            retracted: 4,
        },
    };
    let result = CampaignResult {
        campaign: "pushbot/walking-0-45".parse().unwrap(),
        best: outcome(),
        copy_and_scale: RolloutOutcome { phi_deg: 0.0, cost_total: 99.5, ..outcome() },
        best_cost_per_generation: vec![99.5, 70.0, 57.25],
        evaluations: 13,
        stopped_by: vec![StopReason::TolCost, StopReason::MaxEvaluations],
        weights: None,
    };
    let campaigns = CampaignsFile {
        schema_version: CAMPAIGNS_FILE_SCHEMA_VERSION,
        seed: 1,
        max_evaluations: 13,
        campaigns: vec![result],
        robot_hashes: [(
            "pushbot".to_owned(),
            pushoff_proto::RobotFiles::hash_of("name = \"pushbot\"\n", "<robot name=\"pushbot\"/>\n"),
        )]
        .into(),
    };
    let summary = RobotSummary {
        name: "pushbot".into(),
        mass_kg: 0.666,
        reach_m: 0.14,
        kp_x: 100.0,
        inv_k_max: 0.02,
        profile: ScenarioProfile::DynamicSimilarity,
        approach_mps: [None, Some(0.9)],
        force_model: ForceModel::FeedForward,
        time_exponent: 0.75,
        base_link: Some("body".into()),
        shoulder_in_base_m: Some([0.0, -0.0625, 0.025]),
    };
    let snapshot = state_snapshot(&summary);
    let header = RecordingHeader {
        schema_version: channels::RECORDING_SCHEMA_VERSION,
        name: "S01-walking-0-45-r1".into(),
        subject: Subject { id: "S01".into(), mass_kg: 72.5, height_m: 1.78, sex: Sex::Male },
        condition: condition("walking-0-45"),
        repetition: 1,
        source: "synth seed 1".into(),
        world_from_wall: Pose { translation_m: [1.0, 2.0, 0.0], rotation_wxyz: [1.0, 0.0, 0.0, 0.0] },
        mocap_rate_hz: 120.0,
        mocap_start_s: 0.0,
        wall_rate_hz: 1000.0,
        wall_start_s: 0.0,
        joint_names: vec!["Pelvis".into(), "RHand".into()],
    };
    let trial_id: TrialId = "pushbot/walking-0-45/run0/3/2".parse().unwrap();
    let trial = Trial {
        id: trial_id.clone(),
        lease: (2 << 32) | 17,
        robot: "pushbot".into(),
        robot_hash: "9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08".into(),
        condition: condition("walking-0-45"),
        skill_revision: 0,
        phi_deg: -20.5,
        inv_k: 0.005,
        lease_ms: 60000,
        time_exponent: None,
        secret: "5b1f0c9e2a7d4836b0e1f2a3c4d5e6f7".into(),
    };
    let trial_outcome = TrialOutcome {
        schema_version: TRIAL_SCHEMA_VERSION,
        trial: trial_id,
        lease: trial.lease,
        agent: "lab-pc-4211".into(),
        secret: trial.secret.clone(),
        outcome: outcome(),
    };
    let server_status = ServerStatus {
        schema_version: SERVER_STATUS_SCHEMA_VERSION,
        campaigns: 36,
        campaigns_done: 12,
        evaluations: 2890,
        agents: vec!["lab-pc-4211".into(), "vm-2027-local0".into()],
        queued: 40,
        leased: 2,
        leased_by_agent: [("lab-pc-4211".to_owned(), 1), ("vm-2027-local0".to_owned(), 1)].into(),
        trials: TrialCounters { issued: 2892, completed: 2890, ..TrialCounters::default() },
        leases_refused: 1,
        refused_agents: vec!["vm-2027-local0".into()],
        shed: ShedCounts { queries: 120, lease_requests: 0, outcomes: 3 },
    };
    let summary_msg = RunSummary {
        schema_version: TRIAL_SCHEMA_VERSION,
        campaigns: 36,
        evaluations: 8604,
        trials: TrialCounters {
            issued: 8610,
            completed: 8604,
            reissued: 6,
            audited: 170,
            audit_failed: 1,
            retracted: 12,
            ..TrialCounters::default()
        },
        starts: 2,
        agents_seen: vec!["lab-pc-4211".into(), "vm-2027-local0".into()],
        refused_agents: vec!["vm-2027-local0".into()],
        wall_s: 275.5,
    };
    let run_plan = RunPlan {
        schema_version: TRIAL_SCHEMA_VERSION,
        robots: vec!["pushbot".into(), "ballbot".into()],
        conditions: vec![condition("walking-0-45"), condition("jogging-45-90")],
        seed: 1,
        max_evaluations: 240,
        lease_ms: 60000,
        weights: None,
        time_exponent: None,
    };
    vec![
        entry(
            "lease_request",
            LeaseRequest {
                schema_version: LEASE_REQUEST_SCHEMA_VERSION,
                agent: "lab-pc-4211".into(),
                robots: vec!["pushbot".into()],
                max_trials: 1,
                build: Some(AgentBuild { version: "0.1.0".into(), target: "x86_64-unknown-linux-gnu".into() }),
            },
            msg::<LeaseRequest>,
        ),
        entry(
            "lease_reply_trials",
            LeaseReply::Trials { schema_version: TRIAL_SCHEMA_VERSION, trials: vec![trial] },
            msg::<LeaseReply>,
        ),
        entry(
            "lease_reply_no_work",
            LeaseReply::NoWork { schema_version: TRIAL_SCHEMA_VERSION, retry_after_ms: 250, finished: false },
            msg::<LeaseReply>,
        ),
        entry("trial_outcome", trial_outcome.clone(), msg::<TrialOutcome>),
        entry(
            "robot_files",
            RobotFiles::new("tinybot", "name = \"tinybot\"\nurdf = \"tinybot.urdf\"\n", "<robot name=\"tinybot\"/>"),
            msg::<RobotFiles>,
        ),
        entry("server_status", server_status, msg::<ServerStatus>),
        entry("run_summary", summary_msg, msg::<RunSummary>),
        entry("run_plan", run_plan, msg::<RunPlan>),
        entry(
            "journal_entry_outcome",
            JournalEntry::Outcome { outcome: Box::new(trial_outcome) },
            serde::<JournalEntry>,
        ),
        entry(
            "journal_entry_close",
            JournalEntry::Close { campaign: "pushbot/walking-0-45".into() },
            serde::<JournalEntry>,
        ),
        entry(
            "journal_entry_refuse_agent",
            JournalEntry::RefuseAgent {
                agent: "vm-2027-local0".into(),
                reason: "the audit of pushbot/walking-0-45/run0/3/2: the agent said cost_total Some(12.5), the server's rerun gives Some(48.25)".into(),
            },
            serde::<JournalEntry>,
        ),
        entry("skill_library", library, msg::<SkillLibrary>),
        entry("skill_answer", answer, msg::<SkillAnswer>),
        entry("push_trajectory", trajectory(), msg::<PushTrajectory>),
        entry(
            "error_answer",
            ErrorAnswer::new("pushoff/skill/ballbot/walking/nan/45", "entry_deg must be a finite number, got NaN"),
            msg::<ErrorAnswer>,
        ),
        entry("rollout_outcome", outcome(), msg::<RolloutOutcome>),
        entry("rollout_outcome_failed", failed_outcome(), msg::<RolloutOutcome>),
        entry("campaign_status", status, msg::<CampaignStatus>),
        entry("campaigns_file", campaigns, msg::<CampaignsFile>),
        entry("robot_summary", summary, serde::<RobotSummary>),
        entry("state_snapshot", snapshot, msg::<snapshot::StateSnapshot>),
        entry("recording_header", header, serde::<RecordingHeader>),
        entry(
            "truth_header",
            TruthHeader {
                contact_s: [1.25, 1.625],
                wall_normal_impulse_n_s: 60.5,
                peak_force_n: 330.25,
                delta_p_tn_n_s: 75.0,
                mocap_rate_hz: 120.0,
                wall_rate_hz: 1000.0,
            },
            serde::<TruthHeader>,
        ),
        entry(
            "joints_message",
            JointsMessage { t_s: 0.25, positions_m: vec![[0.5, 1.0, 1.0], [0.75, 0.5, 1.25]] },
            serde::<JointsMessage>,
        ),
        entry(
            "wrench_message",
            WrenchMessage { t_s: 0.001, force_n: [1.5, -300.0, 2.0], torque_nm: [0.0, 0.25, -0.5] },
            serde::<WrenchMessage>,
        ),
        entry(
            "truth_com_message",
            TruthComMessage {
                t_s: 0.25,
                com_m: [0.5, 1.0, 1.0],
                com_velocity_mps: [1.25, -0.5, 0.0],
                heading_rad: -0.5,
            },
            serde::<TruthComMessage>,
        ),
        entry(
            "truth_foot_message",
            TruthFootMessage { t_s: 0.001, force_n: [10.0, 20.0, 700.0] },
            serde::<TruthFootMessage>,
        ),
        entry(
            "rollout_state_message",
            RolloutStateMessage {
                t_s: 0.5,
                com_m: [0.125, 0.5, 0.25],
                velocity_mps: [0.75, -0.25, 0.0],
                heading_deg: -45.0,
                wall_force_n: 12.5,
                hand_command_m: [0.25, 0.0625, 0.25],
                hand_m: [0.25, 0.0, 0.25],
                mode: ReflexModeName::Push,
                other_wall_link: Some("r_forearm".into()),
            },
            serde::<RolloutStateMessage>,
        ),
        entry(
            "rollout_case_message",
            RolloutCaseMessage { index: 2, case: "walking-0-45".into(), start_s: 7.5, outcome: outcome() },
            serde::<RolloutCaseMessage>,
        ),
    ]
}

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

#[test]
fn golden_files_decode_into_the_samples_and_the_samples_encode_into_the_files() {
    let bless = std::env::var_os("PUSHOFF_BLESS").is_some();
    let mut missing = Vec::new();
    for (name, encoded, check) in samples() {
        let path = golden_dir().join(format!("{name}.json"));
        let Ok(file) = std::fs::read_to_string(&path) else {
            if bless {
                std::fs::create_dir_all(golden_dir()).unwrap();
                std::fs::write(&path, &encoded).unwrap();
            } else {
                missing.push(name);
            }
            continue;
        };
        check(file.as_bytes());
        assert_eq!(
            file,
            encoded,
            "{name}: the wire format changed. This is a migration: bump the message's schema version \
             and say so, do not just regenerate {}",
            path.display()
        );
    }
    assert!(missing.is_empty(), "golden files missing (PUSHOFF_BLESS=1 writes them): {missing:?}");
}

#[test]
fn every_message_kind_has_a_golden_file() {
    let names: Vec<&str> = samples().iter().map(|s| s.0).collect();
    let files: Vec<String> = std::fs::read_dir(golden_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().trim_end_matches(".json").to_owned())
        .collect();
    for f in &files {
        assert!(names.contains(&f.as_str()), "golden file {f}.json has no sample: a message kind was removed?");
    }
    assert_eq!(files.len(), names.len());
}

mod round_trip {
    use super::*;
    use proptest::prelude::*;

    fn num() -> impl Strategy<Value = f64> {
        prop_oneof![
            prop::num::f64::NORMAL | prop::num::f64::ZERO | prop::num::f64::SUBNORMAL,
            -1e3..1e3f64,
            Just(0.1 + 0.2),
        ]
    }

    fn opt() -> impl Strategy<Value = Option<f64>> {
        prop::option::of(num())
    }

    fn v3() -> impl Strategy<Value = [f64; 3]> {
        [num(), num(), num()]
    }

    fn name() -> impl Strategy<Value = String> {
        "[a-z0-9_-]{1,16}"
    }

    fn cond() -> impl Strategy<Value = Condition> {
        (prop_oneof![Just(Speed::Walking), Just(Speed::Jogging)], 0.0..=90.0f64, 0.0..=90.0f64)
            .prop_map(|(speed, entry_deg, exit_deg)| Condition { speed, entry_deg, exit_deg })
    }

    fn fourier() -> impl Strategy<Value = Fourier3> {
        (num(), v3(), v3(), num()).prop_map(|(a0, a, b, w_rad)| Fourier3 { a0, a, b, w_rad })
    }

    fn cubic() -> impl Strategy<Value = Cubic> {
        [num(), num(), num(), num()].prop_map(|coeffs| Cubic { coeffs })
    }

    prop_compose! {
        fn skill_s()(condition in cond(), n in 0usize..1000, x in cubic(), y in cubic(), z in cubic(), r in v3(),
                     fx in fourier(), fy in fourier(), fz in fourier(), d in (num(), num()), free in v3(),
                     t in (num(), num(), num(), num()), h in (num(), v3(), num())) -> ConditionSkill {
            ConditionSkill {
                condition, n_pushes: n, n_subjects: n / 3,
                hand_in_com: CubicPath { x, y, z, rms_m: r, n_samples: n * 40 },
                force_in_com: FourierForce { x: fx, y: fy, z: fz, rms_n: r, n_samples: n * 101 },
                duration_s: MeanStd { mean: d.0, std: d.1 },
                freemotion_hand_in_com_m: free,
                targets: SkillTargets {
                    displacement_2s_m: [t.0, t.1],
                    push_off_angle_deg: t.2,
                    heading_deg: t.3,
                    approach_speed_mps: Some(t.1.abs() + 0.5),
                },
                human: HumanBody { mass_kg: h.0, shoulder_in_com_m: h.1, arm_reach_m: h.2 },
            }
        }
    }

    prop_compose! {
            fn outcome_s()(robot in name(), condition in cond(), th in (num(), num(), num()), costs in (opt(), opt(), opt(), opt()),
                           rest in (num(), num(), num()), flags in (any::<bool>(), any::<bool>(), any::<bool>()),
                           first in opt(), steps in any::<u64>()) -> RolloutOutcome {
                RolloutOutcome {
                    schema_version: OUTCOME_SCHEMA_VERSION, robot, condition, phi_deg: th.0, inv_k: th.1, cost_total: th.2,
                    cost_position: costs.0, cost_angle: costs.1, cost_heading: costs.2, pos_error_m: costs.3,
                    impulse_n_s: rest.0, max_force_n: rest.1, other_impulse_n_s: rest.2 * 0.5, contact_duration_s: rest.2,
                    contact: flags.0, fell: flags.1, blew_up: flags.2, first_contact_s: first, steps,
    time_exponent: None,
                }
            }
        }

    fn counters() -> impl Strategy<Value = TrialCounters> {
        (any::<[u32; 13]>()).prop_map(|c| TrialCounters {
            issued: c[0].into(),
            completed: c[1].into(),
            reissued: c[2].into(),
            duplicates: c[3].into(),
            rejected: RejectCounts {
                unknown_trial: c[4].into(),
                not_lease_holder: c[5].into(),
                malformed: c[6].into(),
                invalid: c[7].into(),
                refused_agent: c[9].into(),
            },
            lost: c[8].into(),
            audited: c[10].into(),
            audit_failed: c[11].into(),
            retracted: c[12].into(),
        })
    }

    fn stop() -> impl Strategy<Value = StopReason> {
        prop_oneof![Just(StopReason::MaxEvaluations), Just(StopReason::TolCost), Just(StopReason::TolU)]
    }

    fn serde_round_trip<T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug>(v: &T) {
        let bytes = serde_json::to_vec(v).unwrap();
        let back: T = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(&back, v);
    }

    proptest! {
        #[test]
        fn skills_and_libraries(s in skill_s(), source in ".{0,40}", settings in prop::collection::vec(".{0,20}", 0..3)) {
            serde_round_trip(&s);
            let lib = SkillLibrary { schema_version: SKILL_LIBRARY_SCHEMA_VERSION, source, n_recordings: s.n_pushes, settings, skills: vec![s] };
            serde_round_trip(&lib);
        }

        #[test]
        fn answers(s in skill_s(), robot in name(), t in (num(), num(), opt(), any::<u64>()), rev in any::<u64>(), w in num(), key in ".{0,300}", error in ".{0,80}") {
            let theta = Theta { phi_deg: t.0, inv_k: t.1, cost_total: t.2, evaluations: t.3, source: ThetaSource::Interpolated, time_exponent: None };
            let a = SkillAnswer { schema_version: ANSWER_SCHEMA_VERSION, robot, condition: s.condition, speed_mps: Some(1.6), interpolated: true,
                extrapolated: false, blend: vec![BlendPart { condition: s.condition, weight: w }], skill: s, theta: Some(theta), revision: rev };
            serde_round_trip(&a);
            let e = ErrorAnswer::new(&key, error);
            prop_assert!(e.key.chars().count() <= MAX_QUOTED_KEY_CHARS);
            serde_round_trip(&e);
        }

        #[test]
        fn outcomes_and_campaigns(o in outcome_s(), c in outcome_s(), hist in prop::collection::vec(num(), 0..10),
                                  evals in any::<u64>(), stops in prop::collection::vec(stop(), 0..4), seed in any::<u64>()) {
            serde_round_trip(&o);
            let campaign = CampaignId::new(o.robot.parse().unwrap(), o.condition).unwrap();
            let r = CampaignResult { campaign, best: o, copy_and_scale: c, best_cost_per_generation: hist, evaluations: evals, stopped_by: stops, weights: None };
            serde_round_trip(&r);
            serde_round_trip(&CampaignsFile {
                schema_version: CAMPAIGNS_FILE_SCHEMA_VERSION,
                seed,
                max_evaluations: evals,
                campaigns: vec![r],
                robot_hashes: Default::default(),
            });
        }

        #[test]
        fn statuses_and_summaries(robot in name(), condition in cond(), g in any::<u64>(), best in prop::option::of((num(), num(), num(), opt())),
                                  done in any::<bool>(), trials in counters(), m in (num(), num(), num(), num()), speeds in [opt(), opt()]) {
            let status = CampaignStatus { schema_version: CAMPAIGN_STATUS_SCHEMA_VERSION, robot: robot.clone(), condition, generation: g,
                evaluations: g / 2, max_evaluations: g / 3,
                best: best.map(|b| BestTheta { phi_deg: b.0, inv_k: b.1, cost_total: b.2, pos_error_m: b.3, time_exponent: None }), done, trials };
            serde_round_trip(&status);
            let summary = RobotSummary { name: robot, mass_kg: m.0, reach_m: m.1, kp_x: m.2, inv_k_max: m.3,
                profile: ScenarioProfile::Paper, approach_mps: speeds, force_model: ForceModel::Offset,
                time_exponent: m.0, base_link: Some("body".into()), shoulder_in_base_m: Some([m.1, m.2, m.3]) };
            serde_round_trip(&summary);
        }

        #[test]
        fn mcap_channels(t in num(), rows in prop::collection::vec(v3(), 0..5), f in v3(), m in v3(), h in num(), o in outcome_s(), idx in any::<u32>()) {
            serde_round_trip(&JointsMessage { t_s: t, positions_m: rows });
            serde_round_trip(&WrenchMessage { t_s: t, force_n: f, torque_nm: m });
            serde_round_trip(&TruthComMessage { t_s: t, com_m: f, com_velocity_mps: m, heading_rad: h });
            serde_round_trip(&TruthFootMessage { t_s: t, force_n: f });
            serde_round_trip(&TruthHeader { contact_s: [t, h], wall_normal_impulse_n_s: f[0], peak_force_n: f[1], delta_p_tn_n_s: f[2], mocap_rate_hz: m[0], wall_rate_hz: m[1] });
            serde_round_trip(&RolloutStateMessage { t_s: t, com_m: f, velocity_mps: m, heading_deg: h, wall_force_n: t, hand_command_m: f, hand_m: m, mode: ReflexModeName::Recovery, other_wall_link: None });
            serde_round_trip(&RolloutCaseMessage { index: idx as usize, case: o.condition.name(), start_s: t, outcome: o });
            let pose = Pose { translation_m: f, rotation_wxyz: [m[0], m[1], m[2], h] };
            serde_round_trip(&RecordingHeader { schema_version: 1, name: "r".into(), subject: Subject { id: "S".into(), mass_kg: t, height_m: h, sex: Sex::Female },
                condition: "walking-0-45".parse().unwrap(), repetition: idx, source: String::new(), world_from_wall: pose,
                mocap_rate_hz: t, mocap_start_s: h, wall_rate_hz: f[0], wall_start_s: f[1], joint_names: vec!["a".into()] });
        }

        #[test]
        fn trials_leases_and_state(agent in "[A-Za-z0-9_.-]{1,20}", robots in prop::collection::vec(name(), 0..3), n in any::<u32>(),
                                   run in any::<u32>(), g in any::<u64>(), i in any::<u32>(), lease in any::<u64>(),
                                   th in (num(), num()), o in outcome_s(), retry in any::<u64>(), done in any::<bool>(),
                                   text in (".{0,40}", ".{0,40}"), counters in counters(), seed in any::<u64>()) {
            serde_round_trip(&LeaseRequest { max_trials: n, ..LeaseRequest::new(agent.clone(), robots.clone(), 1) });
            serde_round_trip(&LeaseRequest { build: None, ..LeaseRequest::new(agent.clone(), robots.clone(), n) });
            let step = [Step::CopyAndScale, Step::Design, Step::Run(run)][(run % 3) as usize];
            let id = TrialId::new(CampaignId::new(o.robot.parse().unwrap(), o.condition).unwrap().step(step), g, i as usize);
            prop_assert_eq!(id.to_string().parse::<TrialId>().unwrap(), id.clone());
            let trial = Trial { id: id.clone(), lease, robot: o.robot.clone(), robot_hash: text.0.clone(), condition: o.condition,
                skill_revision: g, phi_deg: th.0, inv_k: th.1, lease_ms: lease / 2, time_exponent: None,
                secret: format!("{lease:016x}{g:016x}") };
            serde_round_trip(&LeaseReply::Trials { schema_version: TRIAL_SCHEMA_VERSION, trials: vec![trial] });
            serde_round_trip(&LeaseReply::NoWork { schema_version: TRIAL_SCHEMA_VERSION, retry_after_ms: retry, finished: done });
            let t = TrialOutcome { schema_version: TRIAL_SCHEMA_VERSION, trial: id, lease, agent: agent.clone(),
                secret: format!("{lease:016x}{g:016x}"), outcome: o.clone() };
            serde_round_trip(&t);
            serde_round_trip(&JournalEntry::Outcome { outcome: Box::new(t) });
            serde_round_trip(&JournalEntry::Close { campaign: text.1.clone() });
            let files = RobotFiles::new(&o.robot, &text.0, &text.1);
            prop_assert_eq!(RobotFiles::from_json(&files.to_json()).unwrap(), files);
            serde_round_trip(&ServerStatus { schema_version: SERVER_STATUS_SCHEMA_VERSION, campaigns: g, campaigns_done: g / 2, evaluations: lease,
                agents: robots.clone(), queued: retry, leased: 1, leased_by_agent: [(agent, 1)].into(), trials: counters, leases_refused: g,
                refused_agents: robots.clone(), shed: ShedCounts { queries: g, lease_requests: seed, outcomes: lease } });
            serde_round_trip(&RunSummary { schema_version: TRIAL_SCHEMA_VERSION, campaigns: g, evaluations: lease, trials: counters,
                starts: seed, agents_seen: robots.clone(), refused_agents: robots.clone(), wall_s: th.0 });
            serde_round_trip(&RunPlan { schema_version: TRIAL_SCHEMA_VERSION, robots, conditions: vec![o.condition], seed,
                max_evaluations: g, lease_ms: lease, weights: Some([th.0.abs() + 1.0, 0.01, 1.0]), time_exponent: Some([0.0, 2.0]) });
        }

        #[test]
        fn valid_outcomes_pass_the_strict_decode(phi in -90.0..=90.0f64, k in 0.0..0.02f64, cost in 0.0..1e4f64, e in prop::option::of(0.0..10.0f64), steps in any::<u32>()) {
            let o = RolloutOutcome { phi_deg: phi, inv_k: k, cost_total: cost, pos_error_m: e, cost_position: e, steps: steps.into(), ..super::outcome() };
            prop_assert_eq!(RolloutOutcome::from_json(&o.to_json()).unwrap(), o);
        }
    }
}

/// A campaign's seed from the run seed and the case alone, as the README defines it (values by
/// an independent Python implementation of FNV-1a 64 and splitmix64).
#[test]
fn a_campaigns_seed_is_the_readmes_hash_of_the_run_seed_and_the_case() {
    let c = |s: &str| s.parse::<pushoff_proto::Condition>().unwrap_or_else(|e| panic!("{e}"));
    let seed = pushoff_proto::campaign_seed;
    assert_eq!(seed(1, "pushbot", &c("walking-0-45")), 2_233_052_040_881_273_585);
    assert_eq!(seed(1, "ballbot", &c("jogging-45-90")), 16_047_739_412_613_462_279);
    assert_eq!(seed(7, "pushbot", &c("walking-0-45")), 5_800_407_345_012_667_218);
}

/// The time exponent and the objective's weights where they enter: an outcome or a theta with
/// an exponent outside [0, 2], and a run plan with a negative, NaN or all-zero weight or an
/// upside-down range, are refused naming the field; within bounds they pass.
#[test]
fn time_exponents_and_weights_out_of_bounds_are_refused_by_name() {
    for e in [2.5, -0.1, f64::NAN] {
        let o = RolloutOutcome { time_exponent: Some(e), ..outcome() };
        assert!(o.validate().unwrap_err().to_string().contains("time_exponent"), "{e}");
        let t = Theta {
            phi_deg: 0.0,
            inv_k: 0.001,
            cost_total: None,
            evaluations: 0,
            source: ThetaSource::CopyAndScale,
            time_exponent: Some(e),
        };
        assert!(t.validate(0.01).unwrap_err().to_string().contains("theta.time_exponent"), "{e}");
    }
    assert!(RolloutOutcome { time_exponent: Some(1.5), ..outcome() }.validate().is_ok());
    let plan = |weights, time_exponent| RunPlan {
        schema_version: TRIAL_SCHEMA_VERSION,
        robots: vec!["pushbot".into()],
        conditions: vec![outcome().condition],
        seed: 1,
        max_evaluations: 10,
        lease_ms: 1000,
        weights,
        time_exponent,
    };
    assert!(plan(Some([3000.0, 0.01, 1.0]), Some([0.0, 2.0])).validate().is_ok());
    for w in [[-1.0, 0.01, 1.0], [f64::NAN, 0.01, 1.0], [0.0, 0.0, 0.0]] {
        assert!(plan(Some(w), None).validate().unwrap_err().to_string().contains("weights"), "{w:?}");
    }
    for r in [[1.5, 0.5], [0.0, 2.5], [-1.0, 1.0]] {
        assert!(plan(None, Some(r)).validate().unwrap_err().to_string().contains("time_exponent"), "{r:?}");
    }
}

/// Files written before the impulses were spelled in newton-seconds as `_n_s` (outcome schema
/// version 2: `impulse_ns`, `other_impulse_ns`; the truth header's `wall_impulse_n_ns`,
/// `delta_p_tn_ns`) still decode, into the same values, wherever the outcome is embedded; an
/// outcome of version 1 is refused by name.
#[test]
fn outcomes_and_truth_of_the_older_spelling_still_decode() {
    let old = |name: &str| {
        std::fs::read_to_string(golden_dir().join(format!("{name}.json")))
            .unwrap()
            .replace("\"impulse_n_s\"", "\"impulse_ns\"")
            .replace("\"other_impulse_n_s\"", "\"other_impulse_ns\"")
            .replace("\"wall_normal_impulse_n_s\"", "\"wall_impulse_n_ns\"")
            .replace("\"delta_p_tn_n_s\"", "\"delta_p_tn_ns\"")
            .replace("\"schema_version\": 3", "\"schema_version\": 2")
    };
    let v2 = old("rollout_outcome");
    assert!(v2.contains("\"impulse_ns\"") && v2.contains("\"schema_version\": 2"), "{v2}");
    let read = RolloutOutcome::from_json(v2.as_bytes()).unwrap();
    assert_eq!(read, outcome());
    assert_eq!(read.schema_version, OUTCOME_SCHEMA_VERSION);
    let trial = TrialOutcome::from_json(old("trial_outcome").as_bytes()).unwrap();
    assert_eq!(trial.outcome, outcome());
    let truth: TruthHeader = serde_json::from_str(&old("truth_header")).unwrap();
    assert_eq!(
        truth,
        serde_json::from_slice::<TruthHeader>(&std::fs::read(golden_dir().join("truth_header.json")).unwrap()).unwrap()
    );
    let v1 = v2.replace("\"schema_version\": 2", "\"schema_version\": 1");
    let e = RolloutOutcome::from_json(v1.as_bytes()).unwrap_err().to_string();
    assert!(e.contains("rollout outcome") && e.contains('1'), "{e}");
}

/// Names say their units without a clash: no field of any golden message (every message kind
/// has one) ends in `_ns`, which reads as nanoseconds beside `_us`; newton-seconds are `_n_s`.
#[test]
fn no_field_name_spells_newton_seconds_as_nanoseconds() {
    fn keys(v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    out.push(k.clone());
                    keys(x, out);
                }
            }
            serde_json::Value::Array(a) => a.iter().for_each(|x| keys(x, out)),
            _ => {}
        }
    }
    let mut names = Vec::new();
    for entry in std::fs::read_dir(golden_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "json") {
            let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            keys(&v, &mut names);
        }
    }
    assert!(names.iter().any(|n| n == "impulse_n_s"), "the goldens hold an outcome");
    let clashing: Vec<&String> = names.iter().filter(|n| n.ends_with("_ns") || n.contains("_ns_")).collect();
    assert!(clashing.is_empty(), "{clashing:?}");
}

/// A trial id is checked where a message enters: a step nobody spells, a campaign of another
/// robot than the trial's, refused by what is wrong.
#[test]
fn trial_ids_are_checked_where_messages_enter() {
    let golden = std::fs::read_to_string(golden_dir().join("lease_reply_trials.json")).unwrap();
    assert!(LeaseReply::from_json(golden.as_bytes()).is_ok());
    let e = LeaseReply::from_json(golden.replace("/run0", "/run00").as_bytes()).unwrap_err().to_string();
    assert!(e.contains("run00") && e.contains("step"), "{e}");
    let e = LeaseReply::from_json(golden.replace("pushbot/walking-0-45", "ballbot/walking-0-45").as_bytes())
        .unwrap_err()
        .to_string();
    assert!(e.contains("another robot or condition"), "{e}");
    let e = LeaseReply::from_json(golden.replace("pushbot/walking-0-45", "pushbot/walking-0-95").as_bytes())
        .unwrap_err()
        .to_string();
    assert!(e.contains("exit_deg"), "{e}");
    let outcome = std::fs::read_to_string(golden_dir().join("trial_outcome.json")).unwrap();
    assert!(TrialOutcome::from_json(outcome.as_bytes()).is_ok());
    let e = TrialOutcome::from_json(outcome.replace("\"campaign\": \"pushbot", "\"campaign\": \"Push Bot").as_bytes())
        .unwrap_err()
        .to_string();
    assert!(e.contains("robot name"), "{e}");
    // The key of an outcome names the trial: the same id, parsed back.
    let t = TrialOutcome::from_json(outcome.as_bytes()).unwrap();
    let key = keys::outcome_key("pushoff", &t.trial);
    assert_eq!(keys::parse_outcome_key("pushoff", &key).unwrap(), t.trial);
    for bad in ["pushoff/outcome/pushbot/walking-0-45/run0~3", "pushoff/outcome/pushbot/walking-0-45/run0~3~02"] {
        assert!(keys::parse_outcome_key("pushoff", bad).is_err(), "{bad}");
    }
}

/// Trial messages are version 2 (the lease's secret), lease requests 3 (the agent's build): the
/// files of a state folder written at version 1 (`run.json`, `run-summary.json`) still read, a
/// version-1 lease request or outcome (an agent that does not echo secrets) is refused by its
/// version, a version-2 lease request reads without a build.
#[test]
fn version_one_files_still_read_and_version_one_agents_are_refused() {
    let v1 = |name: &str| {
        std::fs::read_to_string(golden_dir().join(format!("{name}.json"))).unwrap().replacen(
            "\"schema_version\": 2",
            "\"schema_version\": 1",
            1,
        )
    };
    assert_eq!(RunPlan::from_json(v1("run_plan").as_bytes()).unwrap().schema_version, 1);
    assert_eq!(RunSummary::from_json(v1("run_summary").as_bytes()).unwrap().schema_version, 1);
    let request = std::fs::read_to_string(golden_dir().join("lease_request.json")).unwrap();
    let at = |v: u32| request.replacen("\"schema_version\": 3", &format!("\"schema_version\": {v}"), 1);
    let e = LeaseRequest::from_json(at(1).as_bytes()).unwrap_err().to_string();
    assert!(e.contains("lease request") && e.contains('1') && e.contains('3'), "{e}");
    // A lease request of version 2 (no build) still reads: another build than the server's.
    let v2: serde_json::Value = serde_json::from_str(&at(2)).unwrap();
    let mut v2 = v2.as_object().unwrap().clone();
    v2.remove("build");
    let r = LeaseRequest::from_json(&serde_json::to_vec(&v2).unwrap()).unwrap();
    assert_eq!((r.schema_version, r.build), (2, None));
    // A build's texts are checked by name.
    let e = LeaseRequest::from_json(request.replace("x86_64-unknown-linux-gnu", "x86 64").as_bytes())
        .unwrap_err()
        .to_string();
    assert!(e.contains("build.target"), "{e}");
    let e = TrialOutcome::from_json(v1("trial_outcome").as_bytes()).unwrap_err().to_string();
    assert!(e.contains("trial outcome"), "{e}");
    // A version-2 outcome whose secret is not 32 lowercase hex digits is refused by name.
    let golden = std::fs::read_to_string(golden_dir().join("trial_outcome.json")).unwrap();
    let upper = golden.replace("5b1f0c9e2a7d4836b0e1f2a3c4d5e6f7", "5B1F0C9E2A7D4836B0E1F2A3C4D5E6F7");
    let e = TrialOutcome::from_json(upper.as_bytes()).unwrap_err().to_string();
    assert!(e.contains("secret"), "{e}");
}

/// A `campaigns.json` written before files recorded their robots' hashes still decodes (no
/// hash, nothing to check).
#[test]
fn a_campaigns_file_without_robot_hashes_still_decodes() {
    let golden =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/campaigns_file.json"))
            .unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&golden).unwrap();
    assert!(value.as_object_mut().unwrap().remove("robot_hashes").is_some());
    let old = CampaignsFile::from_json(value.to_string().as_bytes()).unwrap();
    assert!(old.robot_hashes.is_empty());
    assert!(!String::from_utf8(old.to_json()).unwrap().contains("robot_hashes"));
}
