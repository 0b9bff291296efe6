//! Zenoh sessions with the connection options every pushoff binary shares (feature `net`):
//! [`CommonArgs`] (`--config`, `--connect`, `--listen`, `--mode`) flattened into each CLI and
//! turned into a `zenoh::Config` here, in one place.
//!
//! Without a configuration file, multicast scouting is off, so nothing leaks onto a LAN: a
//! router listens where it is told (default [`DEFAULT_ENDPOINT`], loopback), clients connect
//! to it.

use std::path::{Path, PathBuf};

use zenoh::Wait;

/// Largest Zenoh message a session without a configuration file reassembles, bytes (16 MiB).
pub const MAX_MESSAGE_BYTES: usize = 16 << 20;

/// Where the server listens and clients connect by default (loopback only).
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// A Zenoh operation that failed. Zenoh's own message is kept as text, without the source
/// location Zenoh appends to it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NetError {
    /// A configuration file that cannot be read or is not a valid Zenoh configuration.
    #[error("{path}: {message}")]
    ConfigFile {
        /// The file.
        path: PathBuf,
        /// Zenoh's message.
        message: String,
    },
    /// A `--mode` that is not a Zenoh mode.
    #[error("--mode {mode:?}: expected router, peer or client")]
    BadMode {
        /// The mode given.
        mode: String,
    },
    /// An option Zenoh refused.
    #[error("zenoh refused {key} = {value}: {message}")]
    BadOption {
        /// The configuration key.
        key: &'static str,
        /// The value given.
        value: String,
        /// Zenoh's message.
        message: String,
    },
    /// The session could not be opened (e.g. the listen port is taken).
    #[error("cannot open the zenoh session: {message}")]
    Open {
        /// Zenoh's message.
        message: String,
    },
    /// A declaration (queryable, subscriber, publisher, liveliness token) failed.
    #[error("cannot declare the {what} on {key}: {message}")]
    Declare {
        /// What was declared.
        what: &'static str,
        /// Its key expression.
        key: String,
        /// Zenoh's message.
        message: String,
    },
    /// A query, put or reply failed.
    #[error("{what} on {key} failed: {message}")]
    Io {
        /// What was sent.
        what: &'static str,
        /// Its key expression.
        key: String,
        /// Zenoh's message.
        message: String,
    },
}

/// Sends a query on `key` that waits at most `timeout` for replies; an error names the key.
/// The query is express (Zenoh's QoS flag: not held back for batching), and so are its replies
/// and their end: without it, the end of a reply of some tens of kilobytes waited up to Zenoh's
/// 1 ms batching limit on a busy link (README, "From Python").
pub fn query(
    session: &zenoh::Session,
    key: &str,
    timeout: std::time::Duration,
) -> Result<zenoh::handlers::FifoChannelHandler<zenoh::query::Reply>, NetError> {
    query_with(session, key, None, timeout)
}

/// [`query`] carrying `payload` (JSON, as a lease request is sent), if any.
pub fn query_with(
    session: &zenoh::Session,
    key: &str,
    payload: Option<Vec<u8>>,
    timeout: std::time::Duration,
) -> Result<zenoh::handlers::FifoChannelHandler<zenoh::query::Reply>, NetError> {
    let mut get = session.get(key).express(true).timeout(timeout);
    if let Some(p) = payload {
        get = get.payload(p).encoding(zenoh::bytes::Encoding::APPLICATION_JSON);
    }
    get.wait().map_err(|e| NetError::Io { what: "query", key: key.to_owned(), message: zenoh_message(&e) })
}

/// Zenoh's message of `e`, without the source locations (` at /path/file.rs:123.`) Zenoh puts
/// after each of its nested messages.
pub fn zenoh_message(e: &dyn std::fmt::Display) -> String {
    let mut text = e.to_string();
    while let Some(at) = source_location(&text) {
        text.replace_range(at, "");
    }
    text.trim_end_matches('.').trim().to_owned()
}

/// The byte range of the first ` at <path>.rs:<line>` (with a `.` after it, if any) in `text`.
fn source_location(text: &str) -> Option<std::ops::Range<usize>> {
    let mut from = 0;
    while let Some(i) = text[from..].find(" at ") {
        let start = from + i;
        let rest = &text[start + 4..];
        let word_end = rest.find(|c: char| c.is_whitespace() || c == ']').unwrap_or(rest.len());
        let word = &rest[..word_end];
        if let Some(k) = word.find(".rs:") {
            // The line number, then at most a `.`; what follows (a quote, a comma) stays.
            let digits = word[k + 4..].bytes().take_while(u8::is_ascii_digit).count();
            if digits > 0 {
                let end = k + 4 + digits;
                return Some(start..start + 4 + end + usize::from(word[end..].starts_with('.')));
            }
        }
        from = start + 4;
    }
    None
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
    /// A folder made by `pushoff-server certs`: the configuration's TLS certificates, keys and
    /// password dictionary named without a folder are its files, and what the configuration
    /// does not name is filled from it (the CA; a router's `server` certificate; anyone else's
    /// `--identity` certificate).
    #[arg(long, value_name = "DIR")]
    pub certs: Option<PathBuf>,
    /// Which certificate of `--certs DIR` a client presents (default: agent-1 for an agent,
    /// client-1 for a client).
    #[arg(long, value_name = "NAME")]
    pub identity: Option<String>,
    /// Present user NAME (`agent` or `client`) with its password of `--certs DIR`'s users.txt,
    /// to a server that checks passwords (config/server-acl.json5, server-tls-usrpwd.json5).
    #[arg(long, value_name = "NAME", requires = "certs")]
    pub user: Option<String>,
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
            certs: None,
            identity: None,
            user: None,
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
        let set = |config: &mut zenoh::Config, key: &'static str, value: String| insert(config, key, &value);
        let mut config = match &self.config {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(|e| NetError::ConfigFile { path: path.clone(), message: zenoh_message(&e) })?,
            None => {
                let mut c = zenoh::Config::default();
                set(&mut c, "scouting/multicast/enabled", "false".into())?;
                // Zenoh reassembles messages of up to 1 GiB by default; nothing of pushoff is
                // near 16 MiB, so a larger one is dropped before it is held in memory.
                set(&mut c, "transport/link/rx/max_message_size", MAX_MESSAGE_BYTES.to_string())?;
                c
            }
        };
        if let Some(mode) = &self.mode {
            if !["router", "peer", "client"].contains(&mode.as_str()) {
                return Err(NetError::BadMode { mode: mode.clone() });
            }
            set(&mut config, "mode", format!("{mode:?}"))?;
        }
        let list = |v: &[String]| serde_json::to_string(v).unwrap_or_default();
        if !self.listen.is_empty() {
            set(&mut config, "listen/endpoints", list(&self.listen))?;
        }
        if !self.connect.is_empty() {
            set(&mut config, "connect/endpoints", list(&self.connect))?;
        }
        if let Some(dir) = &self.certs {
            self.fill_from_certs(&mut config, dir)?;
        }
        Ok(config)
    }

    /// The identity a client presents from `--certs DIR`: `--identity`, else `default`.
    pub fn with_identity(mut self, default: &str) -> CommonArgs {
        if self.identity.is_none() {
            self.identity = Some(default.to_owned());
        }
        self
    }

    /// Fills `config` from the folder `dir` made by `pushoff-server certs` ([`certs`]).
    fn fill_from_certs(&self, config: &mut zenoh::Config, dir: &Path) -> Result<(), NetError> {
        let missing = |path: PathBuf| NetError::ConfigFile {
            message: "not found (make the folder with `pushoff-server certs --out DIR`)".into(),
            path,
        };
        let file = |name: &str| -> Result<String, NetError> {
            let path = dir.join(name);
            if path.is_file() { Ok(path.display().to_string()) } else { Err(missing(path)) }
        };
        let get = |config: &zenoh::Config, key: &str| -> Option<String> {
            config.get_json(key).ok().and_then(|j| serde_json::from_str::<Option<String>>(&j).ok()).flatten()
        };
        let set = |config: &mut zenoh::Config, key: &'static str, value: &str| {
            insert(config, key, &serde_json::to_string(value).unwrap_or_default())
        };
        const TLS: [&str; 5] = [
            "transport/link/tls/root_ca_certificate",
            "transport/link/tls/listen_certificate",
            "transport/link/tls/listen_private_key",
            "transport/link/tls/connect_certificate",
            "transport/link/tls/connect_private_key",
        ];
        const DICTIONARY: &str = "transport/auth/usrpwd/dictionary_file";
        // Files the configuration names without a folder are the folder's.
        for key in TLS.into_iter().chain([DICTIONARY]) {
            if let Some(name) = get(config, key).filter(|v| !v.contains('/')) {
                let path = file(&name)?;
                set(config, key, &path)?;
            }
        }
        // What it does not name: the CA, and the certificate of who this is.
        let router = get(config, "mode").as_deref() == Some("router");
        let identity = if router {
            certs::SERVER.to_owned()
        } else {
            self.identity.clone().unwrap_or_else(|| certs::client_name(1))
        };
        let own = [
            (TLS[0], certs::CA_FILE.to_owned()),
            (if router { TLS[1] } else { TLS[3] }, certs::cert_file(&identity)),
            (if router { TLS[2] } else { TLS[4] }, certs::key_file(&identity)),
        ];
        for (key, name) in own {
            if get(config, key).is_none() {
                let path = file(&name)?;
                set(config, key, &path)?;
            }
        }
        // A client presents its certificate only with mTLS on its side too (a server that does
        // not ask for one is not troubled by it).
        if !router && config.get_json("transport/link/tls/enable_mtls").is_ok_and(|j| j == "null") {
            insert(config, "transport/link/tls/enable_mtls", "true")?;
        }
        // `--user`: that user with its password of the folder's dictionary.
        if let Some(user) = &self.user {
            let password = certs::password_of(&dir.join(certs::USERS_FILE), user)?;
            set(config, "transport/auth/usrpwd/user", user)?;
            set(config, "transport/auth/usrpwd/password", &password)?;
        }
        // A router's access rules name the folder's agents and clients by certificate.
        if router && let Ok(json) = config.get_json("access_control/subjects") {
            let mut subjects: Vec<serde_json::Value> = serde_json::from_str(&json).unwrap_or_default();
            let mut changed = false;
            for s in &mut subjects {
                let role = match s.get("id").and_then(serde_json::Value::as_str) {
                    Some("agents") => certs::AGENT,
                    Some("clients") => certs::CLIENT,
                    _ => continue,
                };
                if s.get("cert_common_names").is_some_and(|v| !v.is_null()) {
                    s["cert_common_names"] = serde_json::Value::from(certs::names_in(dir, role));
                    changed = true;
                }
            }
            if changed {
                insert(config, "access_control/subjects", &serde_json::to_string(&subjects).unwrap_or_default())?;
            }
        }
        Ok(())
    }

    /// Opens the session.
    pub fn open(&self) -> Result<zenoh::Session, NetError> {
        zenoh::open(self.zenoh_config()?).wait().map_err(|e| open_error(&e))
    }

    /// Opens a session that does not give up when nothing answers at its endpoints yet (an agent
    /// started before its server waits for it; Zenoh reconnects by itself when the server
    /// restarts, and declares the session's tokens and subscribers again).
    pub fn open_waiting(&self) -> Result<zenoh::Session, NetError> {
        let mut config = self.zenoh_config()?;
        for (key, value) in [("connect/timeout_ms", "-1"), ("connect/exit_on_failure", "false")] {
            config.insert_json5(key, value).map_err(|e| NetError::BadOption {
                key: "connect",
                value: format!("{key} = {value}"),
                message: zenoh_message(&e),
            })?;
        }
        zenoh::open(config).wait().map_err(|e| open_error(&e))
    }
}

/// Zenoh's reason a session did not open; for a listen port that is taken, with what to do.
fn open_error(e: &dyn std::fmt::Display) -> NetError {
    let mut message = zenoh_message(e);
    if message.contains("Address already in use") {
        message.push_str(
            " (another process listens there, perhaps a pushoff server still running: stop it, or give --listen another endpoint)",
        );
    } else if message.contains("Unable to connect to any of") {
        message
            .push_str(" (is the pushoff server running and listening there? start it, or give --connect its endpoint)");
    }
    NetError::Open { message }
}

/// The files of a folder made by `pushoff-server certs`: `ca.pem` (the certificate authority),
/// `{name}.pem` and `{name}-key.pem` of `server`, `agent-1`, `agent-2`, ... and `client-1`, ...
/// (each certificate's common name is its name; the server's names its hosts as subject
/// alternative names), and `users.txt` (`agent:PASSWORD` and `client:PASSWORD`).
pub mod certs {
    use std::path::Path;

    use super::NetError;

    /// The CA's certificate.
    pub const CA_FILE: &str = "ca.pem";
    /// The password dictionary (`user:password` lines).
    pub const USERS_FILE: &str = "users.txt";
    /// The server's name.
    pub const SERVER: &str = "server";
    /// The agents' role (certificates `agent-K`, user `agent`).
    pub const AGENT: &str = "agent";
    /// The clients' role (certificates `client-K`, user `client`).
    pub const CLIENT: &str = "client";

    /// The certificate file of `name`.
    pub fn cert_file(name: &str) -> String {
        format!("{name}.pem")
    }

    /// The private key file of `name`.
    pub fn key_file(name: &str) -> String {
        format!("{name}-key.pem")
    }

    /// The `k`-th agent's name.
    pub fn agent_name(k: usize) -> String {
        format!("{AGENT}-{k}")
    }

    /// The `k`-th client's name.
    pub fn client_name(k: usize) -> String {
        format!("{CLIENT}-{k}")
    }

    /// The names of the certificates of `role` in `dir`, sorted.
    pub fn names_in(dir: &Path, role: &str) -> Vec<String> {
        let prefix = format!("{role}-");
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter_map(|f| f.strip_suffix(".pem").map(str::to_owned))
            .filter(|n| n.strip_prefix(&prefix).is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit())))
            .collect();
        names.sort_by_key(|n| n[prefix.len()..].parse::<u64>().unwrap_or(u64::MAX));
        names
    }

    /// The password of `user` in the dictionary at `path`.
    pub fn password_of(path: &Path, user: &str) -> Result<String, NetError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| NetError::ConfigFile { path: path.to_owned(), message: e.to_string() })?;
        text.lines()
            .find_map(|l| l.split_once(':').filter(|(u, _)| *u == user).map(|(_, p)| p.trim().to_owned()))
            .ok_or_else(|| NetError::ConfigFile { path: path.to_owned(), message: format!("no user {user}") })
    }
}

/// Sets `key` of `config` to the JSON5 text `value`; Zenoh's refusal names both.
fn insert(config: &mut zenoh::Config, key: &'static str, value: &str) -> Result<(), NetError> {
    config.insert_json5(key, value).map_err(|e| NetError::BadOption {
        key,
        value: value.to_owned(),
        message: json5_message(&zenoh_message(&e)),
    })
}

/// The `msg` of a JSON5 error that Zenoh prints as its `Debug` (`Json5Err(Message { msg: "...",
/// location: ... })`), or `text` as it is.
fn json5_message(text: &str) -> String {
    let Some(from) = text.find("msg: \"") else { return text.to_owned() };
    let msg = &text[from + 6..];
    let to = msg.find("\", location").or_else(|| msg.rfind('"')).unwrap_or(msg.len());
    msg[..to].replace("\\\"", "\"")
}

/// A free TCP port on loopback (for tests and the embedded default): bound, read, released.
pub fn free_local_port() -> std::io::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}

#[cfg(test)]
mod tests {
    #[test]
    fn zenoh_messages_lose_their_source_locations() {
        let raw = "Can not create a new TCP listener bound to tcp/127.0.0.1:17447: [127.0.0.1:17447: Address \
                   already in use (os error 98) at /root/.cargo/registry/src/zenoh-link-commons-1.10.2/src/tcp.rs:61.] \
                   at /root/.cargo/registry/src/zenoh-link-tcp-1.10.2/src/unicast.rs:338.";
        assert_eq!(
            super::zenoh_message(&raw),
            "Can not create a new TCP listener bound to tcp/127.0.0.1:17447: [127.0.0.1:17447: Address already in use \
             (os error 98)]"
        );
        assert_eq!(super::zenoh_message(&"meet at noon."), "meet at noon");
        // A location inside a quoted Debug text, then the JSON5 error's own message.
        let raw = "Json5Err(Message { msg: \"Endpoints must be of the form <protocol>/<address>: garbage at \
                   /root/.cargo/registry/src/zenoh-protocol-1.10.2/src/core/endpoint.rs:615.\", location: Some(Location \
                   { line: 1, column: 2 }) })";
        let clean = super::zenoh_message(&raw);
        assert!(!clean.contains(".rs:"), "{clean}");
        assert_eq!(super::json5_message(&clean), "Endpoints must be of the form <protocol>/<address>: garbage");
        assert_eq!(super::json5_message("no such key"), "no such key");
    }

    #[test]
    fn a_session_that_finds_nobody_says_what_to_check() {
        let port = super::free_local_port().unwrap();
        let args = super::CommonArgs { connect: vec![format!("tcp/127.0.0.1:{port}")], ..super::CommonArgs::default() };
        let e = args.with_defaults("client").open().map(drop).unwrap_err().to_string();
        assert!(e.starts_with("cannot open the zenoh session: Unable to connect"), "{e}");
        assert!(
            e.ends_with(
                "(is the pushoff server running and listening there? start it, or give --connect its endpoint)"
            ),
            "{e}"
        );
    }

    #[test]
    fn a_bad_endpoint_is_refused_in_plain_words() {
        let args = super::CommonArgs { connect: vec!["garbage".into()], ..super::CommonArgs::default() };
        let e = args.open().map(drop).unwrap_err().to_string();
        assert!(e.starts_with("zenoh refused connect/endpoints = [\"garbage\"]: Endpoints must be of the form"), "{e}");
        assert!(!e.contains(".rs:") && !e.contains("Json5Err") && !e.contains("location"), "{e}");
    }
}
