//! `serve` and `schemas`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context as _;
use pushoff_proto::net::CommonArgs;
use pushoff_proto::{CampaignsFile, Message, outln};
use pushoff_server::{SkillStore, serve_skills};
use pushoff_sim::Robot;

use super::*;

/// What `serve` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct ServeArgs {
    #[command(flatten)]
    pub(crate) net: CommonArgs,
    #[command(flatten)]
    pub(crate) inputs: Inputs,
    /// campaigns.json of an `optimize` run, whose best thetas are served.
    #[arg(long)]
    pub(crate) campaigns: Option<PathBuf>,
    /// Stop after this many seconds (default: serve until killed).
    #[arg(long)]
    pub(crate) for_s: Option<f64>,
    /// Queries answered per second at most, over all clients; beyond it a query is answered
    /// `server busy` (counted).
    #[arg(long, default_value_t = pushoff_proto::DEFAULT_MAX_QUERIES_PER_S, value_parser = clap::value_parser!(u32).range(1..))]
    pub(crate) max_queries_per_s: u32,
}

/// What `schemas` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct SchemasArgs {
    /// Output folder.
    #[arg(long)]
    pub(crate) out: PathBuf,
}

/// `--for-s`: a finite, non-negative number of seconds, at most a year.
pub(crate) fn serve_duration(for_s: Option<f64>) -> anyhow::Result<Option<Duration>> {
    let Some(s) = for_s else { return Ok(None) };
    anyhow::ensure!(
        s.is_finite() && (0.0..=3.2e7).contains(&s),
        "--for-s {s}: expected a number of seconds from 0 to 3.2e7 (a year); leave it out to serve until stopped"
    );
    Ok(Some(Duration::from_secs_f64(s)))
}

pub(crate) fn read_campaigns(path: &Path) -> anyhow::Result<CampaignsFile> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    CampaignsFile::from_json(&bytes).with_context(|| path.display().to_string())
}

pub(crate) fn serve(args: ServeArgs) -> anyhow::Result<()> {
    let ServeArgs { net, inputs, campaigns, for_s, max_queries_per_s } = args;
    let duration = serve_duration(for_s)?;
    let Loaded { robots, library, .. } = load(&inputs)?;
    let summaries: Vec<_> = robots.iter().map(Robot::summary).collect();
    let mut store = SkillStore::new(library, &summaries);
    if let Some(path) = campaigns {
        let file = read_campaigns(&path)?;
        // Thetas tuned on a robot's files serve that robot only: one edited since is another.
        for (spec, robot) in inputs.robots.iter().zip(&robots) {
            let Some(ran) = file.robot_hashes.get(&robot.config.name) else { continue };
            let now = pushoff_proto::RobotFiles::hash_of(&robot.toml_text, &robot.urdf_text);
            anyhow::ensure!(
                *ran == now,
                "{}: its campaigns of {} ran on robot files of hash {ran}, and robot {} hashes {now} (the robot changed since): run its campaigns again, or give the files they ran on",
                path.display(),
                robot.config.name,
                spec.trim()
            );
        }
        let n = store.apply_campaigns(&file.campaigns).with_context(|| path.display().to_string())?;
        outln!("serve: {n} optimised thetas from {}", path.display());
    }
    let net = net.with_defaults("router");
    let session = net.open()?;
    let names = store.robots().join(", ");
    let store = std::sync::Arc::new(std::sync::RwLock::new(store));
    let limit = std::sync::Arc::new(pushoff_server::limits::Limiter::new(max_queries_per_s));
    let service = serve_skills(&session, store.clone(), &net.prefix, limit)?;
    outln!(
        "serve: skills of {names} on {}/skill/ROBOT/SPEED/ENTRY/EXIT, listening on {}",
        net.prefix,
        if net.listen.is_empty() { "the configured endpoints".to_owned() } else { net.listen.join(", ") }
    );
    match duration {
        Some(d) => std::thread::sleep(d),
        None => loop {
            std::thread::sleep(Duration::from_secs(3600));
        },
    }
    use std::sync::atomic::Ordering;
    outln!(
        "serve: answered {} queries, refused {}",
        service.stats.answered.load(Ordering::Relaxed),
        service.stats.refused.load(Ordering::Relaxed)
    );
    outln!("serve: answered {} trajectory queries", service.stats.trajectories.load(Ordering::Relaxed));
    if service.queries.shed() > 0 {
        outln!(
            "serve: {} queries answered busy (more than {} per second)",
            service.queries.shed(),
            service.queries.rate_per_s()
        );
    }
    Ok(())
}

pub(crate) fn write_schemas(out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let schemas = [
        ("skill_answer", <pushoff_proto::SkillAnswer as Message>::schema()),
        ("push_trajectory", <pushoff_proto::PushTrajectory as Message>::schema()),
        ("error_answer", <pushoff_proto::ErrorAnswer as Message>::schema()),
        ("campaign_status", <pushoff_proto::CampaignStatus as Message>::schema()),
        ("rollout_outcome", <pushoff_proto::RolloutOutcome as Message>::schema()),
        ("skill_library", <pushoff_proto::SkillLibrary as Message>::schema()),
        ("campaigns_file", <pushoff_proto::CampaignsFile as Message>::schema()),
        ("lease_request", <pushoff_proto::LeaseRequest as Message>::schema()),
        ("lease_reply", <pushoff_proto::LeaseReply as Message>::schema()),
        ("trial_outcome", <pushoff_proto::TrialOutcome as Message>::schema()),
        ("robot_files", <pushoff_proto::RobotFiles as Message>::schema()),
        ("server_status", <pushoff_proto::ServerStatus as Message>::schema()),
        ("run_summary", <pushoff_proto::RunSummary as Message>::schema()),
        ("state_snapshot", <pushoff_proto::snapshot::StateSnapshot as Message>::schema()),
        // Not a message: what a robot TOML may say, for an editor or a validator.
        ("robot_toml", pushoff_sim::robot_toml_schema()),
    ];
    for (name, schema) in &schemas {
        let path = out.join(format!("{name}.schema.json"));
        std::fs::write(&path, serde_json::to_string_pretty(schema)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    outln!("schemas: {} JSON Schemas -> {}", schemas.len(), out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn for_s_refuses_what_a_duration_cannot_hold() {
        for bad in [f64::INFINITY, f64::NAN, -1.0, 1e300] {
            assert!(serve_duration(Some(bad)).unwrap_err().to_string().contains("--for-s"), "{bad}");
        }
        assert_eq!(serve_duration(Some(1.5)).unwrap(), Some(Duration::from_millis(1500)));
    }
}
