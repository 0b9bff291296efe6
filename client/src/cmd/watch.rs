//! `pushoff watch` and `pushoff status`: a running server's campaigns, agents and counters.

use std::time::{Duration, Instant};

use pushoff_proto::net::{CommonArgs, NetError, query, zenoh_message};
use pushoff_proto::{CampaignStatus, Message, ServerStatus, SkillAnswer, keys, outln};
use zenoh::Wait;

fn session(net: &CommonArgs) -> anyhow::Result<(zenoh::Session, String)> {
    let net = net.clone().with_defaults("client");
    Ok((net.open()?, net.prefix))
}

/// One line for a published skill.
fn skill_line(a: &SkillAnswer) -> String {
    match &a.theta {
        Some(t) => format!(
            "skill {} {} rev {}: phi {:.1} deg, 1/k {:.6} m/N, c_t {} ({}, {})",
            a.robot,
            a.condition,
            a.revision,
            t.phi_deg,
            t.inv_k,
            t.cost_total.map_or_else(|| "-".to_owned(), |c| format!("{c:.1}")),
            t.source,
            pushoff_proto::count(t.evaluations, "rollout")
        ),
        None => format!("skill {} {} rev {}", a.robot, a.condition, a.revision),
    }
}

/// One line for a campaign status.
fn campaign_line(s: &CampaignStatus) -> String {
    let best = s.best.as_ref().map_or_else(
        || "no outcome yet".to_owned(),
        |b| {
            format!(
                "best c_t {:.1}, e_p {} m at phi {:.1} deg, 1/k {:.6}",
                b.cost_total,
                b.pos_error_m.map_or_else(|| "-".to_owned(), |e| format!("{e:.2}")),
                b.phi_deg,
                b.inv_k
            )
        },
    );
    format!(
        "campaign {}/{}: generation {}, {}/{} rollouts, {best}{}",
        s.robot,
        s.condition,
        s.generation,
        s.evaluations,
        s.max_evaluations,
        if s.done { ", done" } else { "" }
    )
}

/// How often `watch` asks the server's status.
const POLL: Duration = Duration::from_secs(2);
/// How long a status question waits for its answer.
const POLL_TIMEOUT: Duration = Duration::from_millis(1500);
/// Status questions left unanswered in a row before `watch` says the server is gone (one late
/// answer of a busy server is not a stop).
const MISSES_FOR_GONE: u32 = 2;

/// What one status question got.
#[derive(Debug)]
enum Poll {
    /// The server's status.
    Answer(Box<ServerStatus>),
    /// An answer that does not decode (for example a newer server's), with why.
    Unreadable(String),
    /// No answer within [`POLL_TIMEOUT`].
    Silent,
}

/// What `watch` has seen of the server, to say what changed between two status answers.
#[derive(Debug, Default)]
struct Seen {
    /// Some answer ever came.
    ever_up: bool,
    /// The last poll's verdict: up, down, or not asked yet.
    up: Option<bool>,
    /// Polls without an answer since the last answer.
    misses: u32,
    /// Agents alive at the last answer.
    agents: std::collections::BTreeSet<String>,
    /// Agents refused by the audit at the last answer.
    refused: std::collections::BTreeSet<String>,
    /// Every campaign was done at the last answer.
    all_done: bool,
    /// The last unreadable answer's message (said once).
    unreadable: Option<String>,
}

/// The status's first line: campaigns done, rollouts, agents alive (`pushoff status` and
/// `watch` both print it).
fn summary_line(s: &ServerStatus) -> String {
    format!(
        "{} of {} done, {}; {} alive{}{}",
        s.campaigns_done,
        pushoff_proto::count(s.campaigns, "campaign"),
        pushoff_proto::count(s.evaluations, "rollout"),
        pushoff_proto::count(s.agents.len(), "agent"),
        if s.agents.is_empty() { "" } else { ": " },
        s.agents.join(", ")
    )
}

impl Seen {
    /// The lines a poll's result gives, and whether the server has just come up (its campaigns
    /// are then worth printing as they stand). `status_key` names what was asked.
    fn update(&mut self, poll: Poll, status_key: &str) -> (Vec<String>, bool) {
        let mut lines = Vec::new();
        let status = match poll {
            Poll::Silent => {
                self.misses += 1;
                let gone = match self.up {
                    None => true,
                    Some(true) => self.misses >= MISSES_FOR_GONE,
                    Some(false) => false,
                };
                if gone {
                    self.up = Some(false);
                    lines.push(if self.ever_up {
                        format!(
                            "server gone: no answer on {status_key} for {} s (stopped, or the link is down); waiting for it",
                            u64::from(self.misses) * POLL.as_secs()
                        )
                    } else {
                        format!(
                            "nothing answers on {status_key} yet (a `pushoff-server run` does; `pushoff-server serve` runs no campaigns); waiting for it"
                        )
                    });
                }
                return (lines, false);
            }
            // Something answers but says nothing readable (a busy server's refusal, a newer
            // server's message): said once; what was seen of the server stands.
            Poll::Unreadable(why) => {
                self.misses = 0;
                if self.unreadable.as_ref() != Some(&why) {
                    lines.push(format!("{status_key}: {why}"));
                    self.unreadable = Some(why);
                }
                return (lines, false);
            }
            Poll::Answer(s) => {
                self.misses = 0;
                self.unreadable = None;
                s
            }
        };
        let came_up = self.up != Some(true);
        let first = !self.ever_up;
        self.up = Some(true);
        self.ever_up = true;
        let s = status;
        let agents: std::collections::BTreeSet<String> = s.agents.iter().cloned().collect();
        let refused: std::collections::BTreeSet<String> = s.refused_agents.iter().cloned().collect();
        let all_done = s.campaigns > 0 && s.campaigns_done >= s.campaigns;
        if came_up {
            lines.push(format!("server {}: {}", if first { "up" } else { "back" }, summary_line(&s)));
        } else {
            for a in agents.difference(&self.agents) {
                lines.push(format!("agent {a} joined"));
            }
            for a in self.agents.difference(&agents) {
                lines.push(format!("agent {a} left"));
            }
            for a in refused.difference(&self.refused) {
                lines.push(format!("agent {a} refused: the audit caught it"));
            }
            if all_done && !self.all_done {
                lines.push(format!(
                    "all {} done, {}",
                    pushoff_proto::count(s.campaigns, "campaign"),
                    pushoff_proto::count(s.evaluations, "rollout")
                ));
            }
        }
        (self.agents, self.refused, self.all_done) = (agents, refused, all_done);
        (lines, came_up)
    }
}

/// Asks the server's status once.
fn poll_status(session: &zenoh::Session, key: &str) -> Poll {
    let Ok(replies) = query(session, key, POLL_TIMEOUT) else { return Poll::Silent };
    let mut poll = Poll::Silent;
    while let Ok(reply) = replies.recv() {
        if !matches!(poll, Poll::Silent) {
            continue;
        }
        poll = match reply.result() {
            Ok(sample) => match ServerStatus::from_json(&sample.payload().to_bytes()) {
                Ok(s) => Poll::Answer(Box::new(s)),
                Err(e) => Poll::Unreadable(e.to_string()),
            },
            Err(e) => Poll::Unreadable(String::from_utf8_lossy(&e.payload().to_bytes()).into_owned()),
        };
    }
    poll
}

/// Prints, a line each, what a running server publishes (every skill improvement and campaign
/// status) and what its status shows changing (the server coming up, going and coming back,
/// agents joining and leaving, agents the audit refused, every campaign done), for `for_s`
/// seconds or until Ctrl-C. A server that is not up yet is waited for; when it comes up, its
/// campaigns are printed as they stand.
pub fn watch(net: &CommonArgs, for_s: Option<f64>) -> anyhow::Result<()> {
    let net = net.clone().with_defaults("client");
    let prefix = net.prefix.clone();
    let stop = pushoff_proto::cli::stop_on_signals_saying(None);
    let until = for_s.map(|s| Instant::now() + Duration::from_secs_f64(s.clamp(0.0, 3.2e7)));
    let watching = || !stop.load(std::sync::atomic::Ordering::Relaxed) && until.is_none_or(|u| Instant::now() < u);
    outln!(
        "watching {prefix}/skill/** and {prefix}/campaign/** at {} (waiting for the server if it is not up; Ctrl-C to stop)",
        net.connect.join(", ")
    );
    // The session waits for a server that is not up yet; a stop meanwhile ends the watch at once
    // (the connecting thread goes with the process).
    let (opened, session) = std::sync::mpsc::channel();
    std::thread::Builder::new().name("connect".into()).spawn(move || {
        // The receiver is gone only when the watch already stopped.
        let _ = opened.send(net.open_waiting());
    })?;
    let session = loop {
        match session.recv_timeout(Duration::from_millis(100)) {
            Ok(session) => break session?,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) if watching() => {}
            Err(_) => return Ok(()),
        }
    };
    let declare = |key: String| {
        session.declare_subscriber(&key).wait().map_err(|e| NetError::Declare {
            what: "subscriber",
            key,
            message: zenoh_message(&e),
        })
    };
    let skills = declare(keys::skill_key_expr(&prefix))?;
    let campaigns = declare(keys::campaign_key_expr(&prefix))?;
    let status_key = keys::status_key(&prefix);
    let mut seen = Seen::default();
    let mut next_poll = Instant::now();
    while watching() {
        let mut idle = true;
        if Instant::now() >= next_poll {
            next_poll = Instant::now() + POLL;
            let (lines, came_up) = seen.update(poll_status(&session, &status_key), &status_key);
            for line in lines {
                outln!("{line}");
            }
            if came_up {
                // A campaign answer that does not decode is said, as a publication's is below.
                match sorted_campaigns(&session, &prefix, POLL_TIMEOUT) {
                    Ok(campaigns) => campaigns.iter().for_each(|c| outln!("  {}", campaign_line(c))),
                    Err(e) => outln!("{}: {e}", keys::campaign_key_expr(&prefix)),
                }
            }
        }
        while let Ok(Some(sample)) = skills.try_recv() {
            idle = false;
            match SkillAnswer::from_json(&sample.payload().to_bytes()) {
                Ok(a) => outln!("{}", skill_line(&a)),
                Err(e) => outln!("{}: {e}", sample.key_expr()),
            }
        }
        while let Ok(Some(sample)) = campaigns.try_recv() {
            idle = false;
            match CampaignStatus::from_json(&sample.payload().to_bytes()) {
                Ok(s) => outln!("{}", campaign_line(&s)),
                Err(e) => outln!("{}: {e}", sample.key_expr()),
            }
        }
        if idle {
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    Ok(())
}

/// The campaigns a server answers, by robot and condition.
fn sorted_campaigns(session: &zenoh::Session, prefix: &str, timeout: Duration) -> anyhow::Result<Vec<CampaignStatus>> {
    let mut campaigns: Vec<CampaignStatus> = ask_all(session, &keys::campaign_key_expr(prefix), timeout)?;
    campaigns.sort_by(|a, b| (a.robot.as_str(), a.condition.name()).cmp(&(b.robot.as_str(), b.condition.name())));
    Ok(campaigns)
}

/// Every reply to `key` decoded as `M`.
fn ask_all<M: Message>(session: &zenoh::Session, key: &str, timeout: Duration) -> anyhow::Result<Vec<M>> {
    let replies = query(session, key, timeout)?;
    let mut out = Vec::new();
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result() {
            out.push(M::from_json(&sample.payload().to_bytes())?);
        }
    }
    Ok(out)
}

/// The run's campaigns, agents and counters: a table, or with `json` one JSON object
/// `{"server": ServerStatus, "campaigns": [CampaignStatus]}`.
pub fn status(net: &CommonArgs, json: bool, timeout: Duration) -> anyhow::Result<()> {
    let (session, prefix) = session(net)?;
    let server: Vec<ServerStatus> = ask_all(&session, &keys::status_key(&prefix), timeout)?;
    let Some(server) = server.into_iter().next() else {
        anyhow::bail!(
            "{}: no answer within {} ms (is a `pushoff-server run` running and reachable?)",
            keys::status_key(&prefix),
            timeout.as_millis()
        );
    };
    let campaigns = sorted_campaigns(&session, &prefix, timeout)?;
    if json {
        let value = serde_json::json!({ "server": server, "campaigns": campaigns });
        outln!("{}", serde_json::to_string_pretty(&value)?);
        return Ok(());
    }
    let t = &server.trials;
    outln!("{}", summary_line(&server));
    outln!(
        "trials: {} queued, {} leased; {t}; {} lease requests refused",
        server.queued,
        server.leased,
        server.leases_refused
    );
    if !server.refused_agents.is_empty() {
        outln!("refused agents (caught by the audit): {}", server.refused_agents.join(", "));
    }
    for c in &campaigns {
        outln!("  {}", campaign_line(c));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{Poll, Seen};
    use pushoff_proto::ServerStatus;

    const KEY: &str = "pushoff/status";

    fn status(done: u64, agents: &[&str], refused: &[&str]) -> Poll {
        Poll::Answer(Box::new(ServerStatus {
            schema_version: pushoff_proto::SERVER_STATUS_SCHEMA_VERSION,
            campaigns: 2,
            campaigns_done: done,
            evaluations: 10 * done,
            agents: agents.iter().map(|a| (*a).to_owned()).collect(),
            queued: 0,
            leased: 0,
            leased_by_agent: Default::default(),
            trials: Default::default(),
            leases_refused: 0,
            refused_agents: refused.iter().map(|a| (*a).to_owned()).collect(),
            shed: Default::default(),
        }))
    }

    #[test]
    fn watch_says_what_changed_between_two_status_answers() {
        // A busy server's refusal first: said, and the first status read is still "up".
        let mut busy = Seen::default();
        assert_eq!(
            busy.update(Poll::Unreadable("server busy".into()), KEY),
            (vec!["pushoff/status: server busy".to_owned()], false)
        );
        assert_eq!(
            busy.update(status(0, &["a"], &[]), KEY).0,
            ["server up: 0 of 2 campaigns done, 0 rollouts; 1 agent alive: a"]
        );
        let mut seen = Seen::default();
        let (lines, up) = seen.update(Poll::Silent, KEY);
        assert_eq!(
            lines,
            [
                "nothing answers on pushoff/status yet (a `pushoff-server run` does; `pushoff-server serve` runs no campaigns); waiting for it"
            ]
        );
        assert!(!up);
        assert_eq!(seen.update(Poll::Silent, KEY).0, Vec::<String>::new(), "said once");
        let (lines, up) = seen.update(status(0, &["a"], &[]), KEY);
        assert_eq!(lines, ["server up: 0 of 2 campaigns done, 0 rollouts; 1 agent alive: a"]);
        assert!(up);
        let (lines, up) = seen.update(status(1, &["b", "c"], &["a"]), KEY);
        assert_eq!(lines, ["agent b joined", "agent c joined", "agent a left", "agent a refused: the audit caught it"]);
        assert!(!up);
        assert_eq!(seen.update(status(2, &["b", "c"], &["a"]), KEY).0, ["all 2 campaigns done, 20 rollouts"]);
        assert_eq!(seen.update(status(2, &["b", "c"], &["a"]), KEY).0, Vec::<String>::new(), "nothing changed");
        // One late answer is not a stop; two in a row are.
        assert_eq!(seen.update(Poll::Silent, KEY).0, Vec::<String>::new());
        assert_eq!(
            seen.update(Poll::Silent, KEY).0,
            ["server gone: no answer on pushoff/status for 4 s (stopped, or the link is down); waiting for it"]
        );
        assert_eq!(seen.update(Poll::Silent, KEY).0, Vec::<String>::new(), "said once");
        let (lines, up) = seen.update(status(2, &[], &[]), KEY);
        assert_eq!(lines, ["server back: 2 of 2 campaigns done, 20 rollouts; 0 agents alive"]);
        assert!(up);
        let unreadable = || Poll::Unreadable("server status schema_version 9 is newer than this build reads".into());
        assert_eq!(
            seen.update(unreadable(), KEY).0,
            ["pushoff/status: server status schema_version 9 is newer than this build reads"]
        );
        assert_eq!(seen.update(unreadable(), KEY).0, Vec::<String>::new(), "said once");
    }
}
