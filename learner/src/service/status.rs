//! [`StatusReport`]: what a running learner shows (the CLI serves it as a
//! query), kept on a [`StatusBoard`] that other threads read or wait on.

use super::accounting::{Counters, RunState};
use super::core::LagStats;
use serde::Serialize;
use std::path::Path;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// Where the learner is in its life.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Building the policy, opening transports.
    #[default]
    Starting,
    Training,
    /// Stopped training (target, update limit or shutdown); accounting
    /// the chunks still arriving.
    Draining,
    /// Evaluating the final policy (`eval_episodes`).
    Evaluating,
    Done,
}

/// One actor run as the learner sees it.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ActorStatus {
    pub actor_id: u32,
    /// Hex, as in logs.
    pub run_id: String,
    pub superseded: bool,
    pub finished: bool,
    pub hostname: String,
    pub envs: u32,
    pub steps_per_s: f32,
    pub policy_version: u64,
    /// What the actor says it sent (its heartbeats' count).
    pub chunks_sent: u64,
    /// Chunks of the run taken in order (applied, pending or rejected).
    pub chunks_received: u64,
    /// Sent and not (yet) accounted.
    pub unaccounted: u64,
    pub applied: u64,
    pub rss_bytes: u64,
    /// Seconds since the run's last accepted message (a run restored from
    /// a checkpoint counts as seen when it was loaded).
    pub last_seen_s: f64,
}

impl ActorStatus {
    /// `clock_s`: the core's clock now.
    pub(super) fn new(r: &RunState, clock_s: f64) -> Self {
        ActorStatus {
            actor_id: r.actor_id,
            run_id: format!("{:016x}", r.run_id),
            superseded: r.superseded,
            finished: r.finished,
            hostname: r.hostname.clone(),
            envs: r.envs,
            steps_per_s: r.steps_per_s,
            policy_version: r.policy_version,
            chunks_sent: r.chunks_sent,
            chunks_received: r.accounted(),
            unaccounted: r.unaccounted(),
            applied: r.applied,
            rss_bytes: r.rss_bytes,
            last_seen_s: (clock_s - r.last_seen_s).max(0.0),
        }
    }
}

/// The learner's state for humans and dashboards.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StatusReport {
    pub phase: Phase,
    /// Hex.
    pub learner_run_id: String,
    pub policy_version: u64,
    /// Mean return of the last 100 verified episodes (recomputed by the
    /// learner from the chunks; `None` before the first).
    pub mean_return: Option<f64>,
    pub episodes_in_window: usize,
    /// Lag of the last update's batch.
    pub lag: LagStats,
    pub counters: Counters,
    /// Decoded messages waiting in the queue.
    pub queue_depth: usize,
    /// Samples applied per second over the last update interval.
    pub samples_per_s: f64,
    /// Actor ids and runs held (bounded by `max_actors`,
    /// `max_runs_per_actor`); runs let go are in `counters.retired`.
    pub actors_held: usize,
    pub runs_held: usize,
    /// The held runs.
    pub actors: Vec<ActorStatus>,
}

impl StatusReport {
    /// Writes the report as pretty JSON to `path` through a temporary file
    /// and a rename, so a reader never sees half a file.
    pub fn write_json(&self, path: &Path) -> std::io::Result<()> {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let text = serde_json::to_string_pretty(self).expect("plain data serialises");
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, path)
    }
}

/// A shared, waitable [`StatusReport`].
#[derive(Clone, Debug, Default)]
pub struct StatusBoard {
    inner: Arc<(Mutex<StatusReport>, Condvar)>,
}

impl StatusBoard {
    pub fn new() -> Self {
        Self::default()
    }
    /// A copy of the current report.
    pub fn get(&self) -> StatusReport {
        self.inner
            .0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }
    pub(super) fn set(&self, report: StatusReport) {
        let (m, cv) = &*self.inner;
        *m.lock().unwrap_or_else(|e| e.into_inner()) = report;
        cv.notify_all();
    }
    /// Waits up to `timeout` until `pred` holds for the report; returns
    /// the report that satisfied it, or `None` on timeout.
    pub fn wait_until(
        &self,
        timeout: Duration,
        mut pred: impl FnMut(&StatusReport) -> bool,
    ) -> Option<StatusReport> {
        let (m, cv) = &*self.inner;
        let deadline = Instant::now() + timeout;
        let mut g = m.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            if pred(&g) {
                return Some(g.clone());
            }
            let now = Instant::now();
            if now >= deadline {
                return None;
            }
            g = cv
                .wait_timeout(g, deadline - now)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
    }
}
