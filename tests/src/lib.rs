//! `pushoff-tests`: integration tests across crates, over the network and with real processes.
//!
//! - `tests/pipeline.rs`: a library written by the human side is read back by the wire contract.
//! - `tests/skill_queries.rs`: a skill server and a client on separate Zenoh sessions, talking
//!   over TCP on loopback: answers on and off the grid, refusals of bad queries, the server
//!   serving on after them, and online refinement published.
//! - `tests/config.rs`: the shipped Zenoh configurations parse into the values they promise.
//! - `tests/standalone.rs`: the built binaries run from a temporary folder with the checkout
//!   hidden (`unshare -m`).
//! - `tests/distributed.rs`: `pushoff-server run` and `pushoff-agent run` processes, `kill -9`,
//!   `SIGSTOP`, refused outcomes, access control.
//! - `tests/trajectory.rs`: a rollout's commands during the push equal the served trajectory.
//! - `tests/live_view.rs`: a Python WebSocket client watches `--foxglove` live views of a run.
//! - `tests/robot_schema.rs`: the robot TOML's JSON Schema, checked by Python's `jsonschema`
//!   against what the robot loader takes and refuses.
//! - `tests/python_clients.rs`: the Python examples (`examples/*.py`) with the Python Zenoh
//!   binding against the built server: the client's answers and refusals, a run done by the
//!   Python agent alone.
//!
//! Helpers shared by the tests live here: a [`TestServer`] on a free loopback port, the built
//! [`binary`] of a workspace program, [`run_without_checkout`].
#![deny(missing_docs)]

use std::sync::{Arc, RwLock};
use std::time::{Duration, Instant};

use pushoff_client::{ClientError, SkillClient};
use pushoff_proto::net::{CommonArgs, free_local_port};
use pushoff_proto::{SkillAnswer, SkillLibrary};
use pushoff_server::{SkillService, SkillStore, serve_skills};
use pushoff_sim::{Robot, shipped};

/// The shipped skill library.
pub fn shipped_library() -> SkillLibrary {
    shipped::library().unwrap_or_else(|e| panic!("shipped library: {e}"))
}

/// A shipped robot.
pub fn shipped_robot(name: &str) -> Robot {
    shipped::robot(name).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A skill server on its own router session, listening on a free loopback port.
#[derive(Debug)]
pub struct TestServer {
    /// The endpoint it listens on.
    pub endpoint: String,
    /// The running service.
    pub service: SkillService,
    /// Its session (kept open).
    pub session: zenoh::Session,
}

impl TestServer {
    /// Starts one with the shipped library and robots.
    pub fn start(prefix: &str) -> TestServer {
        let port = free_local_port().unwrap_or_else(|e| panic!("no free port: {e}"));
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let args = CommonArgs {
            listen: vec![endpoint.clone()],
            mode: Some("router".into()),
            prefix: prefix.into(),
            ..CommonArgs::default()
        };
        let session = args.open().unwrap_or_else(|e| panic!("server session: {e}"));
        let robots: Vec<_> = ["pushbot", "ballbot"].iter().map(|n| shipped_robot(n).summary()).collect();
        let store = Arc::new(RwLock::new(SkillStore::new(shipped_library(), &robots)));
        let limit = Arc::new(pushoff_server::limits::Limiter::new(pushoff_proto::DEFAULT_MAX_QUERIES_PER_S));
        let service = serve_skills(&session, store, prefix, limit).unwrap_or_else(|e| panic!("serve: {e}"));
        TestServer { endpoint, service, session }
    }

    /// A client of this server on its own session.
    pub fn client(&self, prefix: &str) -> SkillClient {
        let args = CommonArgs {
            connect: vec![self.endpoint.clone()],
            mode: Some("client".into()),
            prefix: prefix.into(),
            ..CommonArgs::default()
        };
        SkillClient::connect(&args, Duration::from_secs(2)).unwrap_or_else(|e| panic!("client: {e}"))
    }
}

/// Asks until the server's queryable is reachable (declarations take a moment to propagate), at
/// most `within`; the last result otherwise.
pub fn first_answer(
    within: Duration,
    mut ask: impl FnMut() -> Result<SkillAnswer, ClientError>,
) -> Result<SkillAnswer, ClientError> {
    let start = Instant::now();
    loop {
        match ask() {
            Err(ClientError::NoAnswer { .. }) if start.elapsed() < within => {
                std::thread::sleep(Duration::from_millis(50));
            }
            other => return other,
        }
    }
}

/// The Python Zenoh binding the Python tests need: the protocol version of the workspace's zenoh.
pub const ZENOH_PY: &str = "1.10";

/// The Python interpreter of the Python tests, checked to import zenoh of [`ZENOH_PY`],
/// `websockets` (the live view's WebSocket client) and `jsonschema` (an independent check of
/// the robot TOML's schema): `$PUSHOFF_PYTHON`, else
/// `target/python/bin/python3` (the virtual environment `scripts/check.sh` makes), else
/// `python3`. Without them the calling test fails, saying how to get them.
pub fn python() -> std::path::PathBuf {
    let venv = workspace_root().join("target/python/bin/python3");
    let python = match std::env::var_os("PUSHOFF_PYTHON") {
        Some(p) => std::path::PathBuf::from(p),
        None if venv.exists() => venv,
        None => std::path::PathBuf::from("python3"),
    };
    let probe = std::process::Command::new(&python)
        .args([
            "-c",
            "import zenoh, websockets, jsonschema, importlib.metadata as m; print(m.version('eclipse-zenoh'))",
        ])
        .output()
        .unwrap_or_else(|e| {
            panic!("{}: cannot run it ({e}); set PUSHOFF_PYTHON or run scripts/check.sh", python.display())
        });
    let version = String::from_utf8_lossy(&probe.stdout).trim().to_owned();
    assert!(
        probe.status.success() && version.starts_with(ZENOH_PY),
        "{} has no eclipse-zenoh {ZENOH_PY}, websockets and jsonschema (found {:?}: {}); `scripts/check.sh` makes target/python with \
         `python3 -m venv target/python && target/python/bin/pip install eclipse-zenoh==1.10.2 websockets==15.0.1 jsonschema==4.26.0` (the versions `scripts/check.sh` pins)",
        python.display(),
        version,
        String::from_utf8_lossy(&probe.stderr).trim()
    );
    python
}

/// The newest modification time of the sources the binaries are built from.
fn newest_source() -> Option<std::time::SystemTime> {
    let root = workspace_root();
    let mut newest = None;
    let mut stack: Vec<std::path::PathBuf> =
        ["proto", "skill", "sim-agents", "server", "client"].iter().map(|c| root.join(c)).collect();
    stack.push(root.join("Cargo.toml"));
    stack.push(root.join("Cargo.lock"));
    while let Some(p) = stack.pop() {
        let Ok(meta) = std::fs::metadata(&p) else { continue };
        if meta.is_dir() {
            let skip = p.file_name().is_some_and(|n| n == "tests" || n == "benches" || n == "target");
            if !skip && let Ok(entries) = std::fs::read_dir(&p) {
                stack.extend(entries.filter_map(Result::ok).map(|e| e.path()));
            }
        } else if let Ok(m) = meta.modified() {
            newest = newest.max(Some(m));
        }
    }
    newest
}

/// The path of a workspace binary (`pushoff`, `pushoff-agent`, `pushoff-server`) of the profile
/// these tests were built with. `cargo test --workspace` (what `scripts/check.sh` and CI run)
/// builds every binary before any test runs; a binary that is missing or older than a source of
/// the workspace (e.g. under `cargo test -p pushoff-tests` after an edit) is built here first,
/// so a test never runs a stale binary.
pub fn binary(name: &str) -> std::path::PathBuf {
    static BUILD: std::sync::Mutex<()> = std::sync::Mutex::new(());
    // This test executable lives in target/<profile>/deps/.
    let exe = std::env::current_exe().unwrap_or_else(|e| panic!("no current exe: {e}"));
    let profile_dir = exe.parent().and_then(std::path::Path::parent).unwrap_or_else(|| panic!("{}", exe.display()));
    let path = profile_dir.join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    let _guard = BUILD.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let built = std::fs::metadata(&path).and_then(|m| m.modified()).ok();
    let stale = match (built, newest_source()) {
        (Some(b), Some(s)) => b < s,
        (None, _) => true,
        (Some(_), None) => false,
    };
    if stale {
        let release = profile_dir.file_name().is_some_and(|n| n == "release");
        let mut cargo = std::process::Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
        cargo.args(["build", "--quiet", "--workspace", "--bins"]);
        if release {
            cargo.arg("--release");
        }
        let status = cargo.status().unwrap_or_else(|e| panic!("cannot run cargo to build {name}: {e}"));
        assert!(status.success(), "building the binaries failed");
    }
    assert!(path.exists(), "{} was not built", path.display());
    path
}

/// The workspace's root folder (the checkout).
pub fn workspace_root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").canonicalize().unwrap_or_else(|e| panic!("{e}"))
}

/// The command that runs `binary` copied into a fresh temporary folder, from that folder, with
/// the checkout hidden (an empty tmpfs mounted over it in a private mount namespace, `unshare
/// -m`), so that nothing can be found through the source tree's path: what a machine with only
/// the binary sees. The folder is returned with it (kept alive for files the run writes).
fn without_checkout(binary: &std::path::Path, args: &[&str]) -> (std::process::Command, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let name = binary.file_name().unwrap_or_else(|| panic!("{}", binary.display()));
    let copy = dir.path().join(name);
    std::fs::copy(binary, &copy).unwrap_or_else(|e| panic!("copying {}: {e}", binary.display()));
    let root = workspace_root();
    assert!(!dir.path().starts_with(&root), "the temporary folder must lie outside the checkout");
    let script = r#"mount -t tmpfs none "$1" && test ! -e "$1/Cargo.toml" && shift && exec "$@""#;
    let mut cmd = std::process::Command::new("unshare");
    cmd.args(["-m", "sh", "-c", script, "sh"])
        .arg(&root)
        .arg(&copy)
        .args(args)
        .current_dir(dir.path())
        .env_clear()
        .env("PATH", "/usr/bin:/bin");
    (cmd, dir)
}

/// Runs `binary` without the checkout (see [`spawn_without_checkout`]) to its end.
pub fn run_without_checkout(binary: &std::path::Path, args: &[&str]) -> (std::process::Output, tempfile::TempDir) {
    let (mut cmd, dir) = without_checkout(binary, args);
    let out = cmd.output().unwrap_or_else(|e| panic!("unshare (util-linux) is needed to hide the checkout: {e}"));
    (out, dir)
}

/// Starts `binary` copied into a temporary folder, from there, with the checkout hidden, its
/// stdout and stderr piped.
pub fn spawn_without_checkout(binary: &std::path::Path, args: &[&str]) -> (std::process::Child, tempfile::TempDir) {
    let (mut cmd, dir) = without_checkout(binary, args);
    let child = cmd
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("unshare (util-linux) is needed to hide the checkout: {e}"));
    (child, dir)
}

/// A child process of a built binary, its stdout and stderr in a log file; killed (`kill -9`)
/// when dropped, so a failing test leaves nothing running.
#[derive(Debug)]
pub struct Proc {
    child: std::process::Child,
    /// What it is, for messages.
    pub name: String,
    /// Its log (stdout and stderr).
    pub log: std::path::PathBuf,
}

impl Proc {
    /// Starts `binary` with `args` from `dir`, logging to `dir/NAME.log` at the filter
    /// `PUSHOFF_TEST_LOG` (a `RUST_LOG` value; default `warn,pushoff_server=info,zenoh=error`).
    pub fn spawn(binary: &std::path::Path, args: &[&str], dir: &std::path::Path, name: &str) -> Proc {
        let log = dir.join(format!("{name}.log"));
        let file = std::fs::File::create(&log).unwrap_or_else(|e| panic!("{}: {e}", log.display()));
        let err = file.try_clone().unwrap_or_else(|e| panic!("{e}"));
        let child = std::process::Command::new(binary)
            .args(args)
            .current_dir(dir)
            .env(
                "RUST_LOG",
                std::env::var("PUSHOFF_TEST_LOG").unwrap_or_else(|_| "warn,pushoff_server=info,zenoh=error".into()),
            )
            .stdout(file)
            .stderr(err)
            .spawn()
            .unwrap_or_else(|e| panic!("starting {}: {e}", binary.display()));
        Proc { child, name: name.to_owned(), log }
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Its log so far.
    pub fn output(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Sends a signal (`STOP`, `CONT`, `TERM`, `KILL`) with `kill(1)`.
    pub fn signal(&self, sig: &str) {
        let ok = std::process::Command::new("kill")
            .arg(format!("-{sig}"))
            .arg(self.pid().to_string())
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "kill -{sig} {} failed", self.pid());
    }

    /// `kill -9` and reap.
    pub fn kill9(&mut self) {
        let _ignored = self.child.kill();
        let _reaped = self.child.wait();
    }

    /// Waits for it to exit, at most `within`; its exit status.
    pub fn wait_exit(&mut self, within: Duration) -> std::process::ExitStatus {
        let start = Instant::now();
        loop {
            if let Ok(Some(status)) = self.child.try_wait() {
                return status;
            }
            assert!(start.elapsed() < within, "{} did not exit within {within:?}:\n{}", self.name, self.output());
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// True while it runs.
    pub fn running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if self.running() {
            self.kill9();
        }
    }
}

/// A Zenoh client session of a test, to ask a server what it holds.
#[derive(Debug)]
pub struct Probe {
    /// The session.
    pub session: zenoh::Session,
    /// The key prefix.
    pub prefix: String,
}

impl Probe {
    /// A client of the server at `endpoint`.
    pub fn connect(endpoint: &str, prefix: &str) -> Probe {
        Probe::connect_with(endpoint, prefix, None)
    }

    /// A client of the server at `endpoint` with a Zenoh configuration file read first (for
    /// example credentials).
    pub fn connect_with(endpoint: &str, prefix: &str, config: Option<&std::path::Path>) -> Probe {
        let args = CommonArgs {
            config: config.map(std::path::Path::to_path_buf),
            connect: vec![endpoint.to_owned()],
            mode: Some("client".into()),
            prefix: prefix.into(),
            ..CommonArgs::default()
        };
        let session = args.open_waiting().unwrap_or_else(|e| panic!("probe session: {e}"));
        Probe { session, prefix: prefix.to_owned() }
    }

    /// The server's status, if it answers within a second.
    pub fn status(&self) -> Option<pushoff_proto::ServerStatus> {
        use pushoff_proto::Message as _;
        use zenoh::Wait;
        let key = pushoff_proto::keys::status_key(&self.prefix);
        let replies = self.session.get(&key).timeout(Duration::from_secs(1)).wait().ok()?;
        let reply = replies.recv().ok()?;
        let sample = reply.result().ok()?;
        pushoff_proto::ServerStatus::from_json(&sample.payload().to_bytes()).ok()
    }
}

/// Polls `f` every 50 ms until it gives `Some`, at most `within`; panics naming `what` (and
/// showing `logs`) otherwise.
pub fn wait_for<T>(within: Duration, what: &str, logs: &[&Proc], mut f: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        if start.elapsed() > within {
            let text: Vec<String> = logs.iter().map(|p| format!("--- {} ---\n{}", p.name, p.output())).collect();
            panic!("waited {within:?} for {what}\n{}", text.join("\n"));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}
