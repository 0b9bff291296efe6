//! The shared connection options: the shipped server configuration parses, bad options are named.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use pushoff_proto::net::{CommonArgs, DEFAULT_ENDPOINT};

#[test]
fn shipped_server_config_parses_and_bad_options_are_named() {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/server.json5");
    let args = CommonArgs { config: Some(file), ..CommonArgs::default() };
    let config = args.zenoh_config().unwrap();
    // The parsed values, not their text: an empty file would parse too, with other values.
    assert_eq!(config.get_json("listen/endpoints").unwrap(), r#"["tcp/127.0.0.1:7447"]"#);
    assert_eq!(config.get_json("mode").unwrap(), r#""router""#);
    assert_eq!(config.get_json("scouting/multicast/enabled").unwrap(), "false");
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.json5");
    std::fs::write(&empty, "{}").unwrap();
    let defaults = CommonArgs { config: Some(empty), ..CommonArgs::default() }.zenoh_config().unwrap();
    assert_ne!(defaults.get_json("listen/endpoints").unwrap(), r#"["tcp/127.0.0.1:7447"]"#);

    // The access-control example parses into Zenoh's typed configuration.
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/server-acl.json5");
    let acl = CommonArgs { config: Some(file), ..CommonArgs::default() }.zenoh_config().unwrap();
    let text = format!("{acl:?}");
    assert!(text.contains("skills-in") && text.contains("trials-out") && text.contains("users.txt"), "{text}");
    // (and a broken copy does not: the parse checks the rules' fields)
    let broken = dir.path().join("broken.json5");
    let original =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/server-acl.json5"))
            .unwrap();
    std::fs::write(&broken, original.replacen("permission: \"allow\"", "permission: \"perhaps\"", 1)).unwrap();
    let e = CommonArgs { config: Some(broken), ..CommonArgs::default() }.zenoh_config().unwrap_err();
    assert!(e.to_string().contains("broken.json5"), "{e}");

    let bad = CommonArgs { mode: Some("boss".into()), ..CommonArgs::default() };
    assert!(bad.zenoh_config().unwrap_err().to_string().contains("--mode \"boss\""));
    let missing = CommonArgs { config: Some("/nonexistent/zenoh.json5".into()), ..CommonArgs::default() };
    assert!(missing.zenoh_config().unwrap_err().to_string().contains("/nonexistent/zenoh.json5"));

    // Defaults: a router listens on loopback, a client connects there; given endpoints win.
    let router = CommonArgs::default().with_defaults("router");
    assert_eq!((router.listen.as_slice(), router.connect.len()), ([DEFAULT_ENDPOINT.to_owned()].as_slice(), 0));
    let client = CommonArgs::default().with_defaults("client");
    assert_eq!(client.connect, [DEFAULT_ENDPOINT]);
    let lan = CommonArgs { connect: vec!["tcp/10.0.0.2:7447".into()], ..CommonArgs::default() }.with_defaults("client");
    assert_eq!(lan.connect, ["tcp/10.0.0.2:7447"]);
    assert_eq!(lan.prefix, "pushoff");
}

/// `--certs DIR` fills every shipped TLS configuration from a folder `pushoff-server certs`
/// made: the files it names without a folder are the folder's, the CA and the identity's
/// certificate are filled in when not named, the mTLS rules name the folder's agents and
/// clients, `--user` takes its password from the folder; a folder that lacks a file is named.
#[test]
fn certs_folders_fill_the_shipped_tls_configurations() {
    let dir = tempfile::tempdir().unwrap();
    let certs = dir.path().join("certs");
    let made = std::process::Command::new(pushoff_tests::binary("pushoff-server"))
        .args(["certs", "--out", certs.to_str().unwrap(), "--agents", "3", "--clients", "2"])
        .output()
        .unwrap();
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let shipped = |name: &str| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config").join(name);
    let with = |config: &str, mode: &str| CommonArgs {
        config: Some(shipped(config)),
        mode: Some(mode.into()),
        certs: Some(certs.clone()),
        ..CommonArgs::default()
    };
    let path = |c: &zenoh::Config, key: &str| c.get_json(key).unwrap().trim_matches('"').to_owned();
    let in_folder = |name: &str| certs.join(name).display().to_string();
    let server = with("server-mtls.json5", "router").zenoh_config().unwrap();
    assert_eq!(path(&server, "transport/link/tls/root_ca_certificate"), in_folder("ca.pem"));
    assert_eq!(path(&server, "transport/link/tls/listen_certificate"), in_folder("server.pem"));
    assert_eq!(path(&server, "transport/link/tls/listen_private_key"), in_folder("server-key.pem"));
    let subjects = server.get_json("access_control/subjects").unwrap();
    assert!(subjects.contains(r#"["agent-1","agent-2","agent-3"]"#), "{subjects}");
    assert!(subjects.contains(r#"["client-1","client-2"]"#), "{subjects}");
    let usrpwd = with("server-tls-usrpwd.json5", "router").zenoh_config().unwrap();
    assert_eq!(path(&usrpwd, "transport/auth/usrpwd/dictionary_file"), in_folder("users.txt"));
    let acl = with("server-acl.json5", "router").zenoh_config().unwrap();
    assert_eq!(path(&acl, "transport/auth/usrpwd/dictionary_file"), in_folder("users.txt"));
    let agent = CommonArgs {
        identity: Some("agent-3".into()),
        user: Some("agent".into()),
        ..with("client-tls.json5", "client")
    }
    .zenoh_config()
    .unwrap();
    assert_eq!(path(&agent, "transport/link/tls/connect_certificate"), in_folder("agent-3.pem"));
    assert_eq!(path(&agent, "transport/link/tls/connect_private_key"), in_folder("agent-3-key.pem"));
    assert_eq!(agent.get_json("transport/link/tls/enable_mtls").unwrap(), "true");
    let users = std::fs::read_to_string(certs.join("users.txt")).unwrap();
    let password = users.lines().find_map(|l| l.strip_prefix("agent:")).unwrap();
    assert_eq!(password.len(), 24);
    assert_eq!(path(&agent, "transport/auth/usrpwd/password"), password);
    // The identity defaults to client-1; a name the folder lacks is refused by its file.
    let client = with("client-tls.json5", "client").zenoh_config().unwrap();
    assert_eq!(path(&client, "transport/link/tls/connect_certificate"), in_folder("client-1.pem"));
    let e = CommonArgs { identity: Some("agent-9".into()), ..with("client-tls.json5", "client") }
        .zenoh_config()
        .unwrap_err()
        .to_string();
    assert!(e.contains("agent-9.pem") && e.contains("pushoff-server certs"), "{e}");
    let e = CommonArgs { user: Some("root".into()), ..with("client-tls.json5", "client") }.zenoh_config().unwrap_err();
    assert!(e.to_string().contains("no user root"), "{e}");
    // Without --certs, no shipped configuration has a working password or key.
    let bare = CommonArgs { config: Some(shipped("server-acl.json5")), ..CommonArgs::default() };
    assert_eq!(path(&bare.zenoh_config().unwrap(), "transport/auth/usrpwd/dictionary_file"), "users.txt");
}
