//! Errors of the human-side library. Each names the file, recording, frame or label at fault.

use std::path::PathBuf;

use pushoff_proto::Num;

/// A recording that cannot be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordingError {
    /// A field out of range or inconsistent.
    #[error("recording {recording}: {what}")]
    Invalid {
        /// Recording name.
        recording: String,
        /// What is wrong.
        what: String,
    },
    /// A required joint is not among the recording's joints.
    #[error("recording {recording}: joint {joint} is missing")]
    MissingJoint {
        /// Recording name.
        recording: String,
        /// The joint's name.
        joint: String,
    },
    /// NaN or infinity in the data.
    #[error("recording {recording}: NaN or infinite value in {what}")]
    NonFinite {
        /// Recording name.
        recording: String,
        /// Where.
        what: String,
    },
    /// A value beyond its physical range.
    #[error("recording {recording}: {what} = {} is beyond +-{}", Num(*value), Num(*max_abs))]
    OutOfRange {
        /// Recording name.
        recording: String,
        /// Where.
        what: String,
        /// The value.
        value: f64,
        /// The largest magnitude accepted.
        max_abs: f64,
    },
    /// The analysis settings cannot work.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The analysis found no hand-wall contact.
    #[error("recording {recording}: no hand-wall contact (normal force never exceeds {threshold_n} N)")]
    NoContact {
        /// Recording name.
        recording: String,
        /// The on-threshold.
        threshold_n: f64,
    },
    /// The recording is too short around the contact for the analysis windows.
    #[error("recording {recording}: {what}")]
    TooShort {
        /// Recording name.
        recording: String,
        /// Which window does not fit.
        what: String,
    },
}

/// A file that cannot be read or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FileError {
    /// Operating-system I/O failure.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// An MCAP file that is truncated or malformed.
    #[error("{path}: not a readable MCAP recording: {why}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What the reader found.
        why: String,
    },
    /// A C3D file that is truncated or malformed.
    #[error("{path}: not a readable C3D file: {why}")]
    C3d {
        /// The file.
        path: PathBuf,
        /// What the reader found.
        why: String,
    },
    /// A C3D file without the parameter or label a label map needs.
    #[error("{path}: {what}")]
    C3dContent {
        /// The file.
        path: PathBuf,
        /// The parameter or label and what is wrong with it.
        what: String,
    },
    /// A C3D file without labels its label map names (every one listed).
    #[error("{path}: {what}")]
    MissingLabels {
        /// The file.
        path: PathBuf,
        /// The labels missing, joint by joint.
        what: String,
    },
    /// A label map that does not parse or is inconsistent.
    #[error("{path}: bad label map: {why}")]
    LabelMap {
        /// The map file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// A trial sheet (CSV) with a missing column or a bad field.
    #[error("{path}:{line}: bad trial sheet: {why}")]
    TrialSheet {
        /// The sheet.
        path: PathBuf,
        /// The line (1-based).
        line: usize,
        /// What is wrong.
        why: String,
    },
    /// The recording inside a file is invalid.
    #[error("{path}: {cause}")]
    Recording {
        /// The file.
        path: PathBuf,
        /// The cause.
        cause: RecordingError,
    },
    /// JSON that does not decode.
    #[error("{path}: {why}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The decoder's message.
        why: String,
    },
    /// A plot that could not be drawn.
    #[error("{path}: plot failed: {why}")]
    Plot {
        /// The SVG file.
        path: PathBuf,
        /// The backend's message.
        why: String,
    },
}

impl FileError {
    /// An I/O error at `path`.
    pub fn io(path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        FileError::Io { path: path.into(), cause }
    }
}

/// Analysis settings that cannot work.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("analysis setting {field} = {}: {why}", Num(*value))]
pub struct SettingsError {
    /// The setting.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must be.
    pub why: &'static str,
}
