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
    let plural = if workers == 1 { "" } else { "s" };
    outln!("agent {id}: {workers} worker{plural}, server {endpoint}; Ctrl-C to stop");
    let stats = running.stats.clone();
    let running_since = std::time::Instant::now();
    let mut narrator = Narrator::new(0.0);
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        std::thread::sleep(std::time::Duration::from_millis(100));
        if let Some(line) =
            narrator.line(running_since.elapsed().as_secs_f64(), Seen::of(&stats), &endpoint, &args.net.prefix)
        {
            outln!("agent {id}: {line}");
        }
    }
    running.join();
    use std::sync::atomic::Ordering::Relaxed;
    outln!(
        "agent {id}: stopped after {} ({} fetched, {} given up, {})",
        pushoff_proto::count(stats.trials.load(Relaxed), "trial"),
        pushoff_proto::count(stats.robots_fetched.load(Relaxed), "robot"),
        pushoff_proto::count(stats.given_up.load(Relaxed), "trial"),
        pushoff_proto::count(stats.unanswered.load(Relaxed), "unanswered lease request")
    );
    Ok(())
}

/// How long a running agent goes without a trial before it says why, s.
const QUIET_S: f64 = 10.0;
/// How often a working agent says how many trials it has run, s.
const REPORT_EVERY_S: f64 = 60.0;

/// An agent's counters at one moment (what the narrator tells apart: a lease request with no
/// answer at all is what is left when none of these moved).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Seen {
    trials: u64,
    no_work: u64,
    refused: u64,
    finished: bool,
}

impl Seen {
    fn of(stats: &pushoff_sim::agent::AgentStats) -> Seen {
        use std::sync::atomic::Ordering::Relaxed;
        Seen {
            trials: stats.trials.load(Relaxed),
            no_work: stats.no_work.load(Relaxed),
            refused: stats.refused.load(Relaxed),
            finished: stats.finished.load(Relaxed),
        }
    }
}

/// The lines a running agent prints of its work (its clock passed in, s): after [`QUIET_S`]
/// without a trial, why (no answer, nothing to do, every campaign finished, refused), once; that
/// trials come again after that; while it works, its count every [`REPORT_EVERY_S`].
#[derive(Debug)]
struct Narrator {
    /// The counters when the last trial ended (or at the start).
    at_last_trial: Seen,
    last_trial_s: f64,
    quiet_said: bool,
    report_s: f64,
    reported_trials: u64,
}

impl Narrator {
    fn new(now_s: f64) -> Narrator {
        Narrator {
            at_last_trial: Seen::default(),
            last_trial_s: now_s,
            quiet_said: false,
            report_s: now_s,
            reported_trials: 0,
        }
    }

    /// What to print now, if anything.
    fn line(&mut self, now_s: f64, seen: Seen, endpoint: &str, prefix: &str) -> Option<String> {
        if seen.trials != self.at_last_trial.trials {
            let again = self.quiet_said;
            self.at_last_trial = seen;
            self.last_trial_s = now_s;
            self.quiet_said = false;
            if again {
                return Some(format!("running trials again ({} so far)", seen.trials));
            }
        }
        let at = self.at_last_trial;
        if !self.quiet_said && now_s - self.last_trial_s >= QUIET_S {
            self.quiet_said = true;
            let quiet = QUIET_S;
            return Some(if seen.no_work > at.no_work && seen.finished {
                "every campaign of the server has finished: nothing left to run (Ctrl-C to stop)".to_owned()
            } else if seen.no_work > at.no_work {
                format!(
                    "no trial for this agent for {quiet} s: the server's campaigns wait for other agents' \
                     outcomes, or want robots this agent does not run; waiting"
                )
            } else if seen.refused > at.refused {
                "the server refuses this agent's lease requests (the warnings above say why); asking again every 2 s"
                    .to_owned()
            } else {
                format!(
                    "no answer to its lease requests for {quiet} s: is `pushoff-server run` serving at {endpoint} \
                     with prefix {prefix}? (`pushoff-server serve` hands out no trials); asking again every 2 s"
                )
            });
        }
        if seen.trials > self.reported_trials && now_s - self.report_s >= REPORT_EVERY_S {
            let line = format!(
                "{} run ({} in the last {:.0} s)",
                pushoff_proto::count(seen.trials, "trial"),
                seen.trials - self.reported_trials,
                now_s - self.report_s
            );
            self.report_s = now_s;
            self.reported_trials = seen.trials;
            return Some(line);
        }
        None
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // the times compared are the ones the tests passed in
mod tests {
    use super::{Narrator, Seen};

    fn lines(steps: &[(f64, Seen)]) -> Vec<(f64, String)> {
        let mut n = Narrator::new(0.0);
        steps.iter().filter_map(|&(t, s)| n.line(t, s, "tcp/10.0.0.1:7447", "pushoff").map(|l| (t, l))).collect()
    }

    #[test]
    fn a_quiet_agent_says_why_once_and_when_trials_come_again() {
        let none = Seen::default();
        let said = lines(&[(5.0, none), (9.9, none), (10.0, none), (30.0, none)]);
        assert_eq!(said.len(), 1, "{said:?}");
        assert_eq!(said[0].0, 10.0);
        assert!(said[0].1.contains("no answer to its lease requests for 10 s"), "{said:?}");
        assert!(said[0].1.contains("at tcp/10.0.0.1:7447 with prefix pushoff"), "{said:?}");

        let idle = Seen { trials: 3, no_work: 2, ..Seen::default() };
        let done = Seen { no_work: 5, finished: true, ..idle };
        let said =
            lines(&[(1.0, idle), (8.0, Seen { no_work: 3, ..idle }), (11.5, done), (12.0, Seen { trials: 4, ..done })]);
        assert_eq!(said.len(), 2, "{said:?}");
        assert_eq!((said[0].0, said[1].0), (11.5, 12.0));
        assert!(said[0].1.starts_with("every campaign of the server has finished"), "{said:?}");
        assert_eq!(said[1].1, "running trials again (4 so far)");

        let waiting = lines(&[(1.0, idle), (11.0, Seen { no_work: 9, ..idle })]);
        assert!(waiting[0].1.starts_with("no trial for this agent for 10 s"), "{waiting:?}");
        let refused = lines(&[(1.0, idle), (11.0, Seen { refused: 1, ..idle })]);
        assert!(refused[0].1.starts_with("the server refuses"), "{refused:?}");
    }

    #[test]
    fn a_working_agent_says_its_count_every_minute_and_nothing_between() {
        let steps: Vec<(f64, Seen)> =
            (1..=130_u32).map(|s| (f64::from(s), Seen { trials: u64::from(s) * 2, ..Seen::default() })).collect();
        let said = lines(&steps);
        assert_eq!(
            said,
            vec![
                (60.0, "120 trials run (120 in the last 60 s)".to_owned()),
                (120.0, "240 trials run (120 in the last 60 s)".to_owned())
            ]
        );
    }
}
