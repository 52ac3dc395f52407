//! [`run`]: the actor loop.
//!
//! ```text
//! run id ← OS entropy
//! wait for the first snapshot; build the envs from the task spec it
//! carries (refusing it if the actor insists on another spec); Hello ─▶ control
//! loop: newest snapshot? (one chunk per snapshot received plus
//!       `chunks_ahead`; else wait up to `policy_wait_ms` for one) ─▶ collect T steps ─▶ encode the chunk into the
//!       publisher's buffer ─▶ (backpressure: retry; closed / I/O: reopen
//!       the transport and retry the same chunk) ─▶ heartbeat each period
//! final heartbeat (`last`) on a graceful stop
//! ```
//!
//! Crash-only: nothing is written to disk; a restart is a new run id, and
//! the learner drops whatever the previous run left queued.

use super::config::{ActorConfig, ActorConfigError};
use crate::league::LeagueLink;
use crate::worker::{RolloutWorker, WorkerError};
use std::sync::Arc;
use std::time::{Duration, Instant};
use striker_proto::codec::{Encode, Message, decode};
use striker_proto::transport::{Channel, Publisher, Subscriber, Transport, TransportError};
use striker_proto::{Heartbeat, Hello, PolicySnapshot, Shutdown};
use striker_tasks::policy::{SnapshotError, snapshot_task};
use striker_tasks::{TaskError, TaskRegistry, TaskSpec};

/// Why an actor stopped with an error (a restart is always safe).
#[derive(Debug, thiserror::Error)]
pub enum ActorError {
    #[error(transparent)]
    Config(#[from] ActorConfigError),
    #[error("actor {actor_id}: {source}")]
    Worker {
        actor_id: u32,
        #[source]
        source: WorkerError,
    },
    #[error("actor {actor_id}: the learner's snapshot v{version}: {source}")]
    Snapshot {
        actor_id: u32,
        version: u64,
        #[source]
        source: SnapshotError,
    },
    #[error("actor {actor_id}: the learner's task: {source}")]
    Task {
        actor_id: u32,
        #[source]
        source: TaskError,
    },
    #[error(
        "actor {actor_id}: the learner trains `{learner}` (spec {learner_hash:016x}), this actor insists on `{ours}` (spec {our_hash:016x}); refusing to train on another task, config or engine"
    )]
    TaskMismatch {
        actor_id: u32,
        learner: String,
        learner_hash: u64,
        ours: String,
        our_hash: u64,
    },
    #[error(
        "actor {actor_id}: the learner's task `{task}` has league opponents: start the actor with a league server (--league ENDPOINT)"
    )]
    NeedsLeague { actor_id: u32, task: String },
    #[error("actor {actor_id}: {source}")]
    Transport {
        actor_id: u32,
        #[source]
        source: TransportError,
    },
}

/// Why the loop ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ActorStop {
    Shutdown,
    MaxChunks,
}

/// A finished actor run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ActorReport {
    pub actor_id: u32,
    pub run_id: u64,
    pub stop: ActorStop,
    /// Chunks published (the learner's `sent`).
    pub chunks_sent: u64,
    pub env_steps: u64,
    /// The policy version in use at the end (`None`: no snapshot came).
    pub policy_version: Option<u64>,
    /// Snapshots taken in and refused (undecodable or not fitting the envs).
    pub snapshots: u64,
    pub bad_snapshots: u64,
    /// Publishes that met a full receiver and were retried.
    pub backpressure_retries: u64,
    /// Times the transport's publishers/subscribers were reopened.
    pub reconnects: u64,
    /// Waits for a newer snapshot (pacing, see `chunks_ahead`), and how
    /// many of them ran out (`policy_wait_ms`).
    pub policy_waits: u64,
    pub policy_wait_timeouts: u64,
    pub heartbeats: u64,
    /// The final heartbeat (`last`) was published.
    pub said_goodbye: bool,
    pub wall_s: f64,
}

/// The actor's publishers and policy subscriber on one transport.
struct Conn {
    traj: Box<dyn Publisher>,
    control: Box<dyn Publisher>,
    policy: Box<dyn Subscriber>,
}

impl Conn {
    fn open(t: &dyn Transport, actor_id: u32) -> Result<Self, TransportError> {
        Ok(Conn {
            traj: t.publisher(Channel::Trajectory, Some(actor_id))?,
            control: t.publisher(Channel::Control, Some(actor_id))?,
            policy: t.subscriber(Channel::Policy)?,
        })
    }
}

/// Does a failure call for reopening the transport (vs. retrying or giving up)?
fn lost_connection(e: &TransportError) -> bool {
    matches!(
        e,
        TransportError::Closed { .. } | TransportError::Io { .. } | TransportError::Open { .. }
    )
}

struct Actor<'a> {
    config: ActorConfig,
    transport: Arc<dyn Transport>,
    shutdown: &'a Shutdown,
    conn: Option<Conn>,
    /// Built from the task spec of the first snapshot.
    worker: Option<RolloutWorker>,
    /// The spec the envs were built from.
    spec: Option<TaskSpec>,
    /// The spec the actor insists on (`config.task`), if any.
    insisted: Option<TaskSpec>,
    registry: TaskRegistry,
    report: ActorReport,
    last_beat: Instant,
    last_beat_steps: u64,
    /// Chunks the actor may still publish before it waits for a newer
    /// snapshot: +1 per snapshot received, at most `1 + chunks_ahead`.
    credits: u64,
    /// The league server's self-play side, for league opponents.
    league: Option<Arc<LeagueLink>>,
}

impl Actor<'_> {
    fn id(&self) -> u32 {
        self.config.actor_id
    }

    /// The connection, reopening it (with a pause between attempts) until
    /// it opens or shutdown; `None` on shutdown.
    fn conn(&mut self) -> Option<&mut Conn> {
        let backoff = Duration::from_millis(self.config.reconnect_backoff_ms);
        while self.conn.is_none() {
            if self.shutdown.is_triggered() {
                return None;
            }
            match Conn::open(self.transport.as_ref(), self.id()) {
                Ok(c) => self.conn = Some(c),
                Err(_) => {
                    if self.shutdown.wait_timeout(backoff) {
                        return None;
                    }
                }
            }
        }
        self.conn.as_mut()
    }

    /// Drops the connection after a failure; the next use reopens it.
    fn disconnect(&mut self) {
        if self.conn.take().is_some() {
            self.report.reconnects += 1;
        }
    }

    /// The worker (built at the first snapshot, before any use).
    fn worker(&mut self) -> &mut RolloutWorker {
        self.worker.as_mut().expect("built from the first snapshot")
    }

    fn policy_version(&self) -> Option<u64> {
        self.worker.as_ref().and_then(|w| w.policy_version())
    }

    fn env_steps(&self) -> u64 {
        self.worker.as_ref().map_or(0, |w| w.env_steps())
    }

    fn hello(&self) -> Hello {
        let spec = self.spec.as_ref();
        Hello {
            actor_id: self.id(),
            run_id: self.report.run_id,
            envs: self.config.envs as u32,
            threads: self.config.threads as u32,
            task: spec.map(|s| s.name.clone()).unwrap_or_default(),
            task_hash: spec.map_or(0, TaskSpec::hash),
            hostname: hostname(),
            software: concat!("striker-actor ", env!("CARGO_PKG_VERSION")).into(),
        }
    }

    /// One best-effort control message (hello, heartbeat); a lost
    /// connection is dropped for the next use to reopen.
    fn send_control(&mut self, msg: &dyn Encode) -> bool {
        let Some(conn) = self.conn() else {
            return false;
        };
        let r = conn
            .control
            .publish(msg.encoded_len(), &mut |b| msg.encode_into(b));
        match r {
            Ok(()) => true,
            Err(e) => {
                if lost_connection(&e) {
                    self.disconnect();
                }
                false
            }
        }
    }

    /// Builds the envs from the task spec `snap` carries, after checking
    /// it against the spec the actor insists on.
    fn build_worker(&mut self, snap: &PolicySnapshot) -> Result<(), ActorError> {
        let actor_id = self.id();
        let spec = snapshot_task(snap).map_err(|source| ActorError::Snapshot {
            actor_id,
            version: snap.version,
            source,
        })?;
        if let Some(ours) = &self.insisted
            && ours.hash() != spec.hash()
        {
            return Err(ActorError::TaskMismatch {
                actor_id,
                learner: spec.name.clone(),
                learner_hash: spec.hash(),
                ours: ours.name.clone(),
                our_hash: ours.hash(),
            });
        }
        let maker = self
            .registry
            .build(&spec)
            .map_err(|source| ActorError::Task { actor_id, source })?;
        if maker.league_opponents() {
            let Some(link) = &self.league else {
                return Err(ActorError::NeedsLeague {
                    actor_id,
                    task: spec.name.clone(),
                });
            };
            link.start_run(actor_id, self.report.run_id);
            maker.set_opponents(link.clone());
        }
        let c = &self.config;
        self.worker = Some(RolloutWorker::new(
            maker.as_ref(),
            &spec.name,
            c.actor_id,
            self.report.run_id,
            c.envs,
            c.threads,
            c.seed,
        ));
        self.spec = Some(spec);
        Ok(())
    }

    /// Takes the newest snapshot waiting (within `wait` for the first one);
    /// the first one builds the envs.
    fn poll_policy(&mut self, wait: Duration) -> Result<(), ActorError> {
        let mut newest: Option<Result<PolicySnapshot, ()>> = None;
        let mut timeout = wait;
        loop {
            let Some(conn) = self.conn() else {
                return Ok(());
            };
            let got = conn.policy.recv(timeout, &mut |r| {
                newest = Some(match decode(r.bytes) {
                    Ok(Message::Policy(p)) => Ok(p),
                    _ => Err(()),
                });
            });
            match got {
                Ok(true) => timeout = Duration::ZERO,
                Ok(false) => break,
                Err(e) => {
                    if lost_connection(&e) {
                        self.disconnect();
                    }
                    break;
                }
            }
        }
        match newest {
            None => {}
            Some(Err(())) => self.report.bad_snapshots += 1,
            Some(Ok(snap)) => {
                if self.policy_version() == Some(snap.version) {
                    return Ok(());
                }
                if self.worker.is_none() {
                    self.build_worker(&snap)?;
                }
                match self.worker().set_policy(&snap) {
                    Ok(()) => {
                        if let Some(l) = &self.league {
                            l.set_learner_version(snap.version);
                        }
                        self.report.snapshots += 1;
                        self.credits = (self.credits + 1).min(1 + self.config.chunks_ahead);
                    }
                    Err(_) => self.report.bad_snapshots += 1,
                }
            }
        }
        Ok(())
    }

    fn heartbeat(&mut self, last: bool) -> bool {
        let secs = self.last_beat.elapsed().as_secs_f64().max(1e-9);
        let steps = self.env_steps();
        let hb = Heartbeat {
            actor_id: self.id(),
            run_id: self.report.run_id,
            chunks_sent: self.report.chunks_sent,
            env_steps: steps,
            policy_version: self.policy_version().unwrap_or(0),
            steps_per_s: ((steps - self.last_beat_steps) as f64 / secs) as f32,
            rss_bytes: rss_bytes(),
            last,
        };
        self.last_beat = Instant::now();
        self.last_beat_steps = steps;
        let ok = self.send_control(&hb);
        self.report.heartbeats += ok as u64;
        ok
    }

    fn beat_if_due(&mut self) {
        if self.last_beat.elapsed() >= Duration::from_millis(self.config.heartbeat_ms) {
            self.heartbeat(false);
        }
    }

    /// Publishes the worker's last chunk: retries on backpressure, reopens
    /// the transport on a lost connection; false on shutdown.
    fn publish_chunk(&mut self) -> Result<bool, ActorError> {
        loop {
            if self.shutdown.is_triggered() {
                return Ok(false);
            }
            if self.conn().is_none() {
                return Ok(false);
            }
            let conn = self.conn.as_mut().expect("connected");
            let chunk = self.worker.as_ref().expect("built").last_chunk();
            let r = conn
                .traj
                .publish(chunk.encoded_len(), &mut |b| chunk.encode_into(b));
            match r {
                Ok(()) => {
                    self.report.chunks_sent += 1;
                    if let Some(l) = &self.league {
                        l.chunk(chunk);
                    }
                    return Ok(true);
                }
                Err(TransportError::Backpressure { .. }) => {
                    self.report.backpressure_retries += 1;
                    self.beat_if_due();
                }
                Err(e) if lost_connection(&e) => self.disconnect(),
                Err(source) => {
                    return Err(ActorError::Transport {
                        actor_id: self.id(),
                        source,
                    });
                }
            }
        }
    }

    fn run(&mut self) -> Result<ActorStop, ActorError> {
        let period = Duration::from_millis(self.config.heartbeat_ms);
        // The first snapshot: it names the task.
        while self.policy_version().is_none() {
            if self.shutdown.is_triggered() {
                return Ok(ActorStop::Shutdown);
            }
            self.poll_policy(period.min(Duration::from_millis(100)))?;
        }
        // League opponents: the first matchup before the first episode.
        if let Some(l) = self.league.clone() {
            while !l.ready() {
                if self.shutdown.wait_timeout(Duration::from_millis(100)) {
                    return Ok(ActorStop::Shutdown);
                }
            }
        }
        let hello = self.hello();
        self.send_control(&hello);
        self.credits = 1 + self.config.chunks_ahead;
        self.heartbeat(false);
        loop {
            if self.shutdown.is_triggered() {
                return Ok(ActorStop::Shutdown);
            }
            self.poll_policy(Duration::ZERO)?;
            if self.credits == 0 {
                self.wait_for_newer_policy()?;
                if self.credits == 0 {
                    return Ok(ActorStop::Shutdown);
                }
            }
            self.credits -= 1;
            if let Some(l) = &self.league {
                l.wait_for_room(self.shutdown, Duration::from_secs(10));
            }
            let id = self.id();
            self.worker()
                .collect_chunk()
                .map_err(|source| ActorError::Worker {
                    actor_id: id,
                    source,
                })?;
            if !self.publish_chunk()? {
                return Ok(ActorStop::Shutdown);
            }
            self.beat_if_due();
            if self.config.max_chunks > 0 && self.report.chunks_sent >= self.config.max_chunks {
                return Ok(ActorStop::MaxChunks);
            }
        }
    }

    /// Waits up to `policy_wait_ms` for a newer snapshot (which grants a
    /// chunk), heartbeating meanwhile; a timeout grants one too.
    fn wait_for_newer_policy(&mut self) -> Result<(), ActorError> {
        self.report.policy_waits += 1;
        let deadline = Instant::now() + Duration::from_millis(self.config.policy_wait_ms);
        let slice = Duration::from_millis(self.config.heartbeat_ms.min(100));
        while self.credits == 0 {
            if self.shutdown.is_triggered() {
                return Ok(());
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                self.report.policy_wait_timeouts += 1;
                self.credits = 1;
                return Ok(());
            }
            self.poll_policy(slice.min(left))?;
            self.beat_if_due();
        }
        Ok(())
    }

    /// The final heartbeat, retried on backpressure up to `final_heartbeat_ms`.
    fn goodbye(&mut self) {
        let deadline = Instant::now() + Duration::from_millis(self.config.final_heartbeat_ms);
        loop {
            if self.heartbeat(true) {
                self.report.said_goodbye = true;
                return;
            }
            if Instant::now() >= deadline {
                return;
            }
            if self.conn.is_none() {
                // Reopen without the shutdown check `conn()` makes.
                match Conn::open(self.transport.as_ref(), self.id()) {
                    Ok(c) => self.conn = Some(c),
                    Err(_) => {
                        // A retry pause, bounded by the deadline.
                        let pause = Duration::from_millis(self.config.reconnect_backoff_ms);
                        let left = deadline.saturating_duration_since(Instant::now());
                        std::thread::sleep(pause.min(left));
                    }
                }
            }
        }
    }
}

/// Runs one actor run until `shutdown` (or `max_chunks`), then sends the
/// final heartbeat. Errors (a non-finite env output, a transport refusing a
/// chunk outright) end the run; restarting is always safe.
pub fn run(
    config: ActorConfig,
    transport: Arc<dyn Transport>,
    shutdown: &Shutdown,
) -> Result<ActorReport, ActorError> {
    run_with_league(config, transport, shutdown, None)
}

/// [`run`] with a league server's self-play side, for tasks whose
/// opponents the league assigns ([`LeagueLink`]); its queue is flushed
/// (for up to 5 s) after the loop ends.
pub fn run_with_league(
    config: ActorConfig,
    transport: Arc<dyn Transport>,
    shutdown: &Shutdown,
    league: Option<Arc<LeagueLink>>,
) -> Result<ActorReport, ActorError> {
    let start = Instant::now();
    let link_stop = Shutdown::new();
    let link_thread = league.as_ref().map(|l| l.spawn(link_stop.clone()));
    let registry = TaskRegistry::builtin();
    let insisted = config.validate(&registry)?;
    let run_id: u64 = rand::random();
    let mut actor = Actor {
        report: ActorReport {
            actor_id: config.actor_id,
            run_id,
            stop: ActorStop::Shutdown,
            chunks_sent: 0,
            env_steps: 0,
            policy_version: None,
            snapshots: 0,
            bad_snapshots: 0,
            backpressure_retries: 0,
            reconnects: 0,
            policy_waits: 0,
            policy_wait_timeouts: 0,
            heartbeats: 0,
            said_goodbye: false,
            wall_s: 0.0,
        },
        config,
        transport,
        shutdown,
        conn: None,
        worker: None,
        spec: None,
        insisted,
        registry,
        last_beat: Instant::now(),
        last_beat_steps: 0,
        credits: 0,
        league,
    };
    let stop = actor.run();
    link_stop.trigger();
    if let Some(t) = link_thread {
        let _ = t.join();
    }
    let stop = stop?;
    actor.goodbye();
    // The ports go before the transport: a Zenoh publisher's drop waits
    // for its last message (the goodbye) to reach zenoh, which needs the
    // session the transport's drop would close.
    drop(actor.conn.take());
    let (env_steps, policy_version) = (actor.env_steps(), actor.policy_version());
    let mut report = actor.report;
    report.stop = stop;
    report.env_steps = env_steps;
    report.policy_version = policy_version;
    report.wall_s = start.elapsed().as_secs_f64();
    Ok(report)
}

/// Resident memory from `/proc/self/status` (`VmRSS`), 0 where unavailable.
pub fn rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

/// The host's name (`/proc/sys/kernel/hostname`, else `$HOSTNAME`).
fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_default()
}
