//! The shared connection options: the shipped server configuration parses, bad options are named.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use pushoff_proto::net::{CommonArgs, DEFAULT_ENDPOINT};

#[test]
fn shipped_server_config_parses_and_bad_options_are_named() {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/server.json5");
    let args = CommonArgs { config: Some(file), ..CommonArgs::default() };
    let config = args.zenoh_config().unwrap();
    let text = format!("{config:?}");
    assert!(text.contains("7447"), "{text}");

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
