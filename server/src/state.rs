//! A server's state folder (`--state DIR`): what a server killed with `kill -9` needs to resume
//! where it stood, losing no accepted outcome.
//!
//! - `run.json`: the run ([`RunPlan`]); `skills.json`: the skill library served;
//!   `robots/NAME.toml` and `robots/NAME.urdf`: each robot's files as loaded; `starts`: how many
//!   times a server started on the folder; `lease.key`: the key of the lease secrets (64 hex
//!   digits, readable by its owner only), so that a restarted server knows its earlier leases.
//! - `journal.jsonl`: one [`JournalEntry`] per line, appended and synced before it takes effect
//!   (an accepted outcome, an early close). A line torn by a kill is cut off on the next start.
//! - `snapshot.json`: every campaign's state and the counters, with the number of journal entries
//!   it includes, written every few seconds by an atomic rename (write a temporary file, sync,
//!   rename, sync the folder). A restart loads it and replays the journal entries after it.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use pushoff_proto::{JournalEntry, Message, RunPlan, SkillLibrary};

use pushoff_proto::snapshot::StateSnapshot;

use crate::broker::Journal;

/// A state folder that cannot be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StateError {
    /// A file of the folder that cannot be read or written.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// A file of the folder that does not decode.
    #[error("{path}: {why}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
}

/// The state folder.
#[derive(Debug, Clone)]
pub struct StateDir {
    root: PathBuf,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> StateError + '_ {
    move |cause| StateError::Io { path: path.to_owned(), cause }
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, synced, renamed over it, the
/// folder synced.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StateError> {
    write_atomic_as(path, bytes, false)
}

/// [`write_atomic`] of a file readable by its owner only (mode 0600 on Unix): keys, passwords.
pub fn write_private(path: &Path, bytes: &[u8]) -> Result<(), StateError> {
    write_atomic_as(path, bytes, true)
}

fn write_atomic_as(path: &Path, bytes: &[u8], private: bool) -> Result<(), StateError> {
    let tmp = path.with_extension("tmp");
    {
        let mut options = std::fs::OpenOptions::new();
        options.write(true).create(true).truncate(true);
        #[cfg(unix)]
        if private {
            std::os::unix::fs::OpenOptionsExt::mode(&mut options, 0o600);
        }
        #[cfg(not(unix))]
        let _ = private;
        let mut f = options.open(&tmp).map_err(io(&tmp))?;
        f.write_all(bytes).map_err(io(&tmp))?;
        f.sync_all().map_err(io(&tmp))?;
    }
    std::fs::rename(&tmp, path).map_err(io(path))?;
    if let Some(dir) = path.parent() {
        std::fs::File::open(dir).and_then(|d| d.sync_all()).map_err(io(dir))?;
    }
    Ok(())
}

impl StateDir {
    /// The folder at `root` (created if missing).
    pub fn open(root: &Path) -> Result<StateDir, StateError> {
        std::fs::create_dir_all(root.join("robots")).map_err(io(root))?;
        Ok(StateDir { root: root.to_owned() })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.root
    }

    fn file(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }

    fn read_message<M: Message>(&self, name: &str) -> Result<Option<M>, StateError> {
        let path = self.file(name);
        match std::fs::read(&path) {
            Ok(bytes) => M::from_json(&bytes)
                .map(Some)
                .map_err(|e| StateError::Corrupt { path: path.clone(), why: e.to_string() }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(cause) => Err(StateError::Io { path, cause }),
        }
    }

    /// The run of the folder, if a server started on it before.
    pub fn plan(&self) -> Result<Option<RunPlan>, StateError> {
        self.read_message("run.json")
    }

    /// Writes the run, the library and the robots' files of a new run.
    pub fn init(
        &self,
        plan: &RunPlan,
        library: &SkillLibrary,
        robots: &[(String, String, String)],
    ) -> Result<(), StateError> {
        for (name, toml, urdf) in robots {
            write_atomic(&self.root.join("robots").join(format!("{name}.toml")), toml.as_bytes())?;
            write_atomic(&self.root.join("robots").join(format!("{name}.urdf")), urdf.as_bytes())?;
        }
        write_atomic(&self.file("skills.json"), library.to_json_pretty().as_bytes())?;
        // run.json last: a folder with run.json is complete.
        write_atomic(&self.file("run.json"), plan.to_json_pretty().as_bytes())
    }

    /// The library of the run.
    pub fn library(&self) -> Result<SkillLibrary, StateError> {
        let path = self.file("skills.json");
        self.read_message("skills.json")?
            .ok_or(StateError::Io { path, cause: std::io::Error::from(std::io::ErrorKind::NotFound) })
    }

    /// The TOML and URDF texts of robot `name`.
    pub fn robot(&self, name: &str) -> Result<(String, String), StateError> {
        let read = |ext: &str| {
            let path = self.root.join("robots").join(format!("{name}.{ext}"));
            std::fs::read_to_string(&path).map_err(|cause| StateError::Io { path, cause })
        };
        Ok((read("toml")?, read("urdf")?))
    }

    /// Counts this start of a server on the folder; returns its number (1 for the first).
    pub fn next_start(&self) -> Result<u64, StateError> {
        let path = self.file("starts");
        let n = match std::fs::read_to_string(&path) {
            Ok(t) => {
                t.trim().parse::<u64>().map_err(|e| StateError::Corrupt { path: path.clone(), why: e.to_string() })?
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => 0,
            Err(cause) => return Err(StateError::Io { path, cause }),
        };
        write_atomic(&path, format!("{}\n", n + 1).as_bytes())?;
        Ok(n + 1)
    }

    /// The key the server makes lease secrets with: the folder's `lease.key`, made (random,
    /// mode 0600) on the first start.
    pub fn lease_key(&self) -> Result<pushoff_proto::secret::LeaseKey, StateError> {
        use pushoff_proto::secret::LeaseKey;
        let path = self.file("lease.key");
        match std::fs::read_to_string(&path) {
            Ok(t) => LeaseKey::from_hex(&t).map_err(|e| StateError::Corrupt { path, why: e.to_string() }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let key =
                    LeaseKey::random().map_err(|e| StateError::Corrupt { path: path.clone(), why: e.to_string() })?;
                write_private(&path, format!("{}\n", key.to_hex()).as_bytes())?;
                Ok(key)
            }
            Err(cause) => Err(StateError::Io { path, cause }),
        }
    }

    /// The snapshot, if one was written (checked; one of before the snapshot's version, which
    /// has no `schema_version`, is read as version 1).
    pub fn snapshot(&self) -> Result<Option<StateSnapshot>, StateError> {
        let path = self.file("snapshot.json");
        let corrupt = |why: String| StateError::Corrupt { path: path.clone(), why };
        match std::fs::read(&path) {
            Ok(bytes) => {
                let mut value: serde_json::Value =
                    serde_json::from_slice(&bytes).map_err(|e| corrupt(e.to_string()))?;
                // Only an unversioned snapshot is written again with its version; a versioned one
                // is decoded as it is.
                let bytes = match value.as_object_mut() {
                    Some(object) if !object.contains_key("schema_version") => {
                        object.insert("schema_version".to_owned(), serde_json::Value::from(1));
                        serde_json::to_vec(&value).map_err(|e| corrupt(e.to_string()))?
                    }
                    _ => bytes,
                };
                StateSnapshot::from_json(&bytes).map(Some).map_err(|e| corrupt(e.to_string()))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(cause) => Err(StateError::Io { path, cause }),
        }
    }

    /// Writes a snapshot atomically.
    pub fn save_snapshot(&self, snapshot: &StateSnapshot) -> Result<(), StateError> {
        write_atomic(&self.file("snapshot.json"), &snapshot.to_json())
    }

    /// Every complete entry of the journal, in order. A last line torn by a kill (no newline,
    /// or not an entry) is cut off the file.
    pub fn journal_entries(&self) -> Result<Vec<JournalEntry>, StateError> {
        let path = self.file("journal.jsonl");
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(cause) => return Err(StateError::Io { path, cause }),
        };
        let (entries, good) = parse_journal(&bytes).map_err(|why| StateError::Corrupt { path: path.clone(), why })?;
        if good < bytes.len() {
            tracing::warn!(file = %path.display(), "cut a torn last journal line ({} bytes)", bytes.len() - good);
            let f = std::fs::OpenOptions::new().write(true).open(&path).map_err(io(&path))?;
            f.set_len(good as u64).map_err(io(&path))?;
            f.sync_all().map_err(io(&path))?;
        }
        Ok(entries)
    }

    /// The journal, for appending.
    pub fn journal(&self) -> Result<FileJournal, StateError> {
        let path = self.file("journal.jsonl");
        let file = std::fs::OpenOptions::new().create(true).append(true).open(&path).map_err(io(&path))?;
        Ok(FileJournal { file, path })
    }
}

/// The complete entries of a journal's bytes, in order, and how many bytes they take; a torn
/// last line (no newline, or not an entry) ends them. A line before the last that is not an
/// entry is an error naming it.
fn parse_journal(bytes: &[u8]) -> Result<(Vec<JournalEntry>, usize), String> {
    let mut entries = Vec::new();
    let mut good = 0;
    for line in bytes.split_inclusive(|b| *b == b'\n') {
        let complete = line.ends_with(b"\n");
        match serde_json::from_slice::<JournalEntry>(line.strip_suffix(b"\n").unwrap_or(line)) {
            Ok(e) if complete => {
                entries.push(e);
                good += line.len();
            }
            _ if good + line.len() == bytes.len() => break,
            Err(e) => return Err(format!("entry {} is not a journal entry: {e}", entries.len() + 1)),
            Ok(_) => break,
        }
    }
    Ok((entries, good))
}

/// The journal file: each entry one line of JSON, written and synced (`fdatasync`) before
/// [`Journal::append`] returns.
#[derive(Debug)]
pub struct FileJournal {
    file: std::fs::File,
    path: PathBuf,
}

impl Journal for FileJournal {
    fn append(&mut self, entry: &JournalEntry) -> std::io::Result<()> {
        let mut line = serde_json::to_vec(entry).map_err(std::io::Error::other)?;
        line.push(b'\n');
        self.file.write_all(&line)?;
        self.file.sync_data()
    }

    fn reads_back(&self) -> bool {
        true
    }

    fn read_back(&self) -> std::io::Result<Vec<JournalEntry>> {
        let bytes = std::fs::read(&self.path)?;
        parse_journal(&bytes).map(|(entries, _)| entries).map_err(|why| {
            std::io::Error::new(std::io::ErrorKind::InvalidData, format!("{}: {why}", self.path.display()))
        })
    }
}
