//! [`run`]: the learner service around a [`LearnerCore`].
//!
//! ```text
//! transport k ─┬─ trajectory subscriber ─▶ ingest thread ─┐ decode (bad bytes → malformed)
//!              └─ control subscriber ────▶ ingest thread ─┤
//!                                                         ▼
//!                        sync_channel(queue_capacity)  (full: ingest blocks → transport
//!                                                         │  buffers fill → actors back off)
//!                                                         ▼
//!   main loop: offer / hello / heartbeat → update when a batch is ready → publish the
//!   snapshot on every transport's policy channel → updates.jsonl → checkpoint every
//!   `checkpoint_every` → stop on shutdown, `max_updates` or `target_return` → drain
//! ```
//!
//! The ingest threads decode with the limits the core derives from the
//! task's exact shapes ([`LearnerCore::decode_limits`]): a message larger
//! than the largest chunk this learner takes is refused (`malformed`)
//! from its header, before anything is allocated. The core's clock is the
//! service's uptime, set before every message (idle runs expire).
//! The version-0 snapshot (or the resumed checkpoint's) is published
//! once the ingest subscribers are open (an actor's first chunk, sent once
//! it has a policy, finds the learner listening). After stopping, the loop keeps
//! accounting arriving messages (without training) for up to `drain_s`,
//! until every held actor run that is not superseded has sent its last
//! heartbeat and every chunk it counted has been accounted; chunks still
//! waiting for a batch are then rejected as `unused` (so `sent == applied +
//! rejected` once nothing is unaccounted), and the final policy is
//! evaluated deterministically over `eval_episodes` fresh episodes: the
//! learner's own measure of the result, next to the verified training
//! returns (`mean_return`, `target_return`).
//!
//! The [`LearnerReport`] serialises to the JSON the `striker learner`
//! command writes as `report.json` (its top-level keys):
//!
//! ```text
//! stop_reason      "shutdown" | "max_updates" | "target_return"
//! task, learner_run_id, resumed, start_version, version, updates, env_steps, wall_s
//! mean_return      last 100 verified training episodes when training stopped
//! lag              {min, mean, max} over this process's updates
//! rejects          {malformed, wrong_shape, actor_mismatch, stale_run, stale, future_version,
//!                   duplicate, out_of_window, table_full, non_finite, expired, unsaved, unused}
//! accounting       {runs: [{actor_id, run_id, superseded, finished, sent, next_seq, applied,
//!                   pending, rejected, lost, unaccounted, unannounced, duplicates}],
//!                   retired {runs, sent, applied, rejected, lost, unaccounted, unannounced},
//!                   sent, received, applied, pending, rejected, lost, unaccounted, unannounced,
//!                   reasons, control {hellos, heartbeats, actor_mismatch, wrong_task, invalid,
//!                   unknown_run, out_of_window, table_full},
//!                   episodes {verified, unverifiable, claimed, mismatched_chunks}}
//! identity_holds   Accounting::check passed (consistent, nothing unaccounted);
//!                  identity_error says why not
//! final_eval       {episodes, mean_return, std_return, min_return, mean_length} or null
//! drained, checkpoints, publish_errors, forged_control,
//! (runs let go during the run: one accounting line each in run_dir/runs.jsonl)
//! curve [...]      the last `curve_in_memory` updates (all are in updates.jsonl),
//! curve_dropped    updates of this process not in `curve`
//! status {...}
//! ```

use super::accounting::{Accounting, RejectCounts};
use super::checkpoint::ResumeError;
use super::config::{LearnerConfigError, LearnerServiceConfig};
use super::core::{CoreError, LagStats, LearnerCore, UpdateReport};
use super::status::{ActorStatus, Phase, StatusBoard, StatusReport};
use crate::ppo::TrainError;
use serde::Serialize;
use std::collections::VecDeque;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use striker_nn::{Checkpoint, CheckpointError};
use striker_proto::codec::{DecodeLimits, Encode, Message, decode_with};
use striker_proto::transport::{Channel, Publisher, Subscriber, Transport, TransportError};
use striker_proto::{Heartbeat, Hello, PolicySnapshot, Shutdown, TrajectoryChunk};
use striker_tasks::policy::EvalReport;

/// How long one subscriber receive waits before the ingest thread checks
/// whether to stop.
const RECV_POLL: Duration = Duration::from_millis(50);
/// Pause before reopening a subscriber that failed.
const REOPEN_BACKOFF: Duration = Duration::from_millis(200);
/// How often the status board is refreshed between updates.
const STATUS_EVERY: Duration = Duration::from_millis(250);

/// Why the service stopped.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    #[error(transparent)]
    Config(#[from] LearnerConfigError),
    #[error(transparent)]
    Core(#[from] CoreError),
    #[error(transparent)]
    Resume(#[from] ResumeError),
    #[error(transparent)]
    Train(#[from] TrainError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error("learner: transport {index}: {source}")]
    Transport {
        index: usize,
        source: TransportError,
    },
    #[error("learner: {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("learner: no transport given")]
    NoTransport,
}

/// What made the training loop stop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Shutdown,
    MaxUpdates,
    TargetReturn,
}

/// A finished learner run (the JSON keys are listed in the module doc).
#[derive(Clone, Debug, Serialize)]
pub struct LearnerReport {
    #[serde(rename = "stop_reason")]
    pub stop: StopReason,
    pub task: String,
    /// Hex.
    pub learner_run_id: String,
    /// Continued from a checkpoint (`resume`).
    pub resumed: bool,
    /// The policy version this process started from (the checkpoint's
    /// when resumed, else 0).
    pub start_version: u64,
    pub version: u64,
    pub updates: u64,
    /// Samples used in updates.
    pub env_steps: u64,
    pub wall_s: f64,
    /// Mean return of the last 100 verified episodes when training
    /// stopped (chunks accepted while draining do not change it).
    pub mean_return: f64,
    /// Lag over every update of this process: min, mean of the batch
    /// means, max.
    pub lag: LagStats,
    /// The last `curve_in_memory` updates of this process (timing fields
    /// filled in); every one is a line of `updates.jsonl`.
    pub curve: Vec<UpdateReport>,
    /// Updates of this process left out of `curve`.
    pub curve_dropped: u64,
    pub checkpoints: u64,
    /// Policy snapshots that could not be published (each retried once on
    /// a reopened publisher first).
    pub publish_errors: u64,
    /// Hellos/heartbeats whose actor id disagreed with the transport's
    /// (`accounting.control.actor_mismatch`).
    pub forged_control: u64,
    /// The drain ended with every live run finished and nothing unaccounted.
    pub drained: bool,
    /// Rejections by reason (the same as `accounting.reasons`).
    pub rejects: RejectCounts,
    pub accounting: Accounting,
    /// [`Accounting::check`] passed.
    pub identity_holds: bool,
    /// Which identity failed, and by how much.
    pub identity_error: Option<String>,
    /// The final policy's deterministic actions over `eval_episodes`
    /// fresh episodes (`None` with `eval_episodes = 0`).
    pub final_eval: Option<EvalReport>,
    pub status: StatusReport,
}

/// What an ingest thread hands the main loop.
// Chunks dominate the queue; boxing them would add an allocation each.
#[allow(clippy::large_enum_variant)]
enum Item {
    Chunk(TrajectoryChunk, Option<u32>),
    Hello(Hello, Option<u32>),
    Heartbeat(Heartbeat, Option<u32>),
    /// Bytes that did not decode, or a message on the wrong channel.
    Malformed,
}

struct Ingest {
    stop: Shutdown,
    threads: Vec<JoinHandle<()>>,
    depth: Arc<AtomicUsize>,
}

impl Ingest {
    /// Stops and joins the ingest threads; dropping `rx` first unblocks
    /// any of them waiting on a full queue.
    fn stop(self, rx: Receiver<Item>) {
        self.stop.trigger();
        drop(rx);
        for t in self.threads {
            let _ = t.join();
        }
    }
}

fn spawn_ingest(
    transports: &[Arc<dyn Transport>],
    tx: SyncSender<Item>,
    limits: &DecodeLimits,
) -> Result<Ingest, ServiceError> {
    let stop = Shutdown::new();
    let depth = Arc::new(AtomicUsize::new(0));
    let mut threads = Vec::new();
    for (index, t) in transports.iter().enumerate() {
        for channel in [Channel::Trajectory, Channel::Control] {
            let sub = t
                .subscriber(channel)
                .map_err(|source| ServiceError::Transport { index, source })?;
            let (t, tx, stop, depth) = (t.clone(), tx.clone(), stop.clone(), depth.clone());
            let limits = limits.clone();
            threads.push(
                std::thread::Builder::new()
                    .name(format!("ingest-{index}-{channel:?}"))
                    .spawn(move || ingest(t, channel, sub, tx, stop, depth, limits))
                    .expect("spawn an ingest thread"),
            );
        }
    }
    Ok(Ingest {
        stop,
        threads,
        depth,
    })
}

/// Receives, decodes under `limits` and queues until `stop` (or the
/// queue's receiver is gone); a failing subscriber is reopened after a pause.
fn ingest(
    transport: Arc<dyn Transport>,
    channel: Channel,
    mut sub: Box<dyn Subscriber>,
    tx: SyncSender<Item>,
    stop: Shutdown,
    depth: Arc<AtomicUsize>,
    limits: DecodeLimits,
) {
    while !stop.is_triggered() {
        let mut item = None;
        let got = sub.recv(RECV_POLL, &mut |r| {
            item = Some(match decode_with(r.bytes, &limits) {
                Ok(Message::Chunk(c)) if channel == Channel::Trajectory => {
                    Item::Chunk(c, r.from_actor)
                }
                Ok(Message::Hello(h)) if channel == Channel::Control => {
                    Item::Hello(h, r.from_actor)
                }
                Ok(Message::Heartbeat(h)) if channel == Channel::Control => {
                    Item::Heartbeat(h, r.from_actor)
                }
                _ => Item::Malformed,
            });
        });
        match got {
            Ok(_) => {
                if let Some(item) = item {
                    depth.fetch_add(1, Ordering::Relaxed);
                    // Blocks while the queue is full: backpressure.
                    if tx.send(item).is_err() {
                        return;
                    }
                }
            }
            Err(_) => {
                if stop.wait_timeout(REOPEN_BACKOFF) {
                    return;
                }
                if let Ok(s) = transport.subscriber(channel) {
                    sub = s;
                }
            }
        }
    }
}

/// One policy publisher per transport, reopened once on failure.
struct PolicyOut {
    transports: Vec<Arc<dyn Transport>>,
    pubs: Vec<Box<dyn Publisher>>,
    errors: u64,
}

impl PolicyOut {
    fn open(transports: &[Arc<dyn Transport>]) -> Result<Self, ServiceError> {
        let pubs = transports
            .iter()
            .enumerate()
            .map(|(index, t)| {
                t.publisher(Channel::Policy, None)
                    .map_err(|source| ServiceError::Transport { index, source })
            })
            .collect::<Result<_, _>>()?;
        Ok(PolicyOut {
            transports: transports.to_vec(),
            pubs,
            errors: 0,
        })
    }

    fn publish(&mut self, snap: &PolicySnapshot) {
        let bytes = snap.encode_to_vec();
        for (p, t) in self.pubs.iter_mut().zip(&self.transports) {
            let mut fill = |buf: &mut [u8]| buf.copy_from_slice(&bytes);
            if p.publish(bytes.len(), &mut fill).is_ok() {
                continue;
            }
            match t.publisher(Channel::Policy, None) {
                Ok(fresh) => {
                    *p = fresh;
                    if p.publish(bytes.len(), &mut fill).is_err() {
                        self.errors += 1;
                    }
                }
                Err(_) => self.errors += 1,
            }
        }
    }
}

struct Service {
    config: LearnerServiceConfig,
    core: LearnerCore,
    policy: PolicyOut,
    status: StatusBoard,
    depth: Arc<AtomicUsize>,
    phase: Phase,
    last_lag: LagStats,
    samples_per_s: f64,
    /// The last `curve_in_memory` updates.
    curve: VecDeque<UpdateReport>,
    curve_dropped: u64,
    /// Over every update of this process: min, max, Σ batch means, count.
    lag_all: (u64, u64, f64, u64),
    checkpoints: u64,
    started: Instant,
    log_path: PathBuf,
    log_file: std::fs::File,
    /// `runs.jsonl`: one accounting line per run let go.
    runs_path: PathBuf,
    runs_file: std::fs::File,
    last_status: Instant,
    last_update: Instant,
}

fn io_err(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> ServiceError {
    let path = path.to_path_buf();
    move |source| ServiceError::Io { path, source }
}

impl Service {
    /// Rejections and refusals are counted by the core.
    fn handle(&mut self, item: Item) {
        match item {
            Item::Chunk(c, from) => {
                let _ = self.core.offer(c, from);
            }
            Item::Hello(h, from) => {
                let _ = self.core.hello(&h, from);
            }
            Item::Heartbeat(h, from) => {
                let _ = self.core.heartbeat(&h, from);
            }
            Item::Malformed => self.core.count_malformed(),
        }
    }

    /// Takes one queued message if one comes within `timeout`; false when
    /// every ingest thread is gone.
    fn receive(&mut self, rx: &Receiver<Item>, timeout: Duration) -> Result<bool, ServiceError> {
        self.core.set_clock(self.started.elapsed().as_secs_f64());
        let alive = match rx.recv_timeout(timeout) {
            Ok(item) => {
                self.depth.fetch_sub(1, Ordering::Relaxed);
                self.handle(item);
                true
            }
            Err(RecvTimeoutError::Timeout) => true,
            Err(RecvTimeoutError::Disconnected) => false,
        };
        for line in self.core.take_retired() {
            let text = serde_json::to_string(&line).expect("plain data serialises");
            writeln!(self.runs_file, "{text}").map_err(io_err(&self.runs_path))?;
        }
        Ok(alive)
    }

    /// Collect → update → publish → log → checkpoint, until a stop condition.
    fn train(
        &mut self,
        rx: &Receiver<Item>,
        shutdown: &Shutdown,
    ) -> Result<StopReason, ServiceError> {
        loop {
            if shutdown.is_triggered() || !self.receive(rx, RECV_POLL)? {
                return Ok(StopReason::Shutdown);
            }
            while self.core.ready() {
                if let Some(stop) = self.update()? {
                    return Ok(stop);
                }
            }
            self.maybe_status();
        }
    }

    fn update(&mut self) -> Result<Option<StopReason>, ServiceError> {
        let t = Instant::now();
        let mut report = self.core.update()?.expect("called when ready");
        report.log.time_update_s = t.elapsed().as_secs_f64();
        let interval = self.last_update.elapsed().as_secs_f64();
        self.last_update = Instant::now();
        report.log.steps_per_s = report.samples as f64 / interval.max(1e-9);
        self.samples_per_s = report.log.steps_per_s;
        self.last_lag = report.lag;
        let (lo, hi, sum, n) = &mut self.lag_all;
        (*lo, *hi) = if *n == 0 {
            (report.lag.min, report.lag.max)
        } else {
            ((*lo).min(report.lag.min), (*hi).max(report.lag.max))
        };
        *sum += report.lag.mean;
        *n += 1;
        self.policy.publish(&self.core.snapshot());
        let line = serde_json::to_string(&report).expect("plain data serialises");
        writeln!(self.log_file, "{line}").map_err(io_err(&self.log_path))?;
        let updates = self.core.counters().updates;
        let every = self.config.checkpoint_every;
        if every > 0 && updates.is_multiple_of(every) {
            self.checkpoint()?;
        }
        if self.curve.len() >= self.config.curve_in_memory {
            self.curve_dropped += self.curve.pop_front().is_some() as u64;
        }
        if self.config.curve_in_memory > 0 {
            self.curve.push_back(report);
        } else {
            self.curve_dropped += 1;
        }
        self.publish_status();
        let c = &self.config;
        if c.max_updates > 0 && updates >= c.max_updates {
            return Ok(Some(StopReason::MaxUpdates));
        }
        // Verified returns only (recomputed by the core from the chunks).
        let (mean, _) = self.core.recent_means();
        let full = self.core.recent_episodes() >= striker_tasks::rollout::RECENT_EPISODES;
        if full && c.target_return.is_some_and(|t| mean >= t) {
            return Ok(Some(StopReason::TargetReturn));
        }
        Ok(None)
    }

    /// Writes `checkpoints/latest.safetensors` (temp file + rename).
    fn checkpoint(&mut self) -> Result<(), ServiceError> {
        self.core.save().save(self.config.checkpoint_path())?;
        self.checkpoints += 1;
        Ok(())
    }

    /// Accounts arriving messages without training for up to `drain_s`.
    fn drain(&mut self, rx: &Receiver<Item>) -> Result<bool, ServiceError> {
        let deadline = Instant::now() + Duration::from_secs_f64(self.config.drain_s);
        while !self.drained() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() || !self.receive(rx, RECV_POLL.min(left))? {
                break;
            }
            self.maybe_status();
        }
        Ok(self.drained())
    }

    fn maybe_status(&mut self) {
        if self.last_status.elapsed() >= STATUS_EVERY {
            self.publish_status();
        }
    }

    fn publish_status(&mut self) {
        self.last_status = Instant::now();
        let (mean, _) = self.core.recent_means();
        self.status.set(StatusReport {
            phase: self.phase,
            learner_run_id: format!("{:016x}", self.core.learner_run_id()),
            policy_version: self.core.version(),
            mean_return: mean.is_finite().then_some(mean),
            episodes_in_window: self.core.recent_episodes(),
            lag: self.last_lag,
            counters: self.core.counters().clone(),
            queue_depth: self.depth.load(Ordering::Relaxed),
            samples_per_s: self.samples_per_s,
            actors_held: self.core.actors_held(),
            runs_held: self.core.runs_held(),
            actors: self
                .core
                .runs()
                .into_iter()
                .map(|r| ActorStatus::new(r, self.core.clock_s()))
                .collect(),
        });
    }

    /// Every held run that is not superseded said `last` and every chunk
    /// it counted is accounted.
    fn drained(&self) -> bool {
        self.core
            .runs()
            .iter()
            .filter(|r| !r.superseded)
            .all(|r| r.finished && r.unaccounted() == 0)
    }

    /// The final policy's deterministic returns on fresh episodes (seeded
    /// apart from every training env, as `train_classic` does).
    fn final_eval(&self) -> Option<EvalReport> {
        let n = self.config.eval_episodes;
        if n == 0 {
            return None;
        }
        let mut env = self
            .core
            .envs()
            .env(self.config.seed ^ 0x5eed_e7a1, usize::MAX);
        Some(self.core.trainer().evaluate(env.as_mut(), n))
    }

    fn report(mut self, end: End) -> LearnerReport {
        let End {
            stop,
            mean_return,
            drained,
            start_version,
            final_eval,
            wall_s,
        } = end;
        let curve: Vec<UpdateReport> = self.curve.into();
        let (min, max, sum, n) = self.lag_all;
        let lag = LagStats {
            min,
            max,
            mean: sum / n.max(1) as f64,
        };
        self.core.reject_unused();
        let accounting = self.core.accounting();
        let identity = accounting.check();
        LearnerReport {
            stop,
            task: self.config.task.clone(),
            learner_run_id: format!("{:016x}", self.core.learner_run_id()),
            resumed: self.config.resume,
            start_version,
            version: self.core.version(),
            updates: self.core.counters().updates,
            env_steps: self.core.counters().samples_applied,
            wall_s,
            mean_return,
            lag,
            curve,
            curve_dropped: self.curve_dropped,
            checkpoints: self.checkpoints,
            publish_errors: self.policy.errors,
            forged_control: accounting.control.actor_mismatch,
            drained,
            rejects: accounting.reasons.clone(),
            identity_holds: identity.is_ok(),
            identity_error: identity.err(),
            accounting,
            final_eval,
            status: self.status.get(),
        }
    }
}

/// `run_dir/name`, opened for appending JSON lines.
fn open_log(
    config: &LearnerServiceConfig,
    name: &str,
) -> Result<(PathBuf, std::fs::File), ServiceError> {
    let path = config.run_dir.join(name);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(io_err(&path))?;
    Ok((path, file))
}

/// How a run ended, for [`Service::report`].
struct End {
    stop: StopReason,
    mean_return: f64,
    drained: bool,
    start_version: u64,
    final_eval: Option<EvalReport>,
    wall_s: f64,
}

/// Runs the learner until `shutdown`, `max_updates` or `target_return`,
/// then drains; `status` is refreshed as it goes. Transports are shared
/// with whoever else uses them (in-process actors, tests).
pub fn run(
    config: LearnerServiceConfig,
    transports: Vec<Arc<dyn Transport>>,
    shutdown: &Shutdown,
    status: &StatusBoard,
) -> Result<LearnerReport, ServiceError> {
    let start = Instant::now();
    config.validate()?;
    if transports.is_empty() {
        return Err(ServiceError::NoTransport);
    }
    let ck_path = config.checkpoint_path();
    let ck_dir = ck_path.parent().expect("checkpoints/ in run_dir");
    std::fs::create_dir_all(ck_dir).map_err(io_err(ck_dir))?;
    let (log_path, log_file) = open_log(&config, "updates.jsonl")?;
    let (runs_path, runs_file) = open_log(&config, "runs.jsonl")?;
    let core = match (&config.resume, &config.init) {
        (true, _) => LearnerCore::load(config.clone(), &Checkpoint::load(&ck_path)?)?,
        (false, Some(init)) => {
            LearnerCore::initialised(config.clone(), rand::random(), &Checkpoint::load(init)?)?
        }
        (false, None) => LearnerCore::new(config.clone(), rand::random())?,
    };
    let start_version = core.version();
    let mut policy = PolicyOut::open(&transports)?;
    // Subscribers first: an actor starts collecting once it has a policy,
    // and the chunks it counts as sent must find the learner listening.
    let (tx, rx) = sync_channel(config.queue_capacity);
    let ingest = spawn_ingest(&transports, tx, &core.decode_limits())?;
    policy.publish(&core.snapshot());
    let mut svc = Service {
        config,
        core,
        policy,
        status: status.clone(),
        depth: ingest.depth.clone(),
        phase: Phase::Training,
        last_lag: LagStats::default(),
        samples_per_s: 0.0,
        curve: VecDeque::new(),
        curve_dropped: 0,
        lag_all: (0, 0, 0.0, 0),
        checkpoints: 0,
        started: start,
        log_path,
        log_file,
        runs_path,
        runs_file,
        last_status: Instant::now(),
        last_update: Instant::now(),
    };
    svc.publish_status();
    let stop = match svc.train(&rx, shutdown) {
        Ok(stop) => stop,
        Err(e) => {
            ingest.stop(rx);
            return Err(e);
        }
    };
    if svc.config.checkpoint_every > 0
        && svc.lag_all.3 > 0
        && let Err(e) = svc.checkpoint()
    {
        ingest.stop(rx);
        return Err(e);
    }
    let mean_return = svc.core.recent_means().0;
    svc.phase = Phase::Draining;
    svc.publish_status();
    let drained = svc.drain(&rx);
    ingest.stop(rx);
    let drained = drained?;
    svc.phase = Phase::Evaluating;
    svc.publish_status();
    let final_eval = svc.final_eval();
    svc.phase = Phase::Done;
    svc.publish_status();
    Ok(svc.report(End {
        stop,
        mean_return,
        drained,
        start_version,
        final_eval,
        wall_s: start.elapsed().as_secs_f64(),
    }))
}
