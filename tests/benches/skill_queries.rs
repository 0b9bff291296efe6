//! Benchmark: skill queries through Zenoh on loopback (a server session and a client session
//! in one process, talking TCP), beside the anchor of `DESIGN.md` section 10 measured in the
//! same run: a bare Zenoh get of a queryable that replies the same bytes at once. Targets (the
//! design's): p50 within 1.1x of the bare get's, p99 <= 1 ms, >= 10 000 queries/s; trajectories
//! at rate_hz=500 p99 <= 2 ms. Repeated keys are answered with the bytes the server kept; one
//! row of trajectory queries asks every query new. Prints tables that say "met" or "MISSED". Run with
//! `cargo bench -p pushoff-tests --bench skill_queries`.

use std::time::{Duration, Instant};

use zenoh::Wait as _;

use pushoff_proto::{Condition, Speed};
use pushoff_tests::{TestServer, first_answer, shipped_library};

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let server = TestServer::start("pushoff");
    let client = server.client("pushoff");
    let lib = shipped_library();
    let grid: Vec<Condition> = lib.skills.iter().map(|s| s.condition).collect();
    let off: Vec<Condition> = (0..18)
        .map(|k| Condition::new(Speed::ALL[k % 2], 2.5 * k as f64, 10.0 + 4.0 * k as f64))
        .collect::<Result<_, _>>()?;
    first_answer(Duration::from_secs(10), || client.skill("ballbot", &grid[0]))?;
    // The anchor: a bare get on its own client session of a queryable on the server's session
    // that replies a Ballbot answer's bytes, made beforehand.
    let bytes = serde_json::to_vec(&client.skill("ballbot", &grid[0])?)?;
    let reply = bytes.clone();
    let _bare = server
        .session
        .declare_queryable("bench/bare")
        .callback(move |q| {
            let _ = q.reply("bench/bare", reply.clone()).wait();
        })
        .wait()
        .map_err(|e| e.to_string())?;
    let args = pushoff_proto::net::CommonArgs {
        connect: vec![server.endpoint.clone()],
        mode: Some("client".into()),
        ..pushoff_proto::net::CommonArgs::default()
    };
    let bare_session = args.open()?;
    // The design's anchor is a get with Zenoh's defaults; pushoff's clients ask express (the
    // reply is not held back for batching), so the same get asked express is measured too: the
    // difference to it is what the service itself costs.
    let bare_get = |express: bool| -> Result<usize, Box<dyn std::error::Error>> {
        let replies = bare_session.get("bench/bare").express(express).wait().map_err(|e| e.to_string())?;
        let reply = replies.recv().map_err(|e| e.to_string())?;
        Ok(reply.result().map_err(|_| "an error reply")?.payload().len())
    };
    let start = Instant::now();
    while bare_get(false).is_err() {
        if start.elapsed() > Duration::from_secs(10) {
            return Err("the bare queryable did not answer within 10 s".into());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let n = 3000;
    let (mut bare, mut bare_express) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for k in 0..2 * n {
        let express = k % 2 == 1;
        let t = Instant::now();
        std::hint::black_box(bare_get(express)?);
        let us = t.elapsed().as_secs_f64() * 1e6;
        if express { bare_express.push(us) } else { bare.push(us) }
    }
    bare.sort_by(f64::total_cmp);
    bare_express.sort_by(f64::total_cmp);
    let bare_p50 = percentile(&bare, 0.5);
    let express_p50 = percentile(&bare_express, 0.5);
    println!(
        "anchor: a bare Zenoh get of {} bytes on loopback, {n} gets: p50 {bare_p50:.0} us, p99 {:.0} us; the same asked express (as pushoff's clients ask), {n} gets alternating with those: p50 {express_p50:.0} us, p99 {:.0} us",
        bytes.len(),
        percentile(&bare, 0.99),
        percentile(&bare_express, 0.99)
    );
    println!(
        "skill queries through Zenoh, TCP loopback, 1 client thread (targets: p50 <= 1.1 x the bare get's = {:.0} us, p99 <= 1000 us)",
        1.1 * bare_p50
    );
    let header = [
        "| conditions | queries | p50 (us) | p50 / bare get | p50 / express bare get | p99 (us) | max (us) | queries/s | targets |",
        "|---|---|---|---|---|---|---|---|---|",
    ];
    // The first query of an off-grid condition blends and refits its force (milliseconds).
    let t = Instant::now();
    let fresh = Condition::new(Speed::Walking, 12.5, 52.5)?;
    client.skill("ballbot", &fresh)?;
    println!("first query of a new off-grid condition: {:.0} us", t.elapsed().as_secs_f64() * 1e6);
    for line in header {
        println!("{line}");
    }
    for (name, conditions) in [("on the grid", &grid), ("off the grid (interpolated, cached)", &off)] {
        // Warm up, then measure.
        for c in conditions.iter() {
            client.skill("ballbot", c)?;
        }
        let n = 3000;
        let mut lat = Vec::with_capacity(n);
        let start = Instant::now();
        for k in 0..n {
            let t = Instant::now();
            let a = client.skill(if k % 2 == 0 { "ballbot" } else { "pushbot" }, &conditions[k % conditions.len()])?;
            lat.push(t.elapsed().as_secs_f64() * 1e6);
            std::hint::black_box(a);
        }
        let secs = start.elapsed().as_secs_f64();
        lat.sort_by(f64::total_cmp);
        let (p50, p99) = (percentile(&lat, 0.5), percentile(&lat, 0.99));
        let met = |ok: bool| if ok { "met" } else { "MISSED" };
        println!(
            "| {name} | {n} | {p50:.0} | {:.2} | {:.2} | {p99:.0} | {:.0} | {:.0} | p50 {}, p99 {} |",
            p50 / bare_p50,
            p50 / express_p50,
            lat[lat.len() - 1],
            n as f64 / secs,
            met(p50 <= 1.1 * bare_p50),
            met(p99 <= 1000.0)
        );
    }
    // Trajectories at the default rate (DESIGN.md section 10: p99 <= 2 ms with rate_hz=500).
    let params = pushoff_proto::TrajectoryParams::default();
    let speeds = [pushoff_proto::SpeedQuery::Class(Speed::Walking), pushoff_proto::SpeedQuery::Mps(1.6)];
    for c in &grid {
        client.trajectory("ballbot", speeds[0], c.entry_deg, c.exit_deg, &params)?;
    }
    println!("\ntrajectory queries through Zenoh, rate_hz=500, 1 client thread (target: p99 <= 2000 us)");
    println!("| robot, speed | queries | kept | points | bytes | p50 (us) | p99 (us) | max (us) | p99 target |");
    println!("|---|---|---|---|---|---|---|---|---|");
    // A repeated key is answered with the bytes the server kept (until its robot's answers
    // change); a key asked for the first time is made and encoded: the last row asks each query
    // at a rate of its own (500 Hz plus k millihertz), so that none is kept.
    for (robot, speed, name, fresh) in [
        ("ballbot", speeds[0], "ballbot, walking", false),
        ("pushbot", speeds[1], "pushbot, 1.6 m/s", false),
        ("ballbot", speeds[0], "ballbot, walking, every query new", true),
    ] {
        let n = 1000;
        let mut lat = Vec::with_capacity(n);
        let (mut points, mut bytes) = (0, 0);
        let kept = || server.service.stats.kept.load(std::sync::atomic::Ordering::Relaxed);
        let kept_before = kept();
        for k in 0..n {
            let c = &grid[k % grid.len()];
            let p = if fresh {
                pushoff_proto::TrajectoryParams { rate_hz: params.rate_hz + 1e-3 * (k + 1) as f64, ..params }
            } else {
                params
            };
            let t = Instant::now();
            let tr = client.trajectory(robot, speed, c.entry_deg, c.exit_deg, &p)?;
            lat.push(t.elapsed().as_secs_f64() * 1e6);
            points = tr.points.len();
            bytes = pushoff_proto::Message::to_json(&tr).len();
        }
        lat.sort_by(f64::total_cmp);
        let p99 = percentile(&lat, 0.99);
        println!(
            "| {name} | {n} | {} | {points} | {bytes} | {:.0} | {p99:.0} | {:.0} | {} |",
            kept() - kept_before,
            percentile(&lat, 0.5),
            lat[lat.len() - 1],
            if p99 <= 2000.0 { "met" } else { "MISSED" }
        );
    }
    // The parts that are not Zenoh: making the trajectory, encoding it, decoding it.
    {
        let store = server.service.store.read().map_err(|e| e.to_string())?;
        let n = 300;
        for (robot, speed) in [("ballbot", "walking"), ("pushbot", "1.6")] {
            let (mut make, mut encode, mut decode) = (0.0, 0.0, 0.0);
            for k in 0..n {
                let c = &grid[k % grid.len()];
                let key = format!("pushoff/trajectory/{robot}/{speed}/{}/{}", c.entry_deg, c.exit_deg);
                let t = Instant::now();
                let tr = pushoff_server::trajectory_of_key(&store, "pushoff", &key, "").map_err(|e| e.error)?;
                make += t.elapsed().as_secs_f64();
                let t = Instant::now();
                let bytes = pushoff_proto::Message::to_json(&tr);
                encode += t.elapsed().as_secs_f64();
                let t = Instant::now();
                std::hint::black_box(<pushoff_proto::PushTrajectory as pushoff_proto::Message>::from_json(&bytes)?);
                decode += t.elapsed().as_secs_f64();
            }
            let us = |s: f64| s * 1e6 / n as f64;
            println!(
                "{robot} trajectory ({speed}) without Zenoh: make {:.0} us, JSON encode {:.0} us, decode and validate {:.0} us",
                us(make),
                us(encode),
                us(decode)
            );
        }
    }
    println!();
    // The part that is not Zenoh: answer, encode, decode.
    let n = 3000;
    let start = Instant::now();
    for k in 0..n {
        let store = server.service.store.read().map_err(|e| e.to_string())?;
        let a = pushoff_server::answer_key(
            &store,
            "pushoff",
            &pushoff_proto::keys::skill_key("pushoff", "ballbot", &grid[k % 18]),
        )
        .map_err(|e| e.error)?;
        let bytes = serde_json::to_vec(&a)?;
        std::hint::black_box(<pushoff_proto::SkillAnswer as pushoff_proto::Message>::from_json(&bytes)?);
    }
    println!(
        "without Zenoh (answer, JSON encode and decode of {} bytes): {:.1} us per query",
        serde_json::to_vec(&client.skill("ballbot", &grid[0])?)?.len(),
        start.elapsed().as_secs_f64() * 1e6 / n as f64
    );
    // Throughput with queries in flight from several threads on one client session.
    let threads = 4;
    let per = 2000;
    let start = Instant::now();
    std::thread::scope(|s| {
        for t in 0..threads {
            let (client, grid) = (&client, &grid);
            s.spawn(move || {
                for k in 0..per {
                    let _ = client.skill("ballbot", &grid[(k + t) % grid.len()]);
                }
            });
        }
    });
    let qps = (threads * per) as f64 / start.elapsed().as_secs_f64();
    println!(
        "throughput, {threads} client threads on the grid: {qps:.0} queries/s (target >= 10000: {})",
        if qps >= 10_000.0 { "met" } else { "MISSED" }
    );
    Ok(())
}
