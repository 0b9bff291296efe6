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
            "skill {} {} rev {}: phi {:.1} deg, 1/k {:.6} m/N, c_t {} ({}, {} rollouts)",
            a.robot,
            a.condition,
            a.revision,
            t.phi_deg,
            t.inv_k,
            t.cost_total.map_or_else(|| "-".to_owned(), |c| format!("{c:.1}")),
            t.source,
            t.evaluations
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

/// Prints every skill improvement and campaign status published, a line each, for `for_s`
/// seconds (or until Ctrl-C).
pub fn watch(net: &CommonArgs, for_s: Option<f64>) -> anyhow::Result<()> {
    let (session, prefix) = session(net)?;
    let declare = |key: String| {
        session.declare_subscriber(&key).wait().map_err(|e| NetError::Declare {
            what: "subscriber",
            key,
            message: zenoh_message(&e),
        })
    };
    let skills = declare(keys::skill_key_expr(&prefix))?;
    let campaigns = declare(keys::campaign_key_expr(&prefix))?;
    let stop = pushoff_proto::cli::stop_on_signals();
    let until = for_s.map(|s| Instant::now() + Duration::from_secs_f64(s.clamp(0.0, 3.2e7)));
    outln!("watching {prefix}/skill/** and {prefix}/campaign/** (Ctrl-C to stop)");
    while !stop.load(std::sync::atomic::Ordering::Relaxed) && until.is_none_or(|u| Instant::now() < u) {
        let mut idle = true;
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
    let mut campaigns: Vec<CampaignStatus> = ask_all(&session, &keys::campaign_key_expr(&prefix), timeout)?;
    campaigns.sort_by(|a, b| (a.robot.as_str(), a.condition.name()).cmp(&(b.robot.as_str(), b.condition.name())));
    if json {
        let value = serde_json::json!({ "server": server, "campaigns": campaigns });
        outln!("{}", serde_json::to_string_pretty(&value)?);
        return Ok(());
    }
    let t = &server.trials;
    outln!(
        "{} of {} done, {}; {} alive: {}",
        server.campaigns_done,
        pushoff_proto::count(server.campaigns, "campaign"),
        pushoff_proto::count(server.evaluations, "rollout"),
        pushoff_proto::count(server.agents.len(), "agent"),
        server.agents.join(", ")
    );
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
