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
    assert!(text.contains("skills-in") && text.contains("trials-out") && text.contains("users.example.txt"), "{text}");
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
