//! Hostile input on stable Rust: seeded random and mutated bytes against every decoder an
//! untrusted party can reach (`pushoff-server fuzz`). Each target turns bytes into a parse; a
//! parse may refuse the bytes (that is its job), it must never panic, and it must answer within
//! a bound. Inputs that panicked or were slow are saved, and kept ones become regression tests
//! (`server/tests/fuzz_regressions.rs` runs every file of `server/tests/fuzz-regressions/`).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use pushoff_proto::{
    CampaignStatus, CampaignsFile, ErrorAnswer, JournalEntry, LeaseReply, LeaseRequest, Message, PushTrajectory,
    RobotFiles, RolloutOutcome, RunPlan, RunSummary, ServerStatus, SkillAnswer, SkillLibrary, TrialOutcome, keys,
    snapshot::StateSnapshot,
};

/// A parse of bytes (its result dropped: only a panic or the time counts).
pub type Parse = Box<dyn Fn(&[u8]) + Send + Sync>;

/// One decoder under attack: its name, the inputs mutations start from, and the parse.
pub struct Target {
    /// The target's name (`keys`, `messages`, `c3d`, `robot`, `mcap`).
    pub name: &'static str,
    /// Well-formed inputs to mutate.
    pub seeds: Vec<Vec<u8>>,
    /// Parses the input (the result is dropped: only a panic or the time counts).
    pub run: Parse,
}

impl std::fmt::Debug for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Target").field("name", &self.name).field("seeds", &self.seeds.len()).finish_non_exhaustive()
    }
}

/// The names of the targets, in the order they run.
pub const TARGETS: [&str; 5] = ["keys", "messages", "robot", "mcap", "c3d"];

/// Every key parser of the protocol on the input as text.
fn parse_keys(input: &[u8]) {
    let text = String::from_utf8_lossy(input);
    let p = keys::DEFAULT_PREFIX;
    let _ = keys::parse_skill_key(p, &text);
    let _ = keys::parse_trajectory_key(p, &text);
    let _ = keys::parse_outcome_key(p, &text);
    let _ = keys::parse_lease_key(p, &text);
    let _ = keys::parse_agent_key(p, &text);
    let _ = text.parse::<pushoff_proto::TrialId>();
    let _ = text.parse::<pushoff_proto::Condition>();
    let _ = text.parse::<pushoff_proto::CampaignId>();
}

/// Every message of the wire contract and of the state folder on the input.
fn parse_messages(input: &[u8]) {
    fn one<M: Message>(b: &[u8]) {
        if let Ok(m) = M::from_json(b) {
            // What decodes must encode and decode again.
            let _ = M::from_json(&m.to_json());
        }
    }
    one::<SkillAnswer>(input);
    one::<ErrorAnswer>(input);
    one::<LeaseRequest>(input);
    one::<LeaseReply>(input);
    one::<TrialOutcome>(input);
    one::<RolloutOutcome>(input);
    one::<RobotFiles>(input);
    one::<ServerStatus>(input);
    one::<RunSummary>(input);
    one::<RunPlan>(input);
    one::<CampaignStatus>(input);
    one::<CampaignsFile>(input);
    one::<SkillLibrary>(input);
    one::<StateSnapshot>(input);
    one::<PushTrajectory>(input);
    let _ = serde_json::from_slice::<JournalEntry>(input);
}

/// A robot TOML and URDF: the input is the TOML, a NUL byte, then the URDF.
fn parse_robot(input: &[u8]) {
    let at = input.iter().position(|b| *b == 0).unwrap_or(input.len());
    let toml = String::from_utf8_lossy(&input[..at]);
    let urdf = String::from_utf8_lossy(input.get(at + 1..).unwrap_or_default());
    if let Ok(robot) = pushoff_sim::Robot::from_texts(Path::new("fuzz/robot.toml"), &toml, &urdf) {
        let _ = robot.summary();
    }
}

fn robot_seed(name: &str) -> Vec<u8> {
    let (toml, urdf) = pushoff_sim::shipped::robot_files(name).unwrap_or_default();
    let mut v = toml.as_bytes().to_vec();
    v.push(0);
    v.extend_from_slice(urdf.as_bytes());
    v
}

/// The seeds of the `messages` target: one of each message kind, from the shipped library and
/// robots and a synthetic rollout (no file of the source tree is read).
fn message_seeds() -> Vec<Vec<u8>> {
    let mut seeds = Vec::new();
    let Ok(library) = pushoff_sim::shipped::library() else { return seeds };
    seeds.push(library.to_json());
    if let Some(skill) = library.skills.first() {
        let outcome = RolloutOutcome::failed("pushbot", skill.condition, 10.0, 0.001);
        seeds.push(outcome.to_json());
        let Ok(trial) = "pushbot/walking-0-45/run0/3/2".parse::<pushoff_proto::TrialId>() else { return seeds };
        let t = TrialOutcome {
            schema_version: pushoff_proto::TRIAL_SCHEMA_VERSION,
            trial,
            lease: (2 << 32) | 17,
            agent: "lab-pc".into(),
            secret: "0123456789abcdef0123456789abcdef".into(),
            outcome,
        };
        seeds.push(t.to_json());
        seeds.push(serde_json::to_vec(&JournalEntry::Outcome { outcome: Box::new(t) }).unwrap_or_default());
    }
    let request = LeaseRequest::new("lab-pc", vec!["pushbot".into()], 4);
    seeds.push(request.to_json());
    seeds.push(ErrorAnswer::new("pushoff/skill/x", "no such robot").to_json());
    if let Some((toml, urdf)) = pushoff_sim::shipped::robot_files("pushbot") {
        seeds.push(RobotFiles::new("pushbot", toml, urdf).to_json());
    }
    seeds
}

/// A synthetic recording as MCAP bytes (the seed of the `mcap` target).
fn mcap_seed() -> Vec<Vec<u8>> {
    let config = pushoff_skill::SynthConfig::default();
    let Some(subject) = config.subjects().into_iter().next() else { return Vec::new() };
    let condition = pushoff_proto::Condition::study_grid()[0];
    match pushoff_skill::synthesize_push(&config, &subject, 0, &condition, 1) {
        Ok((rec, truth)) => pushoff_skill::recording_to_mcap(&rec, Some(&truth)).into_iter().collect(),
        Err(_) => Vec::new(),
    }
}

/// The targets, with extra seeds from `corpus` (files `*.json`, `*.c3d`, `*.mcap`, `*.toml`,
/// `*.urdf`, `*.key` by extension, e.g. the lab's own C3D files); C3D inputs are written to a
/// file in `scratch` (the importer reads files).
pub fn targets(corpus: Option<&Path>, scratch: &Path) -> std::io::Result<Vec<Target>> {
    let mut extra: std::collections::BTreeMap<&str, Vec<Vec<u8>>> = Default::default();
    if let Some(dir) = corpus {
        for entry in std::fs::read_dir(dir)? {
            let path = entry?.path();
            let target = match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
                Some("json") => "messages",
                Some("c3d") => "c3d",
                Some("mcap") => "mcap",
                Some("toml" | "urdf") => "robot",
                Some("key") => "keys",
                _ => continue,
            };
            extra.entry(target).or_default().push(std::fs::read(&path)?);
        }
    }
    std::fs::create_dir_all(scratch)?;
    let c3d_file = scratch.join("input.c3d");
    let map_file = scratch.join("map.toml");
    std::fs::write(&map_file, include_str!("../../examples/label-maps/plug-in-gait.toml"))?;
    let key_seeds = [
        "pushoff/skill/ballbot/walking/0/45",
        "pushoff/skill/pushbot/1.6/30/60",
        "pushoff/trajectory/ballbot/jogging/45/90?rate_hz=500;frame=world",
        "pushoff/outcome/pushbot/walking-0-45/run0~3~2",
        "pushoff/lease/*",
        "pushoff/agent/lab-pc-4211",
        "pushbot/walking-0-45/copy-and-scale/0/0",
    ];
    let mut all = vec![
        Target {
            name: "keys",
            seeds: key_seeds.iter().map(|k| k.as_bytes().to_vec()).collect(),
            run: Box::new(parse_keys),
        },
        Target { name: "messages", seeds: message_seeds(), run: Box::new(parse_messages) },
        Target { name: "robot", seeds: ["pushbot", "ballbot"].map(robot_seed).to_vec(), run: Box::new(parse_robot) },
        Target {
            name: "mcap",
            seeds: mcap_seed(),
            run: Box::new(|b| {
                let _ = pushoff_skill::recording_from_mcap(Path::new("fuzz.mcap"), b).map(|(r, _)| r.validate());
            }),
        },
        Target {
            name: "c3d",
            seeds: Vec::new(),
            run: Box::new(move |b| {
                if std::fs::write(&c3d_file, b).is_ok() {
                    let info = pushoff_skill::inspect_c3d(&c3d_file);
                    if let Ok(info) = &info {
                        let _ = pushoff_skill::draft_label_map(info, "fuzz.c3d");
                    }
                    if let Ok(map) = pushoff_skill::LabelMap::load(&map_file) {
                        if let Ok(info) = &info {
                            let _ = pushoff_skill::fit_label_map(info, &map);
                        }
                        let _ = pushoff_skill::import_c3d(&c3d_file, &map, &map_file);
                    }
                }
            }),
        },
    ];
    for t in &mut all {
        t.seeds.extend(extra.remove(t.name).unwrap_or_default());
    }
    Ok(all)
}

/// The generator of the mutations (splitmix64).
#[derive(Debug, Clone)]
struct Gen(u64);

impl Gen {
    fn next(&mut self) -> u64 {
        pushoff_proto::splitmix64(&mut self.0)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 { 0 } else { (self.next() % n as u64) as usize }
    }
}

/// Tokens worth putting anywhere: numbers JSON and Rust read differently or not at all, huge
/// counts, empty and nested structures, control bytes, key separators.
const INTERESTING: [&str; 20] = [
    "NaN",
    "-Infinity",
    "1e309",
    "-0",
    "18446744073709551616",
    "4294967296",
    "-1",
    "0.0",
    "null",
    "[]",
    "{}",
    "\"\"",
    "[[[[[[[[",
    "\u{0}",
    "\u{ffff}",
    "/",
    "**",
    "~",
    "..",
    "999999999999",
];

/// One mutation of `input` (`others`: the corpus, for splices).
fn mutate(g: &mut Gen, input: &[u8], others: &[Vec<u8>]) -> Vec<u8> {
    let mut v = input.to_vec();
    // JSON-aware half the time: a leaf replaced, a key dropped, an element repeated.
    if g.below(2) == 0
        && let Ok(mut value) = serde_json::from_slice::<serde_json::Value>(&v)
    {
        mutate_json(g, &mut value, 0);
        return serde_json::to_vec(&value).unwrap_or(v);
    }
    for _ in 0..=g.below(8) {
        let len = v.len();
        match g.below(8) {
            0 if len > 0 => {
                let i = g.below(len);
                v[i] ^= 1 << g.below(8);
            }
            1 if len > 0 => {
                let i = g.below(len);
                v[i] = g.next() as u8;
            }
            2 => {
                let at = g.below(len + 1);
                let token = INTERESTING[g.below(INTERESTING.len())].as_bytes();
                v.splice(at..at, token.iter().copied());
            }
            3 if len > 0 => {
                let a = g.below(len);
                let b = (a + g.below(64)).min(len);
                v.drain(a..b);
            }
            4 if len > 0 => {
                let a = g.below(len);
                let b = (a + g.below(256)).min(len);
                let piece = v[a..b].to_vec();
                let at = g.below(v.len() + 1);
                v.splice(at..at, piece);
            }
            5 => v.truncate(g.below(len + 1)),
            6 if !others.is_empty() => {
                let o = &others[g.below(others.len())];
                let cut = g.below(o.len() + 1);
                let at = g.below(len + 1);
                v.truncate(at);
                v.extend_from_slice(&o[cut..]);
            }
            _ => {
                let n = g.below(16);
                let at = g.below(len + 1);
                let bytes: Vec<u8> = (0..n).map(|_| g.next() as u8).collect();
                v.splice(at..at, bytes);
            }
        }
    }
    v
}

fn mutate_json(g: &mut Gen, value: &mut serde_json::Value, depth: usize) {
    use serde_json::Value;
    match value {
        Value::Object(m) if !m.is_empty() && depth < 8 => {
            let keys: Vec<String> = m.keys().cloned().collect();
            let k = &keys[g.below(keys.len())];
            match g.below(4) {
                0 => {
                    m.remove(k);
                }
                _ => {
                    if let Some(v) = m.get_mut(k) {
                        mutate_json(g, v, depth + 1);
                    }
                }
            }
        }
        Value::Array(a) if !a.is_empty() && depth < 8 => {
            let i = g.below(a.len());
            match g.below(4) {
                0 => {
                    let copy = a[i].clone();
                    for _ in 0..g.below(1000) {
                        a.push(copy.clone());
                    }
                }
                1 => {
                    a.remove(i);
                }
                _ => mutate_json(g, &mut a[i], depth + 1),
            }
        }
        _ => {
            *value = match g.below(7) {
                0 => Value::from(-1),
                1 => Value::from(u64::MAX),
                2 => Value::from(f64::MAX),
                3 => Value::from(1e-300),
                4 => Value::from("x".repeat(g.below(5000))),
                5 => Value::Null,
                _ => Value::from(-0.0),
            };
        }
    }
}

/// What fuzzing one target did.
#[derive(Debug, Clone, PartialEq)]
pub struct FuzzRow {
    /// The target.
    pub target: &'static str,
    /// Inputs tried.
    pub executions: u64,
    /// Inputs per second.
    pub per_s: f64,
    /// Inputs that panicked.
    pub panics: u64,
    /// Inputs slower than the bound.
    pub slow: u64,
    /// The slowest input, ms.
    pub slowest_ms: f64,
    /// Files the panicking and slow inputs were saved to.
    pub saved: Vec<PathBuf>,
    /// The first panic's message.
    pub first_panic: Option<String>,
}

/// Runs `target` on `input`: the time it took, or the panic's message.
pub fn run_one(target: &Target, input: &[u8]) -> Result<Duration, String> {
    let start = Instant::now();
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (target.run)(input))) {
        Ok(()) => Ok(start.elapsed()),
        Err(p) => Err(p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_owned()))
            .unwrap_or_else(|| "a panic".into())),
    }
}

fn save(out: &Path, target: &str, kind: &str, input: &[u8]) -> std::io::Result<PathBuf> {
    let digest = ring::digest::digest(&ring::digest::SHA256, input);
    let hex: String = digest.as_ref()[..8].iter().map(|b| format!("{b:02x}")).collect();
    std::fs::create_dir_all(out)?;
    let path = out.join(format!("{target}-{kind}-{hex}.bin"));
    std::fs::write(&path, input)?;
    Ok(path)
}

/// Fuzzes `target` for `time` from `seed`: mutated seeds, and a tenth of pure random bytes.
/// Inputs that panic or take longer than `slow` are saved into `out`; the input being parsed is
/// kept in `out/{target}-current.bin` until the run ends, so that one that aborted the process
/// is saved (as `{target}-abort-{hash}.bin`) by the next run.
pub fn fuzz(target: &Target, time: Duration, seed: u64, slow: Duration, out: &Path) -> std::io::Result<FuzzRow> {
    // One stream per target: the seed and the target's name.
    let mut state = seed;
    for b in target.name.bytes() {
        state = pushoff_proto::splitmix64(&mut state) ^ u64::from(b);
    }
    let mut g = Gen(state);
    let quiet = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut row = FuzzRow {
        target: target.name,
        executions: 0,
        per_s: 0.0,
        panics: 0,
        slow: 0,
        slowest_ms: 0.0,
        saved: Vec::new(),
        first_panic: None,
    };
    std::fs::create_dir_all(out)?;
    let current = out.join(format!("{}-current.bin", target.name));
    if let Ok(killer) = std::fs::read(&current) {
        row.panics += 1;
        row.first_panic = Some("an earlier run aborted on this input (e.g. an allocation the system refused)".into());
        row.saved.push(save(out, target.name, "abort", &killer)?);
    }
    let start = Instant::now();
    let mut pool: Vec<Vec<u8>> = target.seeds.clone();
    while start.elapsed() < time {
        let input = if pool.is_empty() || g.below(10) == 0 {
            (0..g.below(4096)).map(|_| g.next() as u8).collect()
        } else {
            let base = pool[g.below(pool.len())].clone();
            mutate(&mut g, &base, &pool)
        };
        row.executions += 1;
        // An input that aborts the process (an allocation the system refuses is not a panic
        // and cannot be caught) is left behind in this file; the next run saves it as an abort.
        std::fs::write(&current, &input)?;
        match run_one(target, &input) {
            Ok(took) => {
                row.slowest_ms = row.slowest_ms.max(took.as_secs_f64() * 1e3);
                if took > slow {
                    row.slow += 1;
                    row.saved.push(save(out, target.name, "slow", &input)?);
                }
            }
            Err(message) => {
                row.first_panic.get_or_insert(message);
                row.panics += 1;
                row.saved.push(save(out, target.name, "panic", &input)?);
            }
        }
        // Keep some mutants as bases (bounded), so mutations compound.
        if pool.len() < 256 && g.below(64) == 0 {
            pool.push(input);
        }
    }
    std::panic::set_hook(quiet);
    std::fs::remove_file(&current)?;
    row.per_s = row.executions as f64 / start.elapsed().as_secs_f64();
    Ok(row)
}
