//! `run`: a sim agent of a pushoff server.

use pushoff_proto::outln;
use pushoff_sim::shipped;

pub(crate) fn agent(
    net: pushoff_proto::net::CommonArgs,
    robots: &[String],
    workers: Option<usize>,
    id: Option<String>,
    foxglove: Option<&str>,
) -> anyhow::Result<()> {
    use pushoff_sim::agent::{AgentOptions, default_agent_id, start_agent};
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let workers = workers.unwrap_or(cores);
    anyhow::ensure!((1..=4 * cores).contains(&workers), "--workers {workers}: expected 1 to {}", 4 * cores);
    let mut local: Vec<pushoff_sim::Robot> =
        shipped::NAMES.iter().map(|n| shipped::robot(n)).collect::<Result<_, _>>()?;
    let mut names = Vec::new();
    for spec in robots {
        let robot = shipped::robot(spec)?;
        names.push(robot.config.name.clone());
        local.retain(|r| r.config.name != robot.config.name);
        local.push(robot);
    }
    let id = id.unwrap_or_else(default_agent_id);
    let stop = pushoff_proto::cli::stop_on_signals();
    let endpoint = net.clone().with_defaults("client").connect.join(", ");
    let live = match foxglove {
        Some(address) => {
            let view = pushoff_sim::LiveView::start(address, &format!("pushoff-agent {id}"))?;
            outln!("agent {id}: live view on {} (Foxglove: open a Foxglove WebSocket connection)", view.url());
            Some(std::sync::Arc::new(view))
        }
        None => None,
    };
    let running = start_agent(
        AgentOptions { net, id: id.clone(), robots: names, workers, local, live, approaches: Default::default() },
        stop.clone(),
    )?;
    outln!("agent {id}: {workers} workers, server {endpoint}; Ctrl-C to stop");
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let stats = running.stats.clone();
    running.join();
    use std::sync::atomic::Ordering::Relaxed;
    outln!(
        "agent {id}: stopped after {} trials ({} robots fetched, {} trials given up, {} unanswered lease requests)",
        stats.trials.load(Relaxed),
        stats.robots_fetched.load(Relaxed),
        stats.given_up.load(Relaxed),
        stats.unanswered.load(Relaxed)
    );
    Ok(())
}
