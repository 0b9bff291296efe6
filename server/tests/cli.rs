//! The `pushoff-server` binary: schemas, and errors that name what was wrong.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

fn server() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pushoff-server"))
}

#[test]
fn schemas_describe_what_the_server_sends() {
    let dir = tempfile::tempdir().unwrap();
    let out = server().args(["schemas", "--out"]).arg(dir.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let schema: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("skill_answer.schema.json")).unwrap()).unwrap();
    let required: Vec<&str> = schema["required"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    for field in ["schema_version", "robot", "condition", "interpolated", "blend", "skill", "revision"] {
        assert!(required.contains(&field), "{field} not required: {required:?}");
    }
    for name in ["error_answer", "campaign_status"] {
        assert!(dir.path().join(format!("{name}.schema.json")).exists());
    }
}

#[test]
fn serve_names_bad_options_and_robots() {
    let run = |args: &[&str]| {
        let out = server().args(args).output().unwrap();
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = run(&["serve", "--mode", "boss", "--for-s", "0"]);
    assert!(e.contains("--mode \"boss\""), "{e}");
    let e = run(&["serve", "--robots", "pushbot,/nonexistent/myrobot.toml", "--for-s", "0"]);
    assert!(e.contains("/nonexistent/myrobot.toml"), "{e}");
    let e = run(&["serve", "--campaigns", "/nonexistent/campaigns.json", "--for-s", "0"]);
    assert!(e.contains("/nonexistent/campaigns.json"), "{e}");
}
