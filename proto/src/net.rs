//! Zenoh sessions with the connection options every pushoff binary shares (feature `net`):
//! [`CommonArgs`] (`--config`, `--connect`, `--listen`, `--mode`) flattened into each CLI and
//! turned into a `zenoh::Config` here, in one place.
//!
//! Without a configuration file, multicast scouting is off, so nothing leaks onto a LAN: a
//! router listens where it is told (default [`DEFAULT_ENDPOINT`], loopback), clients connect
//! to it.

use std::path::PathBuf;

use zenoh::Wait;

/// Where the server listens and clients connect by default (loopback only).
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// A Zenoh session that could not be set up.
#[derive(Debug, thiserror::Error)]
#[error("zenoh: {0}")]
pub struct NetError(pub String);

fn net(e: impl std::fmt::Display) -> NetError {
    NetError(e.to_string())
}

/// Connection options of every binary.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct CommonArgs {
    /// A Zenoh JSON5 configuration file (TLS, access control, ...), read first; the options
    /// below are applied on top of it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Endpoints to connect to, e.g. tcp/192.168.1.10:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoints to listen on, e.g. tcp/0.0.0.0:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Zenoh mode: router, peer or client (each binary has its default).
    #[arg(long)]
    pub mode: Option<String>,
    /// Key prefix of the service.
    #[arg(long, default_value = crate::keys::DEFAULT_PREFIX)]
    pub prefix: String,
}

impl Default for CommonArgs {
    /// No file, no endpoints, no mode, the default prefix (as the command line gives).
    fn default() -> Self {
        CommonArgs {
            config: None,
            connect: Vec::new(),
            listen: Vec::new(),
            mode: None,
            prefix: crate::keys::DEFAULT_PREFIX.to_owned(),
        }
    }
}

impl CommonArgs {
    /// Options for a binary whose default is `mode`, listening on (a router) or connecting to (a
    /// client or peer) [`DEFAULT_ENDPOINT`] when no endpoint or file is given.
    pub fn with_defaults(mut self, mode: &str) -> CommonArgs {
        if self.mode.is_none() {
            self.mode = Some(mode.to_owned());
        }
        if self.config.is_none() && self.listen.is_empty() && self.connect.is_empty() {
            if self.mode.as_deref() == Some("router") {
                self.listen.push(DEFAULT_ENDPOINT.to_owned());
            } else {
                self.connect.push(DEFAULT_ENDPOINT.to_owned());
            }
        }
        self
    }

    /// The Zenoh configuration these options describe.
    pub fn zenoh_config(&self) -> Result<zenoh::Config, NetError> {
        let mut config = match &self.config {
            Some(path) => zenoh::Config::from_file(path).map_err(|e| NetError(format!("{}: {e}", path.display())))?,
            None => {
                let mut c = zenoh::Config::default();
                c.insert_json5("scouting/multicast/enabled", "false").map_err(net)?;
                c
            }
        };
        if let Some(mode) = &self.mode {
            if !["router", "peer", "client"].contains(&mode.as_str()) {
                return Err(NetError(format!("--mode {mode:?}: expected router, peer or client")));
            }
            config.insert_json5("mode", &format!("{mode:?}")).map_err(net)?;
        }
        let list = |v: &[String]| serde_json::to_string(v).map_err(net);
        if !self.listen.is_empty() {
            config.insert_json5("listen/endpoints", &list(&self.listen)?).map_err(net)?;
        }
        if !self.connect.is_empty() {
            config.insert_json5("connect/endpoints", &list(&self.connect)?).map_err(net)?;
        }
        Ok(config)
    }

    /// Opens the session.
    pub fn open(&self) -> Result<zenoh::Session, NetError> {
        zenoh::open(self.zenoh_config()?).wait().map_err(net)
    }
}

/// A free TCP port on loopback (for tests and the embedded default): bound, read, released.
pub fn free_local_port() -> std::io::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}
