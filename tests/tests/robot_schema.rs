//! The robot TOML's JSON Schema (`pushoff-server schemas` writes `robot_toml.schema.json`), as an
//! editor or a lab's own tooling would use it, checked by an independent validator (Python's
//! `jsonschema` on the TOML read by Python's `tomllib`) against what the robot loader does: the
//! shipped robots and a robot with the optional keys pass, a misspelt key and a value of the
//! wrong type are refused naming them, as the loader refuses them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;

use pushoff_tests::{binary, python, workspace_root};

/// Validates each TOML against the schema; a line per file: `ok NAME` or `refused NAME: why`.
const VALIDATE: &str = r#"
import json, sys, tomllib, jsonschema
schema = json.load(open(sys.argv[1]))
assert schema["$schema"] == "http://json-schema.org/draft-07/schema#", schema["$schema"]
jsonschema.Draft7Validator.check_schema(schema)
validator = jsonschema.Draft7Validator(schema)
for path in sys.argv[2:]:
    name = path.rsplit('/', 1)[-1]
    with open(path, 'rb') as f:
        table = tomllib.load(f)
    errors = sorted(validator.iter_errors(table), key=lambda e: list(e.absolute_path))
    if errors:
        e = errors[0]
        print(f"refused {name}: {'.'.join(str(p) for p in e.absolute_path) or '(top)'}: {e.message}")
    else:
        print(f"ok {name}")
"#;

#[test]
fn the_robot_toml_schema_takes_the_robots_the_loader_takes_and_refuses_what_it_refuses() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(binary("pushoff-server")).args(["schemas", "--out"]).arg(dir.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let schema = dir.path().join("robot_toml.schema.json");
    let robots = workspace_root().join("sim-agents/robots");
    let text = |name: &str| std::fs::read_to_string(robots.join(name)).unwrap();
    let write = |name: &str, toml: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, toml).unwrap();
        path
    };
    // The optional keys: balance_inertia at the top, [arm] reach_m.
    let iiwabot = text("iiwabot.toml");
    let optional = iiwabot
        .replacen("urdf = \"iiwabot.urdf\"\n", "urdf = \"iiwabot.urdf\"\nbalance_inertia = true\n", 1)
        .replacen("[arm]\n", "[arm]\nreach_m = 0.9\n", 1);
    assert_ne!(optional, iiwabot);
    let pushbot = text("pushbot.toml");
    assert!(pushbot.contains("kp_x = ") && pushbot.contains("wall_friction = 1.0"), "{pushbot}");
    let files = [
        robots.join("pushbot.toml"),
        robots.join("ballbot.toml"),
        robots.join("iiwabot.toml"),
        write("optional.toml", &optional),
        write("misspelt.toml", &pushbot.replacen("kp_x = ", "kp_xx = ", 1)),
        write("wrong-type.toml", &pushbot.replacen("wall_friction = 1.0", "wall_friction = \"high\"", 1)),
    ];
    let out = Command::new(python()).arg("-c").arg(VALIDATE).arg(&schema).args(&files).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let said = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = said.lines().collect();
    assert_eq!(lines[..4], ["ok pushbot.toml", "ok ballbot.toml", "ok iiwabot.toml", "ok optional.toml"], "{said}");
    assert!(
        lines[4].starts_with(
            "refused misspelt.toml: gains: Additional properties are not allowed ('kp_xx' was unexpected)"
        ),
        "{said}"
    );
    assert_eq!(lines[5], "refused wrong-type.toml: scenario.wall_friction: 'high' is not of type 'number'", "{said}");
    // The loader agrees, file by file (the URDFs beside the shipped TOMLs).
    let load = |toml: &Path| {
        let text = std::fs::read_to_string(toml).unwrap();
        let urdf = if text.contains("pushbot.urdf") { "pushbot.urdf" } else { "iiwabot.urdf" };
        pushoff_sim::Robot::from_texts(toml, &text, &std::fs::read_to_string(robots.join(urdf)).unwrap())
    };
    for (file, line) in files.iter().zip(&lines) {
        if file.starts_with(&robots) {
            assert!(pushoff_sim::Robot::load(file).is_ok(), "{}", file.display());
        } else {
            assert_eq!(load(file).is_ok(), line.starts_with("ok "), "{line}: {:?}", load(file).err());
        }
    }
    let misspelt = load(&files[4]).unwrap_err().to_string();
    assert!(misspelt.contains("unknown field `kp_xx`"), "{misspelt}");
}
