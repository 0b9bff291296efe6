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
    let trajectory = std::fs::read_to_string(dir.path().join("push_trajectory.schema.json")).unwrap();
    for field in ["hand_in_frame_m", "shoulder_in_base_m", "expected_force_in_frame_n", "heading_in_wall_deg", "t_s"] {
        assert!(trajectory.contains(&format!("\"{field}\"")), "{field} missing from push_trajectory");
    }
    for name in ["error_answer", "campaign_status", "lease_request", "trial_outcome", "server_status", "state_snapshot"]
    {
        assert!(dir.path().join(format!("{name}.schema.json")).exists(), "{name}");
    }
    // An agent in another language needs the trial's fields from the lease reply's schema.
    let reply = std::fs::read_to_string(dir.path().join("lease_reply.schema.json")).unwrap();
    for field in ["skill_revision", "phi_deg", "inv_k", "lease_ms", "retry_after_ms"] {
        assert!(reply.contains(&format!("\"{field}\"")), "{field} missing from lease_reply");
    }
    // A tool that reads a state folder finds the optimiser's state in the snapshot's schema.
    let snapshot = std::fs::read_to_string(dir.path().join("state_snapshot.schema.json")).unwrap();
    for field in ["journal_entries", "cov", "p_sigma", "spare_normal", "design_per_dim"] {
        assert!(snapshot.contains(&format!("\"{field}\"")), "{field} missing from state_snapshot");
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

fn failing(args: &[&str]) -> String {
    let start = std::time::Instant::now();
    let out = server().args(args).output().unwrap();
    assert!(!out.status.success(), "{args:?} succeeded");
    // Refused before any campaign runs: seconds, where the campaigns would take minutes.
    assert!(start.elapsed() < std::time::Duration::from_secs(30), "{args:?}: {:?}", start.elapsed());
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn optimize_and_serve_refuse_careless_options_before_working() {
    let e = failing(&["optimize", "--out", "/tmp/never", "--jobs", "100000"]);
    assert!(e.contains("--jobs 100000: expected 1 to"), "{e}");
    let e = failing(&["optimize", "--out", "/tmp/never", "--conditions", "walking-0-45,walking-0-46"]);
    assert!(e.contains("the skill library has no walking-0-46 (it has walking-0-30, walking-0-45"), "{e}");
    let e = failing(&["optimize", "--out", "/tmp/never", "--conditions", "walkng-0-45"]);
    assert!(e.contains("unknown speed \"walkng\""), "{e}");
    let e = failing(&["optimize", "--out", "/tmp/never", "--robots", "pushbot,robbie"]);
    assert!(e.contains("unknown robot \"robbie\" (shipped robots: pushbot, ballbot"), "{e}");
    let e = failing(&["serve", "--for-s", "inf"]);
    assert!(e.contains("--for-s inf"), "{e}");
    // An --out that cannot be a folder (its parent is a file) is found before any campaign.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("file");
    std::fs::write(&file, "").unwrap();
    let out = file.join("out");
    let e = failing(&["optimize", "--out", out.to_str().unwrap()]);
    assert!(e.contains("creating") && e.contains("file/out"), "{e}");
    // An error of the operating system is said once ("Not a directory", not twice).
    assert_eq!(e.matches("Not a directory").count(), 1, "{e}");
    // A library with a condition twice.
    let lib = pushoff_sim::shipped::library().unwrap();
    let mut twice = lib.clone();
    twice.skills.push(lib.skills[0].clone());
    let path = dir.path().join("twice.json");
    std::fs::write(&path, pushoff_proto::Message::to_json_pretty(&twice)).unwrap();
    let e = failing(&["optimize", "--out", "/tmp/never", "--skills", path.to_str().unwrap()]);
    assert!(e.contains("twice.json") && e.contains("condition \"walking-0-30\" appears more than once"), "{e}");
}

#[test]
fn zenoh_refusals_read_without_source_locations() {
    let port = pushoff_proto::net::free_local_port().unwrap();
    let listen = format!("tcp/127.0.0.1:{port}");
    let mut first = server()
        .args(["serve", "--for-s", "5", "--listen", &listen])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let out = server().args(["serve", "--for-s", "1", "--listen", &listen]).output().unwrap();
    first.kill().unwrap();
    first.wait().unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && e.contains("Address already in use"), "{e}");
    assert!(e.contains("or give --listen another endpoint)"), "no hint of what to do: {e}");
    assert!(!e.contains(".rs:"), "a source location in the message: {e}");
}

#[test]
fn optimize_overwrites_its_outputs_and_serve_checks_campaign_thetas() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("opt");
    let args = [
        "optimize",
        "--robots",
        "pushbot",
        "--conditions",
        "walking-0-45",
        "--max-evals",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    for _ in 0..2 {
        let o = server().args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert!(out.join("mcap/pushbot.mcap").exists());
    let campaigns = out.join("campaigns.json");
    let file: pushoff_proto::CampaignsFile =
        pushoff_proto::Message::from_json(&std::fs::read(&campaigns).unwrap()).unwrap();
    // A theta beyond the robot's bounds is refused, naming the campaign and the field.
    let mut bad = file.clone();
    bad.campaigns[0].best.inv_k = 0.5;
    let path = dir.path().join("bad.json");
    std::fs::write(&path, pushoff_proto::Message::to_json_pretty(&bad)).unwrap();
    let e = failing(&["serve", "--robots", "pushbot", "--campaigns", path.to_str().unwrap(), "--for-s", "0"]);
    assert!(e.contains("bad.json") && e.contains("pushbot/walking-0-45") && e.contains("theta.inv_k = 0.5"), "{e}");
    // A campaign whose rollouts all failed is a valid file: it decodes and serves.
    let mut failed = file.clone();
    let c = &mut failed.campaigns[0];
    c.best = pushoff_proto::RolloutOutcome::failed("pushbot", c.best.condition, 0.0, 0.001);
    c.copy_and_scale = c.best.clone();
    let path = dir.path().join("failed.json");
    std::fs::write(&path, pushoff_proto::Message::to_json_pretty(&failed)).unwrap();
    let port = pushoff_proto::net::free_local_port().unwrap();
    let listen = format!("tcp/127.0.0.1:{port}");
    let o = server()
        .args([
            "serve",
            "--robots",
            "pushbot",
            "--campaigns",
            path.to_str().unwrap(),
            "--for-s",
            "0",
            "--listen",
            &listen,
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // ... and leaves the condition at copy-and-scale.
    assert!(String::from_utf8_lossy(&o.stdout).contains("0 optimised thetas"));
}

#[test]
fn optimize_fails_when_every_rollout_failed() {
    // A library whose hand reaches away from the wall (3 m to the robot's left): at a 0-degree
    // entry no theta in the bounds brings the hand to the wall, so every rollout fails.
    let mut lib = pushoff_sim::shipped::library().unwrap();
    lib.skills.retain(|s| s.condition.name() == "walking-0-45");
    for s in &mut lib.skills {
        s.freemotion_hand_in_com_m[1] = 3.0;
        s.hand_in_com.y.coeffs = [3.0, 0.0, 0.0, 0.0];
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("away.json");
    std::fs::write(&path, pushoff_proto::Message::to_json_pretty(&lib)).unwrap();
    let out = dir.path().join("opt");
    let o = server()
        .args(["optimize", "--robots", "pushbot", "--max-evals", "7", "--skills", path.to_str().unwrap(), "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("every campaign failed"), "{e}");
    // What was measured is kept for a look.
    assert!(out.join("campaigns.json").exists());
}

/// `run` says at once when a campaign's copy-and-scale rollout gives no push-off (a robot of a
/// lab's own that needs looking at), and its end says none of its rollouts pushed off; the
/// other campaign is as ever.
#[test]
fn run_says_when_a_campaign_starts_from_no_push_off() {
    let mut lib = pushoff_sim::shipped::library().unwrap();
    lib.skills.retain(|s| ["walking-0-45", "jogging-45-60"].contains(&s.condition.name().as_str()));
    for s in lib.skills.iter_mut().filter(|s| s.condition.name() == "walking-0-45") {
        s.freemotion_hand_in_com_m[1] = 3.0;
        s.hand_in_com.y.coeffs = [3.0, 0.0, 0.0, 0.0];
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("half-away.json");
    std::fs::write(&path, pushoff_proto::Message::to_json_pretty(&lib)).unwrap();
    let port = pushoff_proto::net::free_local_port().unwrap();
    let listen = format!("tcp/127.0.0.1:{port}");
    let (out, state) = (dir.path().join("out"), dir.path().join("state"));
    let o = server()
        .args(["run", "--robots", "pushbot", "--max-evals", "7", "--local-agents", "1", "--exit-when-done"])
        .args(["--skills", path.to_str().unwrap(), "--listen", &listen, "--out"])
        .arg(&out)
        .arg("--state")
        .arg(&state)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{said}{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        said.contains("run: pushbot/walking-0-45: the copy-and-scale rollout gave no push-off (nothing touched the wall); the campaign goes on from there"),
        "{said}"
    );
    assert!(!said.contains("pushbot/jogging-45-60: the copy-and-scale"), "{said}");
    let done = |name: &str| {
        said.lines().find(|l| l.starts_with(&format!("campaign pushbot/{name} done:"))).unwrap().to_owned()
    };
    assert!(done("walking-0-45").contains(" rollouts, none pushed off ("), "{said}");
    assert!(!done("jogging-45-60").contains("none pushed off"), "{said}");
}

/// A robot edited since its run began is another robot: `run` on the same state folder refuses
/// to resume (it would carry on the old robot's campaigns under the edited one's name), naming
/// the file that changed, and `serve` refuses to serve the run's thetas for it (campaigns.json
/// records the hash of the files its campaigns ran on); with the files put back it resumes.
#[test]
fn run_and_serve_refuse_a_robot_edited_since_its_campaigns() {
    let dir = tempfile::tempdir().unwrap();
    let robots = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../sim-agents/robots");
    let toml = std::fs::read_to_string(robots.join("pushbot.toml")).unwrap().replacen(
        "name = \"pushbot\"",
        "name = \"mine\"",
        1,
    );
    assert!(toml.contains("name = \"mine\"") && toml.contains("kp_x = 100.0"));
    let robot = dir.path().join("mine.toml");
    std::fs::write(&robot, &toml).unwrap();
    std::fs::copy(robots.join("pushbot.urdf"), dir.path().join("pushbot.urdf")).unwrap();
    let library = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../sim-agents/skills/default.json");
    let run = || {
        let port = pushoff_proto::net::free_local_port().unwrap();
        server()
            .args(["run", "--robots", robot.to_str().unwrap(), "--conditions", "walking-0-45", "--max-evals", "7"])
            .args(["--local-agents", "1", "--exit-when-done", "--skills", library.to_str().unwrap()])
            .args(["--listen", &format!("tcp/127.0.0.1:{port}"), "--out"])
            .arg(dir.path().join("out"))
            .output()
            .unwrap()
    };
    let o = run();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // campaigns.json says which files its campaigns ran on; `serve` of it checks the robot given.
    let campaigns = dir.path().join("out").join("campaigns.json");
    let file: pushoff_proto::CampaignsFile =
        pushoff_proto::Message::from_json(&std::fs::read(&campaigns).unwrap()).unwrap();
    let urdf = std::fs::read_to_string(dir.path().join("pushbot.urdf")).unwrap();
    let hash = pushoff_proto::RobotFiles::hash_of(&toml, &urdf);
    assert_eq!(file.robot_hashes, [("mine".to_owned(), hash.clone())].into());
    let serve = || {
        let port = pushoff_proto::net::free_local_port().unwrap();
        server()
            .args(["serve", "--robots", robot.to_str().unwrap(), "--campaigns", campaigns.to_str().unwrap()])
            .args(["--skills", library.to_str().unwrap(), "--for-s", "0", "--listen", &format!("tcp/127.0.0.1:{port}")])
            .output()
            .unwrap()
    };
    let o = serve();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("serve: 1 optimised thetas"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    std::fs::write(&robot, toml.replacen("kp_x = 100.0", "kp_x = 120.0", 1)).unwrap();
    let o = serve();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success()
            && e.contains(&format!(
                "its campaigns of mine ran on robot files of hash {hash}, and robot {} hashes ",
                robot.display()
            ))
            && e.contains("(the robot changed since): run its campaigns again, or give the files they ran on"),
        "{e}"
    );
    let o = run();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{e}");
    assert!(
        e.contains(&format!(
            "robot {}: its TOML differs from the copy of the run in {} (the robot changed since the run began): give another --state",
            robot.display(),
            dir.path().join("out").join("state").display()
        )),
        "{e}"
    );
    std::fs::write(&robot, &toml).unwrap();
    let o = run();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("run: trials issued 8, accepted 8"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

fn explore_json(args: &[&str]) -> Vec<serde_json::Value> {
    let out = server().arg("explore").args(args).arg("--json").output().unwrap();
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap().as_array().unwrap().clone()
}

#[test]
fn explore_is_optimize_with_the_papers_cost_and_weighs_and_tunes_what_it_is_told() {
    let case = ["--robots", "pushbot", "--conditions", "walking-0-45", "--max-evals", "30"];
    // With the paper's weights and the robot's time exponent: optimize's campaign, rollout for
    // rollout.
    let dir = tempfile::tempdir().unwrap();
    let out = server().arg("optimize").args(case).arg("--out").arg(dir.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let campaigns: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("campaigns.json")).unwrap()).unwrap();
    let campaign = &campaigns["campaigns"][0];
    let paper = explore_json(&case);
    assert_eq!(paper.len(), 1);
    assert_eq!((paper[0]["robot"].as_str(), paper[0]["condition"].as_str()), (Some("pushbot"), Some("walking-0-45")));
    for field in ["phi_deg", "inv_k", "cost_total", "pos_error_m"] {
        assert_eq!(paper[0]["best"][field], campaign["best"][field], "{field}");
    }
    assert_eq!(paper[0]["evaluations"], campaign["evaluations"]);
    assert_eq!(paper[0]["time_exponent"].as_f64(), Some(0.5));
    assert_eq!(paper[0]["objective"], campaign["best"]["cost_total"]);

    // Position weighted 1000 and the duration's exponent free in [0, 2]: the objective is the
    // weighted sum of the best's terms, c_t stays the paper's, the exponent moved inside its range.
    let mut weighted = case.to_vec();
    weighted.extend(["--weights", "1000,0.01,1", "--time-exponent", "0,2"]);
    let r = &explore_json(&weighted)[0];
    let b = &r["best"];
    let term = |k: &str| b[k].as_f64().unwrap();
    let want = 1000.0 * term("cost_position") + 0.01 * term("cost_angle") + term("cost_heading");
    assert!((r["objective"].as_f64().unwrap() - want).abs() < 1e-9, "{r}");
    let paper_c_t = 100.0 * term("cost_position") + 0.01 * term("cost_angle") + term("cost_heading");
    assert!((term("cost_total") - paper_c_t).abs() < 1e-9, "{r}");
    let e = r["time_exponent"].as_f64().unwrap();
    assert!((0.0..=2.0).contains(&e) && (e - 0.5).abs() > 1e-6, "{e}");
    // The best is no worse by its own objective than the copy-and-scale rollout it started from.
    let c = &r["copy_and_scale"];
    let start = 1000.0 * c["cost_position"].as_f64().unwrap()
        + 0.01 * c["cost_angle"].as_f64().unwrap()
        + c["cost_heading"].as_f64().unwrap();
    assert!(r["objective"].as_f64().unwrap() <= start + 1e-9, "{r}");
    // The same seed gives the same result.
    assert_eq!(&explore_json(&weighted)[0], r);
}

#[test]
fn explore_refuses_weights_and_ranges_that_mean_nothing() {
    let e = failing(&["explore", "--weights", "1,2"]);
    assert!(e.contains("--weights takes three numbers w_p,w_a,w_h, got 2"), "{e}");
    let e = failing(&["explore", "--weights", "-1,0.01,1"]);
    assert!(e.contains("each must be a finite number >= 0"), "{e}");
    let e = failing(&["explore", "--weights", "nan,0.01,1"]);
    assert!(e.contains("each must be a finite number >= 0"), "{e}");
    let e = failing(&["explore", "--time-exponent", "1.5,0.5"]);
    assert!(e.contains("time exponent range [1.5, 0.5]: expected lo <= hi within [0, 2]"), "{e}");
    let e = failing(&["explore", "--time-exponent", "0,3"]);
    assert!(e.contains("within [0, 2]"), "{e}");
    let e = failing(&["explore", "--time-exponent", "1"]);
    assert!(e.contains("--time-exponent takes two numbers LO,HI, got 1"), "{e}");
    let e = failing(&["explore", "--robots", "robbie"]);
    assert!(e.contains("robbie"), "{e}");
}

/// A campaign's seed is its case's: the PushBot's walking-0-45 gives the same campaign alone and
/// beside another condition (listed first, so it would take the first seed of a list).
#[test]
fn a_case_gives_the_same_result_whatever_runs_beside_it() {
    let campaign = |conditions: &str| {
        let dir = tempfile::tempdir().unwrap();
        let args = ["optimize", "--robots", "pushbot", "--conditions", conditions, "--max-evals", "13", "--out"];
        let out = server().args(args).arg(dir.path()).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let file: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join("campaigns.json")).unwrap()).unwrap();
        let all = file["campaigns"].as_array().unwrap().clone();
        all.into_iter().find(|c| c["campaign"] == "pushbot/walking-0-45").unwrap()
    };
    let alone = campaign("walking-0-45");
    let beside = campaign("walking-45-0,walking-0-45");
    assert_eq!(alone, beside);
    // Copy-and-scale, 2 design points (a fifth of 13), then two generations of 6: the one that
    // reaches the budget completes.
    assert_eq!(alone["evaluations"], 15);
}

/// `studies` on one small draw: the draw's skills fitted from its own synthetic study (the
/// recordings removed after the fit), its campaigns and exploration written, the table with the
/// checks against the paper's row of the one condition run; started again, it reuses all of it
/// and prints the same table.
#[test]
fn studies_fits_a_draw_runs_both_methods_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let args = |d: &std::path::Path| {
        let mut c = server();
        c.args(["studies", "--seeds", "2", "--robots", "pushbot", "--conditions", "walking-0-45", "--max-evals", "13"]);
        c.arg("--out").arg(d);
        c
    };
    let first = args(dir.path()).output().unwrap();
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    let draw = dir.path().join("study-2");
    for file in ["skills.json", "campaigns.json", "explore.json", "table3.csv", "analysis/table1.md"] {
        assert!(draw.join(file).exists(), "{file}");
    }
    assert!(!draw.join("recordings").exists(), "the recordings are removed after the fit");
    let table = std::fs::read_to_string(dir.path().join("studies.md")).unwrap();
    // The paper's walking-0-45 row: c_t 59.1, e_p 0.40; half of it 0.200.
    assert!(table.contains("| pushbot | paper's method: mean c_t |") && table.contains("| 59.1 |"), "{table}");
    assert!(table.contains("half: 0.200"), "{table}");
    assert!(table.contains("the paper's method averaged over 1 draw: mean e_p"), "{table}");
    let stdout = String::from_utf8_lossy(&first.stdout).into_owned();
    let again = args(dir.path()).output().unwrap();
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let second = String::from_utf8_lossy(&again.stdout).into_owned();
    for reused in
        ["the skills of an earlier run", "the campaigns of an earlier run", "the exploration of an earlier run"]
    {
        assert!(second.contains(reused), "{second}");
    }
    let tail = |s: &str| s[s.find("| robot |").unwrap()..].to_owned();
    assert_eq!(tail(&second), tail(&stdout), "a resumed run prints the same table");
    let skills = std::fs::read(draw.join("skills.json")).unwrap();
    assert_ne!(
        skills,
        std::fs::read(env!("CARGO_MANIFEST_DIR").to_owned() + "/../sim-agents/skills/default.json").unwrap()
    );
}

/// `studies` refuses what cannot run before it makes any draw, naming the option.
#[test]
fn studies_refuses_careless_options_before_any_draw() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let e = failing(&["studies", "--out", out, "--robots", "nobot"]);
    assert!(e.contains("robot nobot"), "{e}");
    let e = failing(&["studies", "--out", out, "--max-evals", "0"]);
    assert!(e.contains("--max-evals must be at least 1"), "{e}");
    let e = failing(&["studies", "--out", out, "--explore-weights", "1,2"]);
    assert!(e.contains("--explore-weights") && e.contains("takes three numbers"), "{e}");
    let e = failing(&["studies", "--out", out, "--explore-time-exponent", "1.5,0.5"]);
    assert!(e.contains("--explore-time-exponent") && e.contains("time exponent range"), "{e}");
    let e = failing(&["studies", "--out", out, "--seeds", "x"]);
    assert!(e.contains("--seeds"), "{e}");
    assert!(!dir.path().join("study-1").exists(), "no draw was made");
}

/// The options of `run --audit`, `--other-builds`, `--max-queries-per-s`, `certs`, `fuzz` and
/// `soak` are refused by what is wrong, before anything is made or started.
#[test]
fn audit_certs_and_fuzz_refuse_careless_options() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    let e = failing(&["run", "--out", out, "--audit", "2"]);
    assert!(e.contains("--audit 2") && e.contains("from 0 (no audit) to 1"), "{e}");
    let e = failing(&["run", "--out", out, "--audit", "NaN"]);
    assert!(e.contains("--audit NaN"), "{e}");
    let e = failing(&["certs", "--out", out, "--agents", "0"]);
    assert!(e.contains("--agents 0: expected 1 to 1000"), "{e}");
    let e = failing(&["certs", "--out", out, "--hosts", "bad host name!"]);
    assert!(e.contains("--hosts"), "{e}");
    let e = failing(&["fuzz", "--out", out, "--targets", "nope"]);
    assert!(e.contains("no target nope") && e.contains("keys, messages, robot, mcap, c3d"), "{e}");
    let e = failing(&["fuzz", "--out", out, "--seconds", "0"]);
    assert!(e.contains("--seconds 0"), "{e}");
    let e = failing(&["run", "--out", out, "--other-builds", "sometimes"]);
    assert!(e.contains("--other-builds") && e.contains("neither `refuse` nor a share"), "{e}");
    let e = failing(&["run", "--out", out, "--max-queries-per-s", "0"]);
    assert!(e.contains("--max-queries-per-s"), "{e}");
    let e = failing(&["soak", "--out", out, "--minutes", "0"]);
    assert!(e.contains("--minutes 0"), "{e}");
    let e = failing(&["soak", "--out", out, "--agents", "0"]);
    assert!(e.contains("--agents 0: expected 1 to 64"), "{e}");
    let e = failing(&["soak", "--out", out, "--lease-s", "0.5"]);
    assert!(e.contains("--lease-s 0.5"), "{e}");
    assert!(!dir.path().join("out").join("ca.pem").exists(), "no certificate was made");
    // `report` of a folder that holds no run.
    let e = failing(&["report", "--out", out]);
    assert!(e.contains("not the state folder of a run (no run.json)"), "{e}");
    assert!(!dir.path().join("out").join("state").exists(), "report made no state folder");
}
