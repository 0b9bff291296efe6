//! `pushoff-tests`: integration tests across crates and over the network.
//!
//! - `tests/pipeline.rs`: a library written by the human side is read back by the wire contract.
//! - `tests/skill_queries.rs`: a skill server and a client on separate Zenoh sessions, talking
//!   over TCP on loopback: answers on and off the grid, refusals of bad queries, and the server
//!   serving on after them.
//!
//! Helpers shared by the tests live here.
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
