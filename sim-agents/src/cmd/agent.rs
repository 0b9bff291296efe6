//! `run`: a sim agent of a pushoff server.

use pushoff_proto::outln;
use pushoff_sim::shipped;

/// What `run` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct AgentArgs {
    #[command(flatten)]
    pub(crate) net: pushoff_proto::net::CommonArgs,
    /// Robots to run, comma separated: shipped names or robot TOML paths (default: any the
    /// server has; robots this agent lacks are fetched from it).
    #[arg(long, value_delimiter = ',')]
    pub(crate) robots: Vec<String>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub(crate) workers: Option<usize>,
    /// This agent's id (default: host name and process id).
    #[arg(long)]
    pub(crate) id: Option<String>,
    /// Show each rollout as it runs on a Foxglove WebSocket server at HOST:PORT (open
    /// ws://HOST:PORT in Foxglove); off by default.
    #[arg(long)]
    pub(crate) foxglove: Option<String>,
}

pub(crate) fn agent(args: &AgentArgs) -> anyhow::Result<()> {
    let AgentArgs { net, robots, workers, id, foxglove } = args;
    let (net, workers, id, foxglove) = (net.clone(), *workers, id.clone(), foxglove.as_deref());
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
    // The session waits for a server that is not up yet; a stop meanwhile has nothing in hand to
    // finish, so it ends the agent at once (the connecting thread goes with the process).
    outln!("agent {id}: connecting to {endpoint} (waiting for the server if it is not up; Ctrl-C to stop)");
    let (started, connected) = std::sync::mpsc::channel();
    let options =
        AgentOptions { net, id: id.clone(), robots: names, workers, local, live, approaches: Default::default() };
    let stop_flag = stop.clone();
    std::thread::Builder::new().name("connect".into()).spawn(move || {
        // The receiver is gone only when the agent already stopped.
        let _ = started.send(start_agent(options, stop_flag));
    })?;
    let running = loop {
        match connected.recv_timeout(std::time::Duration::from_millis(100)) {
            Ok(running) => break running?,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) if stop.load(std::sync::atomic::Ordering::Relaxed) => {
                outln!("agent {id}: stopped before the server answered (no trial in hand)");
                return Ok(());
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => anyhow::bail!("the agent's session was not opened"),
        }
    };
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
