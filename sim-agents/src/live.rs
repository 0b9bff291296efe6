//! The live view: the channels of the MCAP logs served as they are logged on a Foxglove WebSocket
//! server (the `foxglove` crate's `websocket` feature; subprotocol `foxglove.sdk.v1`), so that
//! Foxglove (Open connection -> Foxglove WebSocket -> `ws://HOST:PORT`) shows a campaign while it
//! runs. Off unless `--foxglove HOST:PORT` is given.
//!
//! - On an agent ([`LiveView::rollout`]): each rollout as it runs, on the channels of a rollout
//!   log (`/scene` with the robot links and the wall, `/tf`, `/rollout/hand_paths` with the
//!   commanded and actual hand path, the CoM path and the contact force as an arrow,
//!   `/rollout/state` with the reflex mode, `/rollout/case`, `/rollout/outcome`); one rollout at a
//!   time, so that the workers of an agent do not draw over each other (the others run unseen).
//! - On the server ([`LiveView::campaign`], [`LiveView::server`]): every campaign's status
//!   (generation, best-so-far, evaluations) on `/campaigns` and on
//!   `/campaign/{robot}/{condition}` (one channel per campaign, to plot its convergence), and the
//!   server's status (agents alive, trial counters) on `/status`.
//!
//! A channel nobody subscribes to costs nothing: messages are encoded only for subscribers.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use pushoff_proto::channels::RolloutCaseMessage;
use pushoff_proto::{CampaignStatus, ConditionSkill, RolloutOutcome, ServerStatus};

use crate::costs::TraceSample;
use crate::mcap_log::{RolloutChannels, named};
use crate::robot::Robot;
use crate::rollout::{RolloutError, rollout_observed};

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

/// A running live view: a Foxglove WebSocket server and the channels on it.
pub struct LiveView {
    ctx: Arc<foxglove::Context>,
    server: foxglove::WebSocketServerHandle,
    rollouts: Mutex<RolloutChannels>,
    campaigns: foxglove::Channel<CampaignStatus>,
    per_campaign: Mutex<BTreeMap<String, foxglove::Channel<CampaignStatus>>>,
    status: foxglove::Channel<ServerStatus>,
}

impl std::fmt::Debug for LiveView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveView").field("port", &self.port()).finish_non_exhaustive()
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
        Ok(LiveView {
            rollouts: Mutex::new(RolloutChannels::new(&ctx)),
            campaigns: named::<CampaignStatus>(&ctx, TOPIC_CAMPAIGNS, SCHEMA_CAMPAIGN_STATUS),
            per_campaign: Mutex::default(),
            status: named::<ServerStatus>(&ctx, TOPIC_STATUS, SCHEMA_SERVER_STATUS),
            ctx,
            server,
        })
    }

    /// The port the WebSocket server listens on.
    pub fn port(&self) -> u16 {
        self.server.port()
    }

    /// Runs [`crate::rollout`] and, unless another rollout is being shown, streams it on the
    /// rollout channels as it runs; `label` names it on `/rollout/case`. The outcome and trace
    /// are those of [`crate::rollout`]: the view only watches.
    pub fn rollout(
        &self,
        robot: &Robot,
        skill: &ConditionSkill,
        (phi_deg, inv_k): (f64, f64),
        label: &str,
    ) -> Result<(RolloutOutcome, Vec<TraceSample>), RolloutError> {
        let Ok(channels) = self.rollouts.try_lock() else {
            return crate::rollout(robot, skill, phi_deg, inv_k);
        };
        let mut show = |trace: &[TraceSample]| channels.sample(robot, trace, trace.len() - 1, None);
        let result = rollout_observed(robot, skill, phi_deg, inv_k, Some(&mut show));
        if let Ok((outcome, _)) = &result {
            let case = RolloutCaseMessage { index: 0, case: label.to_owned(), start_s: 0.0, outcome: outcome.clone() };
            channels.case(&case, None);
            channels.outcome(outcome, None);
        }
        result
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
