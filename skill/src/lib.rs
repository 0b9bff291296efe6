//! `pushoff-skill`: the human side of pushoff, from a recording to a fitted skill library.
//!
//! - [`Recording`]: joint centres, wall wrench, rates, subject, condition, wall pose. Made by
//!   [`synthesize_study`] (physically consistent, with [`GroundTruth`]) or [`import_c3d`] (a lab's
//!   C3D file and a [`LabelMap`]; [`inspect_c3d`] says what a file holds, [`fit_label_map`]
//!   which labels of a map it lacks, [`draft_label_map`] drafts a map for it; a [`TrialSheet`]
//!   says which file is which subject's push, so one map serves a session); stored as MCAP by
//!   [`write_recording`] / [`read_recording`].
//! - [`MassModel`]: one cylinder per bone with de Leva masses; the body CoM.
//! - [`analyze`]: CoM, filtered velocity, momentum, contact, J_n, Delta p_tn ([`PushAnalysis`]);
//!   [`table1`] aggregates per condition (the paper's Table I).
//! - [`fit_library`]: per condition, the cubic hand path and Fourier force in the CoM frame,
//!   duration, freemotion pose and targets -> a [`pushoff_proto::SkillLibrary`]. Evaluate a skill
//!   with [`pushoff_proto::ConditionSkill::xi_push`].
//! - [`retarget`]: a skill on a robot (scale, duration, scenario, phi, 1/k, copy-and-scale);
//!   [`reflex`]: the reflex controller's hand targets once the hand touches the wall, and the
//!   [`pushoff_proto::PushTrajectory`] the server serves, sampled from them;
//!   [`blend_skills`]: a skill for any angles, blended from the neighbouring grid conditions.
//! - [`plots`]: the paper's Figs. 3, 5 and 6 as SVG; [`study`]: the steps of the study on
//!   folders (synthesise, analyse, write Table I, fit).
//!
//! ```
//! use pushoff_skill::{analyze, fit_library, synthesize_push, AnalysisSettings, SynthConfig};
//! use pushoff_proto::Condition;
//!
//! let config = SynthConfig::default();
//! let subjects = config.subjects();
//! let condition = Condition::study_grid()[1]; // walking-0-45
//! let pushes: Vec<_> = (1..=3)
//!     .map(|rep| {
//!         let (rec, _truth) = synthesize_push(&config, &subjects[0], 0, &condition, rep).unwrap();
//!         analyze(&rec, &AnalysisSettings::default()).unwrap()
//!     })
//!     .collect();
//! let library = fit_library(&pushes, "example", vec![]).unwrap();
//! let skill = &library.skills[0];
//! let xi = skill.xi_push(0.5, 0.001); // hand target in the CoM frame, metres
//! assert!(xi[1] < 0.0); // the wall is on the right
//! ```
#![deny(missing_docs)]

mod analysis;
mod blend;
mod body;
mod c3d;
mod c3d_map;
mod error;
mod filter;
mod fit;
mod mcap_io;
pub mod plots;
mod recording;
pub mod reflex;
pub mod retarget;
mod rng;
pub mod scene;
pub mod study;
mod synth;
mod table;
mod trials;

pub use analysis::{
    AnalysisSettings, FORCE_SAMPLES_PER_PUSH, PushAnalysis, analyze, conditions_of, mean_std, table1, wrap_deg,
};
pub use blend::{blend_skills, blend_weights};
pub use body::{BONES, Bone, ComMode, Cylinder, DENSITY_KG_PER_M3, Joint, MassModel, SegmentKind, dist};
pub use c3d::{C3dInfo, ConditionMap, LabelMap, PlatformInfo, SubjectMap, WallMap, import_c3d, inspect_c3d};
pub use c3d_map::{JointFit, MapFit, draft_label_map, fit_label_map};
pub use error::{FileError, RecordingError, SettingsError};
pub use filter::{Butterworth, FilterError, central_difference};
pub use fit::{FOURIER_W_RANGE, FitError, fit_condition, fit_cubic, fit_fourier3, fit_library};
pub use mcap_io::{read_recording, recording_files, recording_from_mcap, recording_to_mcap, write_recording};
pub use recording::{GroundTruth, MAX_POSITION_M, MAX_WALL_FORCE_N, Pose, Recording, Wrench, pose_from_matrix};
pub use rng::Rng;
pub use synth::{
    Anthropometry, GRAVITY_MPS2, SynthConfig, SynthError, SynthSubject, WINDOW_AFTER_S, WINDOW_BEFORE_S,
    synthesize_push, synthesize_study,
};
pub use table::{
    TABLE1_COLUMNS, Table1Row, paper_row, paper_table1, parse_table1, rel_diff_pct, table1_csv, table1_markdown,
};
pub use trials::{TRIAL_SHEET_COLUMNS, Trial, TrialSheet};
