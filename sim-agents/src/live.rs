//! The live view: the channels of the MCAP logs served as they are logged on a Foxglove WebSocket
//! server (the `foxglove` crate's `websocket` feature; subprotocol `foxglove.sdk.v1`), so that
//! Foxglove (Open connection -> Foxglove WebSocket -> `ws://HOST:PORT`) shows a campaign while it
//! runs. Off unless `--foxglove HOST:PORT` is given.
//!
//! - On an agent ([`LiveView::evaluate`]): its rollouts, on the channels of a rollout log
//!   (`/scene` with the robot links and the wall, `/tf`, `/rollout/hand_paths` with the commanded
//!   and actual hand path, the CoM path and the contact force as an arrow, `/rollout/state` with
//!   the reflex mode, `/rollout/case`, `/rollout/outcome`). A rollout runs tens of times faster
//!   than real time, so the view plays each one it shows in real time, on a thread of its own,
//!   the moment it has run; rollouts that end while one is playing run unseen. The workers only
//!   hand over the trace: the view costs them nothing more.
//! - On the server ([`LiveView::campaign`], [`LiveView::server`]): every campaign's status
//!   (generation, best-so-far, evaluations) on `/campaigns` and on
//!   `/campaign/{robot}/{condition}` (one channel per campaign, to plot its convergence), and the
//!   server's status (agents alive, trial counters) on `/status`.
//!
//! A channel nobody subscribes to costs nothing: messages are encoded only for subscribers.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pushoff_proto::channels::RolloutCaseMessage;
use pushoff_proto::{CampaignStatus, ConditionSkill, RolloutOutcome, ServerStatus};

use crate::costs::TraceSample;
use crate::mcap_log::{RolloutChannels, named};
use crate::robot::Robot;
use crate::rollout::{EvaluateOptions, SkillParams};

/// Topic of every campaign's status in the live view.
pub const TOPIC_CAMPAIGNS: &str = "/campaigns";
/// Topic of the server's status in the live view.
pub const TOPIC_STATUS: &str = "/status";
/// Schema name of campaign status channels.
pub const SCHEMA_CAMPAIGN_STATUS: &str = "pushoff.CampaignStatus";
/// Schema name of the server status channel.
pub const SCHEMA_SERVER_STATUS: &str = "pushoff.ServerStatus";

/// Why the live view cannot start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// `--foxglove` is not HOST:PORT.
    #[error("--foxglove {given:?}: expected HOST:PORT, e.g. 127.0.0.1:8765")]
    Address {
        /// What was given.
        given: String,
    },
    /// The WebSocket server did not start (the port taken, the host not this machine's).
    #[error("the Foxglove WebSocket server on {address}: {why}")]
    Start {
        /// HOST:PORT.
        address: String,
        /// The server's error.
        why: String,
    },
}

/// A rollout handed to the player.
struct Replay {
    robot: Robot,
    label: String,
    outcome: RolloutOutcome,
    trace: Vec<TraceSample>,
}

/// A running live view: a Foxglove WebSocket server and the channels on it.
pub struct LiveView {
    host: String,
    ctx: Arc<foxglove::Context>,
    /// Taken when the view closes (on drop).
    server: Option<foxglove::WebSocketServerHandle>,
    port: u16,
    player: Mutex<std::sync::mpsc::SyncSender<Replay>>,
    playing: Arc<AtomicBool>,
    campaigns: foxglove::Channel<CampaignStatus>,
    per_campaign: Mutex<BTreeMap<String, foxglove::Channel<CampaignStatus>>>,
    status: foxglove::Channel<ServerStatus>,
}

impl std::fmt::Debug for LiveView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveView").field("port", &self.port()).finish_non_exhaustive()
    }
}

/// Plays rollouts on `channels` in real time, one after another, clearing `playing` after each.
fn play(channels: &RolloutChannels, replays: std::sync::mpsc::Receiver<Replay>, playing: &AtomicBool) {
    for r in replays {
        let case = RolloutCaseMessage { index: 0, case: r.label.clone(), start_s: 0.0, outcome: r.outcome.clone() };
        channels.case(&case, None);
        let start = Instant::now();
        let t0 = r.trace.first().map_or(0.0, |s| s.t_s);
        for (i, s) in r.trace.iter().enumerate() {
            if !s.link_poses.is_empty() {
                // Paced by the frames of the scene (about 60 a second of simulated time).
                let due = Duration::from_secs_f64((s.t_s - t0).max(0.0));
                if let Some(wait) = due.checked_sub(start.elapsed()) {
                    std::thread::sleep(wait);
                }
            }
            channels.sample(&r.robot, &r.trace, i, None);
        }
        channels.outcome(&r.outcome, None);
        playing.store(false, Ordering::Release);
    }
}

/// How long a closing view waits for its viewers to see the close.
const CLOSE_WAIT: Duration = Duration::from_secs(1);

impl Drop for LiveView {
    /// Closes the WebSocket server gracefully: every viewer gets a close frame (Foxglove shows
    /// the connection ended, not a network error), waiting at most `CLOSE_WAIT` (1 s).
    fn drop(&mut self) {
        let Some(server) = self.server.take() else { return };
        let shutdown = server.stop();
        let (done, wait) = std::sync::mpsc::channel();
        let closing = std::thread::Builder::new().name("live-view-close".into()).spawn(move || {
            shutdown.wait_blocking();
            done.send(()).ok();
        });
        if closing.is_ok() {
            wait.recv_timeout(CLOSE_WAIT).ok();
        }
    }
}

impl LiveView {
    /// Starts a Foxglove WebSocket server on `address` (`HOST:PORT`; port 0 picks a free one,
    /// [`LiveView::port`] says which), named `name` in Foxglove.
    pub fn start(address: &str, name: &str) -> Result<LiveView, LiveError> {
        let bad = || LiveError::Address { given: address.to_owned() };
        let (host, port) = address.rsplit_once(':').ok_or_else(bad)?;
        let port: u16 = port.parse().map_err(|_| bad())?;
        let host = host.trim_start_matches('[').trim_end_matches(']');
        if host.is_empty() {
            return Err(bad());
        }
        let ctx = foxglove::Context::new();
        let server = foxglove::WebSocketServer::new()
            .name(name)
            .bind(host, port)
            .context(&ctx)
            .start_blocking()
            .map_err(|e| LiveError::Start { address: address.to_owned(), why: e.to_string() })?;
        let (send, receive) = std::sync::mpsc::sync_channel(1);
        let playing = Arc::new(AtomicBool::new(false));
        let (channels, flag) = (RolloutChannels::new(&ctx), playing.clone());
        std::thread::Builder::new()
            .name("live-view".into())
            .spawn(move || play(&channels, receive, &flag))
            .map_err(|e| LiveError::Start { address: address.to_owned(), why: format!("no player thread: {e}") })?;
        Ok(LiveView {
            host: host.to_owned(),
            player: Mutex::new(send),
            playing,
            campaigns: named::<CampaignStatus>(&ctx, TOPIC_CAMPAIGNS, SCHEMA_CAMPAIGN_STATUS),
            per_campaign: Mutex::default(),
            status: named::<ServerStatus>(&ctx, TOPIC_STATUS, SCHEMA_SERVER_STATUS),
            ctx,
            port: server.port(),
            server: Some(server),
        })
    }

    /// The port the WebSocket server listens on.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// What to open in Foxglove: `ws://HOST:PORT` (the port the server took).
    pub fn url(&self) -> String {
        let host = if self.host.contains(':') { format!("[{}]", self.host) } else { self.host.clone() };
        format!("ws://{host}:{}", self.port())
    }

    /// [`crate::evaluate`] and, unless another rollout is playing, hands the rollout to the view,
    /// which plays it in real time; `label` names it on `/rollout/case`. The outcome is that of
    /// [`crate::evaluate`]: the view only watches (and keeps the trace only when it will play it).
    pub fn evaluate(&self, robot: &Robot, skill: &ConditionSkill, params: SkillParams, label: &str) -> RolloutOutcome {
        if self.playing.swap(true, Ordering::AcqRel) {
            return crate::evaluate(robot, skill, params, EvaluateOptions::default());
        }
        let mut trace = Vec::new();
        let mut keep = |s: &TraceSample| trace.push(s.clone());
        let outcome = crate::evaluate(
            robot,
            skill,
            params,
            EvaluateOptions { observer: Some(&mut keep), ..EvaluateOptions::default() },
        );
        let replay = Replay { robot: robot.clone(), label: label.to_owned(), outcome: outcome.clone(), trace };
        let sent = self.player.lock().is_ok_and(|p| p.try_send(replay).is_ok());
        if !sent {
            self.playing.store(false, Ordering::Release);
        }
        outcome
    }

    /// A campaign's status, on `/campaigns` and `/campaign/{robot}/{condition}`.
    pub fn campaign(&self, status: &CampaignStatus) {
        self.campaigns.log(status);
        let topic = format!("/campaign/{}/{}", status.robot, status.condition);
        let mut per = self.per_campaign.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let ch = per
            .entry(topic.clone())
            .or_insert_with(|| named::<CampaignStatus>(&self.ctx, &topic, SCHEMA_CAMPAIGN_STATUS));
        ch.log(status);
    }

    /// The server's status (agents alive, trial counters), on `/status`.
    pub fn server(&self, status: &ServerStatus) {
        self.status.log(status);
    }
}
