//! `pushoff-tests`: integration tests across crates, over the network and with real processes.
//!
//! - `tests/pipeline.rs`: a library written by the human side is read back by the wire contract.
//! - `tests/skill_queries.rs`: a skill server and a client on separate Zenoh sessions, talking
//!   over TCP on loopback: answers on and off the grid, refusals of bad queries, the server
//!   serving on after them, and online refinement published.
//! - `tests/config.rs`: the shipped Zenoh configurations parse into the values they promise.
//! - `tests/standalone.rs`: the built binaries run from a temporary folder with the checkout
//!   hidden (`unshare -m`).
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
        let service = serve_skills(&session, store, prefix).unwrap_or_else(|e| panic!("serve: {e}"));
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

/// The path of a workspace binary (`pushoff`, `pushoff-agent`, `pushoff-server`) of the profile
/// these tests were built with. `cargo test --workspace` (what `scripts/check.sh` and CI run)
/// builds every binary, up to date, before any test runs; a binary that is missing (e.g. under
/// `cargo test -p pushoff-tests` on a fresh checkout) is built here first. (Under `-p
/// pushoff-tests` alone after a source change, build the binaries first: `cargo build --bins`.)
pub fn binary(name: &str) -> std::path::PathBuf {
    static BUILD: std::sync::Mutex<()> = std::sync::Mutex::new(());
    // This test executable lives in target/<profile>/deps/.
    let exe = std::env::current_exe().unwrap_or_else(|e| panic!("no current exe: {e}"));
    let profile_dir = exe.parent().and_then(std::path::Path::parent).unwrap_or_else(|| panic!("{}", exe.display()));
    let path = profile_dir.join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    let _guard = BUILD.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    if !path.exists() {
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

/// Runs `binary` copied into a fresh temporary folder, from that folder, with the checkout
/// hidden (an empty tmpfs mounted over it in a private mount namespace, `unshare -m`), so that
/// nothing can be found through the source tree's path: what a machine with only the binary
/// sees. Returns the output and the folder (kept alive for files the run wrote).
pub fn run_without_checkout(binary: &std::path::Path, args: &[&str]) -> (std::process::Output, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let name = binary.file_name().unwrap_or_else(|| panic!("{}", binary.display()));
    let copy = dir.path().join(name);
    std::fs::copy(binary, &copy).unwrap_or_else(|e| panic!("copying {}: {e}", binary.display()));
    let root = workspace_root();
    assert!(!dir.path().starts_with(&root), "the temporary folder must lie outside the checkout");
    let script = r#"mount -t tmpfs none "$1" && test ! -e "$1/Cargo.toml" && shift && exec "$@""#;
    let out = std::process::Command::new("unshare")
        .args(["-m", "sh", "-c", script, "sh"])
        .arg(&root)
        .arg(&copy)
        .args(args)
        .current_dir(dir.path())
        .env_clear()
        .env("PATH", "/usr/bin:/bin")
        .output()
        .unwrap_or_else(|e| panic!("unshare (util-linux) is needed to hide the checkout: {e}"));
    (out, dir)
}
