//! [`LearnerCore`]: the learner as a pure state machine, no threads and no
//! I/O (its clock is set by the caller, [`LearnerCore::set_clock`]). The
//! service loop ([`super::run`]) feeds it decoded messages; tests and the
//! fuzz target (`learner/fuzz`) feed it structs.
//!
//! ```text
//! offer(chunk) ─▶ checks ─▶ pending (arrival order) ─▶ update() when Σ envs ≥ the batch
//!                   │                                    │  assemble [T, ΣN] → GAE → PPO → version += 1
//!                   ▼                                    ▼
//!               rejected[reason]          pending chunks now > max_policy_lag old → rejected[stale]
//! ```
//!
//! Nothing from the network is trusted, and nothing is stored about a
//! peer before its message passes the checks. A chunk's checks, in order:
//! the transport-vouched actor id (`actor_mismatch`); its content, which
//! needs no run (`wrong_shape`: `T` must be `ppo.steps_per_env`, at most
//! `max_chunk_envs` distinct env ids, widths those of the policy, every
//! array its documented length; `non_finite`; `future_version`, `stale`);
//! then its run. A run not held is created only by a chunk whose content
//! passed and whose seq is below `seq_window` (else `out_of_window`), or by
//! a Hello, and only while fewer than `max_actors` actor ids are held
//! (else `table_full`). A new run id supersedes the actor's current run,
//! whose pending chunks become `stale_run`, unless it shows up mid-stream
//! after the current run was seen starting: then it is a straggler of an
//! older run; chunks of a superseded run are `stale_run`. Per actor id at
//! most `max_runs_per_actor` runs are held (the oldest superseded ones are
//! let go), and a run idle for `run_idle_s` is let go; let-go runs are
//! summed into the accounting's `retired`. The seq: `duplicate` below the
//! next expected one, `out_of_window` at `seq_window` or more beyond it
//! (checked arithmetic throughout: no seq overflows), a smaller gap counts
//! the skipped seqs `lost`. A heartbeat changes only a held run, and only
//! if its `chunks_sent` is within `seq_window` of the run's next seq.
//!
//! The returns the learner reports and stops on (`target_return`) are
//! its own: recomputed from the accepted chunks' rewards and done flags
//! ([`super::returns`]); the chunks' claimed `episodes` are only compared.
//! See [`super::accounting`] for the identities the counters keep.
//!
//! A batch takes pending chunks in arrival order until they hold at least
//! the batch's environments (`ppo.num_envs`, for `distill`
//! `distill.num_envs`); the update runs over all of their `T·ΣN` samples
//! (PPO's minibatch count stays `ppo.minibatches`). The [`Trainer`] is PPO,
//! or online DAgger for the `distill` task ([`super::trainer`]).

use super::accounting::{Accounting, Counters, RejectReason, RunAccounting, RunState};
use super::config::{LearnerConfigError, LearnerServiceConfig};
use super::returns::{claims_differ, follow};
use super::trainer::Trainer;
use crate::amp::ShapeLog;
use crate::distill::DaggerLog;
use crate::ppo::{IterationLog, TrainError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::{HashMap, VecDeque};
use striker_proto::codec::{ChunkHeader, DecodeLimits, HEADER_LEN, chunk_body_len};
use striker_proto::{Heartbeat, Hello, PolicySnapshot, TrajectoryChunk};
use striker_tasks::policy::{PolicyArch, TASK_SPEC_KEY};
use striker_tasks::rollout::{push_recent, recent_means};
use striker_tasks::{EnvMaker, TaskRegistry, TaskSpec};

/// Bytes of any one Hello string the learner takes (task, hostname,
/// software); the decoder refuses longer ones.
pub const MAX_HELLO_STRING: u32 = 1024;

/// How often (in the core's clock) idle runs are looked for.
pub const EXPIRE_SWEEP_S: f64 = 1.0;

/// Accounting lines of let-go runs kept for [`LearnerCore::take_retired`]
/// (the service takes them after every message); beyond this the oldest
/// are only in the `retired` sums.
pub const RETIRED_LINES: usize = 4096;

/// A chunk that was not accepted, and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("chunk of actor {actor_id} run {run_id:016x} seq {seq}: {} ({detail})", reason.name())]
pub struct Reject {
    pub reason: RejectReason,
    pub actor_id: u32,
    pub run_id: u64,
    pub seq: u64,
    pub detail: String,
}

/// Why a hello or heartbeat was refused (each counted in
/// [`super::ControlCounts`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ControlReject {
    #[error("actor {claimed}: the transport says it came from actor {from}")]
    ActorMismatch { claimed: u32, from: u32 },
    #[error(
        "actor {actor_id} run {run_id:016x}: task `{task}` (spec {hash:016x}), the learner trains `{want}` (spec {want_hash:016x})"
    )]
    WrongTask {
        actor_id: u32,
        run_id: u64,
        task: String,
        hash: u64,
        want: String,
        want_hash: u64,
    },
    #[error("actor {actor_id} run {run_id:016x}: {what}")]
    Invalid {
        actor_id: u32,
        run_id: u64,
        what: String,
    },
    #[error("actor {actor_id} run {run_id:016x}: heartbeat of a run the learner does not hold")]
    UnknownRun { actor_id: u32, run_id: u64 },
    #[error(
        "actor {actor_id} run {run_id:016x}: chunks_sent {chunks_sent} is beyond next seq {next_seq} + seq_window"
    )]
    OutOfWindow {
        actor_id: u32,
        run_id: u64,
        chunks_sent: u64,
        next_seq: u64,
    },
    #[error("actor {actor_id}: {max_actors} actor ids are held already")]
    TableFull { actor_id: u32, max_actors: usize },
}

/// An accepted chunk: it waits in the batch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Accepted {
    /// Samples `T·N` it holds.
    pub samples: usize,
    /// The pending chunks now make a batch: call [`LearnerCore::update`].
    pub ready: bool,
}

/// Policy lag of a batch's chunks: learner version at the update minus
/// the chunk's policy version.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct LagStats {
    pub min: u64,
    pub mean: f64,
    pub max: u64,
}

/// What one update did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UpdateReport {
    /// The policy version the update produced.
    pub version: u64,
    /// Losses, KL, explained variance; `mean_return` and
    /// `mean_episode_length` over the last 100 verified episodes.
    /// Timing fields are left 0 (the core has no clock).
    pub log: IterationLog,
    pub lag: LagStats,
    /// Chunks, environments and samples in the batch.
    pub chunks: usize,
    pub envs: usize,
    pub samples: usize,
    /// Pending chunks dropped as stale because the version moved on.
    pub dropped_stale: u64,
    pub counters: Counters,
    /// A `distill` learner's figures (on-policy error before the update,
    /// reconstruction, KL, buffer); `None` for PPO.
    pub distill: Option<DaggerLog>,
    /// With `amp`: the batch's mean style reward and the discriminator's
    /// accuracy and loss.
    pub amp: Option<ShapeLog>,
}

/// Errors of building or updating the core.
#[derive(Debug, thiserror::Error)]
pub enum CoreError {
    #[error(transparent)]
    Config(#[from] LearnerConfigError),
    #[error(transparent)]
    Train(#[from] TrainError),
}

/// The learner's whole state.
pub struct LearnerCore {
    pub(super) config: LearnerServiceConfig,
    pub(super) arch: PolicyArch,
    /// The task trained, as published with every snapshot.
    pub(super) spec: TaskSpec,
    pub(super) envs: Box<dyn EnvMaker>,
    pub(super) trainer: Trainer,
    pub(super) rng: ChaCha8Rng,
    pub(super) version: u64,
    pub(super) learner_run_id: u64,
    /// Held runs per actor id (each at most `max_runs_per_actor`, at most
    /// one not superseded).
    pub(super) actors: HashMap<u32, Vec<RunState>>,
    pub(super) next_order: u64,
    pub(super) pending: VecDeque<TrajectoryChunk>,
    pub(super) counters: Counters,
    /// The last 100 verified episodes (return, length).
    pub(super) recent: VecDeque<(f64, usize)>,
    /// Lines of runs let go, not yet taken (at most [`RETIRED_LINES`]).
    retired_lines: VecDeque<RunAccounting>,
    clock_s: f64,
    last_sweep_s: f64,
}

impl LearnerCore {
    /// A fresh policy for `config.task` (a built-in task) from
    /// `config.seed`, version 0.
    pub fn new(config: LearnerServiceConfig, learner_run_id: u64) -> Result<Self, CoreError> {
        Self::with_registry(config, &TaskRegistry::builtin(), learner_run_id)
    }

    /// [`new`](Self::new) with the tasks of `registry`.
    pub fn with_registry(
        config: LearnerServiceConfig,
        registry: &TaskRegistry,
        learner_run_id: u64,
    ) -> Result<Self, CoreError> {
        config.validate()?;
        let spec = config.spec(registry)?;
        let envs = registry.build(&spec).map_err(LearnerConfigError::from)?;
        let env = envs.env(config.seed, 0);
        let arch = PolicyArch::new(
            &config.task,
            &env.seats()[0],
            &config.ppo.net(),
            config.steps_per_env(),
        );
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let trainer = if config.is_distill() {
            Trainer::dagger(&config.distill, &spec, env.as_ref(), &mut rng)
                .map_err(LearnerConfigError::from)?
        } else {
            Trainer::ppo(&config.ppo, &arch, config.amp.as_ref(), &mut rng)
                .map_err(LearnerConfigError::Amp)?
        };
        Ok(LearnerCore {
            config,
            arch,
            spec,
            envs,
            trainer,
            rng,
            version: 0,
            learner_run_id,
            actors: HashMap::new(),
            next_order: 0,
            pending: VecDeque::new(),
            counters: Counters::default(),
            recent: VecDeque::new(),
            retired_lines: VecDeque::new(),
            clock_s: 0.0,
            last_sweep_s: 0.0,
        })
    }

    pub fn config(&self) -> &LearnerServiceConfig {
        &self.config
    }
    /// The current policy version (0 before the first update).
    pub fn version(&self) -> u64 {
        self.version
    }
    pub fn learner_run_id(&self) -> u64 {
        self.learner_run_id
    }
    /// What is being trained (PPO's actor-critic or DAgger's student).
    pub fn trainer(&self) -> &Trainer {
        &self.trainer
    }
    pub fn arch(&self) -> &PolicyArch {
        &self.arch
    }
    /// The task spec trained (published in every snapshot).
    pub fn spec(&self) -> &TaskSpec {
        &self.spec
    }
    /// Builds environments of the task (the learner's own evaluation).
    pub fn envs(&self) -> &dyn EnvMaker {
        self.envs.as_ref()
    }
    pub fn counters(&self) -> &Counters {
        &self.counters
    }
    /// The runs held, in order of creation.
    pub fn runs(&self) -> Vec<&RunState> {
        let mut v: Vec<&RunState> = self.actors.values().flatten().collect();
        v.sort_by_key(|r| r.order);
        v
    }
    /// How many runs are held (at most `max_actors · max_runs_per_actor`).
    pub fn runs_held(&self) -> usize {
        self.actors.values().map(Vec::len).sum()
    }
    /// How many actor ids are held (at most `max_actors`).
    pub fn actors_held(&self) -> usize {
        self.actors.len()
    }
    /// Run (`actor_id`, `run_id`) if held.
    pub fn run(&self, actor_id: u32, run_id: u64) -> Option<&RunState> {
        self.actors
            .get(&actor_id)?
            .iter()
            .find(|r| r.run_id == run_id)
    }
    /// Chunks accepted and not yet used.
    pub fn pending_chunks(&self) -> usize {
        self.pending.len()
    }
    /// Mean return and length of the last 100 verified episodes.
    pub fn recent_means(&self) -> (f64, f64) {
        recent_means(&self.recent)
    }
    /// Episodes in the window of [`LearnerCore::recent_means`].
    pub fn recent_episodes(&self) -> usize {
        self.recent.len()
    }
    /// The current policy as a snapshot.
    pub fn snapshot(&self) -> PolicySnapshot {
        let mut s = self
            .trainer
            .snapshot(&self.arch, self.version, self.learner_run_id);
        s.metadata.push((TASK_SPEC_KEY.into(), self.spec.to_toml()));
        s
    }
    /// The accounting of every chunk so far.
    pub fn accounting(&self) -> Accounting {
        Accounting::new(
            &self.counters,
            self.actors.values().flatten(),
            self.pending.len() as u64,
        )
    }
    /// The core's clock (seconds, set by [`LearnerCore::set_clock`]).
    pub fn clock_s(&self) -> f64 {
        self.clock_s
    }

    /// The decoder's limits for what this learner takes: chunks of exactly
    /// `T` steps (`ppo.steps_per_env`, for `distill` `distill.steps_per_env`), at most `max_chunk_envs` envs, the
    /// policy's widths (so the largest message is that chunk with an
    /// episode ending on every step), Hello strings of
    /// [`MAX_HELLO_STRING`] bytes, no snapshot entries.
    pub fn decode_limits(&self) -> DecodeLimits {
        let a = &self.arch;
        let (obs, act) = (a.obs_dim as u32, a.action_space.dim() as u32);
        let dist = self.trainer.dist_width() as u32;
        let steps = u32::try_from(self.config.steps_per_env()).unwrap_or(u32::MAX);
        let envs = self.config.max_chunk_envs;
        let largest = ChunkHeader {
            steps,
            num_envs: envs,
            obs_dim: obs,
            action_dim: act,
            dist_dim: dist,
            log_std_len: self.trainer.log_std_len(&a.action_space) as u32,
            extras_dim: a.extras_dim as u32,
            num_episodes: steps.saturating_mul(envs),
            ..ChunkHeader::default()
        };
        let chunk = chunk_body_len(&largest).map_or(u64::MAX, |b| b + HEADER_LEN as u64);
        // A Hello: 48 bytes of header, three strings padded to 8.
        let hello = 48 + 3 * (MAX_HELLO_STRING as u64 + 8);
        DecodeLimits {
            max_message_bytes: chunk.max(hello),
            max_envs: envs,
            max_steps: steps,
            max_dims: obs.max(act).max(dist).max(a.extras_dim as u32),
            max_entries: 0,
            max_string_bytes: MAX_HELLO_STRING,
            max_rank: 0,
        }
    }

    /// Moves the core's clock to `now_s` (seconds, any origin; a clock
    /// going back is ignored) and, at most every [`EXPIRE_SWEEP_S`], lets
    /// go of runs idle for `run_idle_s`. Returns how many were let go.
    pub fn set_clock(&mut self, now_s: f64) -> usize {
        if !(now_s > self.clock_s) {
            return 0;
        }
        self.clock_s = now_s;
        if now_s - self.last_sweep_s < EXPIRE_SWEEP_S {
            return 0;
        }
        self.last_sweep_s = now_s;
        self.expire_idle()
    }

    /// Lets go of every run with no accepted message for `run_idle_s`;
    /// returns how many.
    pub fn expire_idle(&mut self) -> usize {
        let cutoff = self.clock_s - self.config.run_idle_s;
        let idle: Vec<(u32, u64)> = self
            .actors
            .values()
            .flatten()
            .filter(|r| r.last_seen_s < cutoff)
            .map(|r| (r.actor_id, r.run_id))
            .collect();
        for &(actor_id, run_id) in &idle {
            self.drop_pending(
                |c| c.actor_id == actor_id && c.run_id == run_id,
                RejectReason::Expired,
            );
            self.retire(actor_id, run_id);
        }
        idle.len()
    }

    /// Removes a held run, folding it into the `retired` sums.
    fn retire(&mut self, actor_id: u32, run_id: u64) {
        let Some(runs) = self.actors.get_mut(&actor_id) else {
            return;
        };
        if let Some(i) = runs.iter().position(|r| r.run_id == run_id) {
            let r = runs.remove(i);
            debug_assert_eq!(r.pending, 0, "a run is let go with nothing pending");
            r.retire_into(&mut self.counters.retired);
            if self.retired_lines.len() == RETIRED_LINES {
                self.retired_lines.pop_front();
            }
            self.retired_lines.push_back(r.line());
        }
        if runs.is_empty() {
            self.actors.remove(&actor_id);
        }
    }

    /// The accounting lines of runs let go since the last call (the
    /// service appends them to `runs.jsonl` in the run folder).
    pub fn take_retired(&mut self) -> Vec<RunAccounting> {
        self.retired_lines.drain(..).collect()
    }

    /// Counts bytes that did not decode as a message.
    pub fn count_malformed(&mut self) {
        self.counters.received += 1;
        self.counters.rejected.add(RejectReason::Malformed, 1);
    }

    fn run_mut(&mut self, actor_id: u32, run_id: u64) -> Option<&mut RunState> {
        find_run(&mut self.actors, actor_id, run_id)
    }

    /// Adds run (`actor_id`, `run_id`), not held yet; it supersedes the
    /// actor's current run, whose pending chunks are rejected as
    /// `stale_run`. `fresh`: the message shows the run's start (a Hello,
    /// a chunk of seq 0). An unseen run that shows up mid-stream while the
    /// current run was seen starting is a straggler of an older run (the
    /// current one's Hello came after it): it is added already superseded
    /// instead. `Err(())` when a new actor id would exceed `max_actors`.
    fn add_run(&mut self, actor_id: u32, run_id: u64, fresh: bool) -> Result<(), ()> {
        if !self.actors.contains_key(&actor_id) && self.actors.len() >= self.config.max_actors {
            return Err(());
        }
        let runs = self.actors.entry(actor_id).or_default();
        let current = runs.iter().position(|r| !r.superseded);
        let straggler = !fresh && current.is_some_and(|c| runs[c].fresh);
        let mut superseded = None;
        if let (Some(c), false) = (current, straggler) {
            runs[c].superseded = true;
            superseded = Some(runs[c].run_id);
        }
        if let Some(old) = superseded {
            self.drop_pending(
                |ch| ch.actor_id == actor_id && ch.run_id == old,
                RejectReason::StaleRun,
            );
        }
        let runs = &self.actors[&actor_id];
        if runs.len() >= self.config.max_runs_per_actor {
            let oldest = runs
                .iter()
                .filter(|r| r.superseded)
                .min_by_key(|r| r.order)
                .map(|r| r.run_id)
                .expect("max_runs_per_actor >= 2 and at most one run is current");
            self.retire(actor_id, oldest);
        }
        let order = self.next_order;
        self.next_order += 1;
        self.actors.entry(actor_id).or_default().push(RunState {
            actor_id,
            run_id,
            order,
            superseded: straggler,
            fresh,
            last_seen_s: self.clock_s,
            ..RunState::default()
        });
        Ok(())
    }

    /// The learner stops: chunks still waiting for a batch are rejected as
    /// [`RejectReason::Unused`], so that every chunk ends applied or
    /// rejected. Returns how many.
    pub fn reject_unused(&mut self) -> u64 {
        self.drop_pending(|_| true, RejectReason::Unused)
    }

    /// Moves pending chunks matching `which` to `rejected[reason]`; returns how many.
    fn drop_pending(
        &mut self,
        which: impl Fn(&TrajectoryChunk) -> bool,
        reason: RejectReason,
    ) -> u64 {
        let mut dropped = Vec::new();
        self.pending.retain(|c| {
            let drop = which(c);
            if drop {
                dropped.push((c.actor_id, c.run_id));
            }
            !drop
        });
        for &(actor_id, run_id) in &dropped {
            if let Some(r) = self.run_mut(actor_id, run_id) {
                r.pending -= 1;
                r.rejected.add(reason, 1);
            }
            self.counters.rejected.add(reason, 1);
        }
        dropped.len() as u64
    }

    /// A run announced itself (it may supersede the actor's previous run).
    /// `from_actor` is the actor id the transport vouches for.
    pub fn hello(&mut self, h: &Hello, from_actor: Option<u32>) -> Result<(), ControlReject> {
        let (actor_id, run_id) = (h.actor_id, h.run_id);
        let c = &mut self.counters.control;
        if let Some(from) = from_actor
            && from != actor_id
        {
            c.actor_mismatch += 1;
            return Err(ControlReject::ActorMismatch {
                claimed: actor_id,
                from,
            });
        }
        let want_hash = self.spec.hash();
        if h.task != self.config.task || h.task_hash != want_hash {
            c.wrong_task += 1;
            return Err(ControlReject::WrongTask {
                actor_id,
                run_id,
                task: h.task.clone(),
                hash: h.task_hash,
                want: self.config.task.clone(),
                want_hash,
            });
        }
        let long = [
            ("task", &h.task),
            ("hostname", &h.hostname),
            ("software", &h.software),
        ]
        .into_iter()
        .find(|(_, s)| s.len() > MAX_HELLO_STRING as usize);
        if let Some((what, s)) = long {
            c.invalid += 1;
            return Err(ControlReject::Invalid {
                actor_id,
                run_id,
                what: format!("`{what}` of {} bytes, at most {MAX_HELLO_STRING}", s.len()),
            });
        }
        if self.run_mut(actor_id, run_id).is_none() && self.add_run(actor_id, run_id, true).is_err()
        {
            self.counters.control.table_full += 1;
            return Err(ControlReject::TableFull {
                actor_id,
                max_actors: self.config.max_actors,
            });
        }
        self.counters.control.hellos += 1;
        let now = self.clock_s;
        let r = self.run_mut(actor_id, run_id).expect("held or just added");
        r.fresh = true;
        r.last_seen_s = now;
        r.envs = h.envs;
        r.threads = h.threads;
        r.task = h.task.clone();
        r.hostname = h.hostname.clone();
        r.software = h.software.clone();
        Ok(())
    }

    /// Liveness, load and the sent count of a held run.
    pub fn heartbeat(
        &mut self,
        hb: &Heartbeat,
        from_actor: Option<u32>,
    ) -> Result<(), ControlReject> {
        let (actor_id, run_id) = (hb.actor_id, hb.run_id);
        let window = self.config.seq_window;
        let now = self.clock_s;
        if let Some(from) = from_actor
            && from != actor_id
        {
            self.counters.control.actor_mismatch += 1;
            return Err(ControlReject::ActorMismatch {
                claimed: actor_id,
                from,
            });
        }
        if !hb.steps_per_s.is_finite() {
            self.counters.control.invalid += 1;
            return Err(ControlReject::Invalid {
                actor_id,
                run_id,
                what: format!("steps_per_s {}", hb.steps_per_s),
            });
        }
        let Some(r) = find_run(&mut self.actors, actor_id, run_id) else {
            self.counters.control.unknown_run += 1;
            return Err(ControlReject::UnknownRun { actor_id, run_id });
        };
        let next_seq = r.next_seq;
        if hb
            .chunks_sent
            .checked_sub(next_seq)
            .is_some_and(|ahead| ahead >= window)
        {
            self.counters.control.out_of_window += 1;
            return Err(ControlReject::OutOfWindow {
                actor_id,
                run_id,
                chunks_sent: hb.chunks_sent,
                next_seq,
            });
        }
        r.chunks_sent = r.chunks_sent.max(hb.chunks_sent);
        r.env_steps = hb.env_steps;
        r.policy_version = hb.policy_version;
        r.steps_per_s = hb.steps_per_s;
        r.rss_bytes = hb.rss_bytes;
        r.heartbeats += 1;
        r.finished |= hb.last;
        r.last_seen_s = now;
        self.counters.control.heartbeats += 1;
        Ok(())
    }

    /// Checks a chunk and, if it passes, queues it for the next batch.
    /// `from_actor` is the actor id the transport vouches for (`None`
    /// where it cannot tell).
    pub fn offer(
        &mut self,
        chunk: TrajectoryChunk,
        from_actor: Option<u32>,
    ) -> Result<Accepted, Reject> {
        self.counters.received += 1;
        let (actor_id, run_id, seq) = (chunk.actor_id, chunk.run_id, chunk.seq);
        let reject = |reason, detail: String| Reject {
            reason,
            actor_id,
            run_id,
            seq,
            detail,
        };
        // A rejection charged to no run.
        let uncharged = |core: &mut Self, reason, detail| -> Result<Accepted, Reject> {
            core.counters.rejected.add(reason, 1);
            Err(reject(reason, detail))
        };
        if let Some(from) = from_actor
            && from != actor_id
        {
            let d = format!("the transport says it came from actor {from}");
            return uncharged(self, RejectReason::ActorMismatch, d);
        }
        let content = self.check_content(&chunk);
        let window = self.config.seq_window;
        if self.run_mut(actor_id, run_id).is_none() {
            // Nothing is stored about a run before a chunk of it passes.
            if let Err((reason, detail)) = content {
                return uncharged(self, reason, format!("{detail}; run not held"));
            }
            if seq >= window {
                let d = format!("a run not held starts at seq {seq}, window {window}");
                return uncharged(self, RejectReason::OutOfWindow, d);
            }
            if self.add_run(actor_id, run_id, seq == 0).is_err() {
                let d = format!("{} actor ids held", self.config.max_actors);
                return uncharged(self, RejectReason::TableFull, d);
            }
        }
        let now = self.clock_s;
        let run = find_run(&mut self.actors, actor_id, run_id).expect("held or just added");
        if seq < run.next_seq {
            run.duplicates += 1;
            let d = format!("seq below the next expected {}", run.next_seq);
            return uncharged(self, RejectReason::Duplicate, d);
        }
        let gap = seq - run.next_seq;
        let next = seq.checked_add(1);
        let (true, Some(next)) = (gap < window, next) else {
            let d = format!(
                "{gap} past the next expected seq {}, window {window}",
                run.next_seq
            );
            return uncharged(self, RejectReason::OutOfWindow, d);
        };
        // Both bounded: gap < window, and lost ≤ next_seq.
        run.lost += gap;
        run.next_seq = next;
        run.last_seen_s = now;
        self.counters.lost += gap;
        let verdict = if run.superseded {
            Err((
                RejectReason::StaleRun,
                "a newer run of this actor id exists".to_string(),
            ))
        } else {
            content
        };
        if let Err((reason, detail)) = verdict {
            run.rejected.add(reason, 1);
            self.counters.rejected.add(reason, 1);
            return Err(reject(reason, detail));
        }
        run.pending += 1;
        let continues = run.partials_next == Some(seq);
        let done = follow(&mut run.partials, continues, &chunk);
        run.partials_next = Some(next);
        let e = &mut self.counters.episodes;
        e.verified += done.verified.len() as u64;
        e.unverifiable += done.unverifiable;
        e.claimed += chunk.episodes.len() as u64;
        if done.unverifiable == 0 && claims_differ(&chunk, &done.verified) {
            e.mismatched_chunks += 1;
        }
        for &(ret, len) in &done.verified {
            push_recent(&mut self.recent, ret, len);
        }
        let samples = chunk.samples();
        self.pending.push_back(chunk);
        Ok(Accepted {
            samples,
            ready: self.ready(),
        })
    }

    /// The checks that need no run: shape, numbers, policy version.
    fn check_content(&self, c: &TrajectoryChunk) -> Result<(), (RejectReason, String)> {
        self.check_shape(c)
            .map_err(|d| (RejectReason::WrongShape, d))?;
        check_finite(c).map_err(|d| (RejectReason::NonFinite, d))?;
        if c.policy_version > self.version {
            return Err((
                RejectReason::FutureVersion,
                format!("policy v{}, learner at v{}", c.policy_version, self.version),
            ));
        }
        if c.policy_version.saturating_add(self.config.max_policy_lag) < self.version {
            return Err((
                RejectReason::Stale,
                format!(
                    "policy v{}, learner at v{}, max lag {}",
                    c.policy_version, self.version, self.config.max_policy_lag
                ),
            ));
        }
        Ok(())
    }

    fn check_shape(&self, c: &TrajectoryChunk) -> Result<(), String> {
        let a = &self.arch;
        let (t, n) = (c.steps as usize, c.num_envs());
        let (d, w) = (a.obs_dim, a.action_space.dim());
        let p = self.trainer.dist_width();
        let steps = self.config.steps_per_env();
        if t != steps {
            return Err(format!("{t} steps, the learner takes {steps}"));
        }
        if n == 0 {
            return Err("no environments".into());
        }
        let max_envs = self.config.max_chunk_envs as usize;
        if n > max_envs {
            return Err(format!("{n} envs, max_chunk_envs is {max_envs}"));
        }
        let mut ids = c.env_ids.clone();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("env id {} appears twice", w[0]));
        }
        if c.episodes.len() > t * n {
            return Err(format!(
                "{} episodes in {} samples",
                c.episodes.len(),
                t * n
            ));
        }
        let x = self.arch.extras_dim;
        for (what, got, want) in [
            ("obs_dim", c.obs_dim as usize, d),
            ("action_dim", c.action_dim as usize, w),
            ("dist_dim", c.dist_dim as usize, p),
            ("extras_dim", c.extras_dim as usize, x),
        ] {
            if got != want {
                return Err(format!("{what} {got}, the policy has {want}"));
            }
        }
        let s = t * n;
        let log_std = self.trainer.log_std_len(&self.arch.action_space);
        for (what, got, want) in [
            ("obs", c.obs.len(), s * d),
            ("actions", c.actions.len(), s * w),
            ("dist", c.dist.len(), s * p),
            ("log_std", c.log_std.len(), log_std),
            ("log_probs", c.log_probs.len(), s),
            ("values", c.values.len(), s),
            ("rewards", c.rewards.len(), s),
            ("truncation_values", c.truncation_values.len(), s),
            ("extras", c.extras.len(), s * x),
            ("terminated", c.terminated.len(), s),
            ("truncated", c.truncated.len(), s),
            ("last_values", c.last_values.len(), n),
        ] {
            if got != want {
                return Err(format!("`{what}` holds {got}, [T={t}, N={n}] needs {want}"));
            }
        }
        if let striker_tasks::ActionSpace::Discrete(k) = self.arch.action_space
            && let Some(i) = c
                .actions
                .iter()
                .position(|&x| !(x >= 0.0 && x < k as f32 && x.fract() == 0.0))
        {
            return Err(format!(
                "`actions`[{i}] = {} is not a choice of Discrete({k})",
                c.actions[i]
            ));
        }
        Ok(())
    }

    /// Σ envs of the pending chunks reach the batch (`ppo.num_envs`, for
    /// `distill` `distill.num_envs`).
    pub fn ready(&self) -> bool {
        self.pending.iter().map(|c| c.num_envs()).sum::<usize>() >= self.config.batch_envs()
    }

    /// Runs one update (PPO, or DAgger for `distill`) over the next batch
    /// if the pending chunks make one; `None` otherwise.
    pub fn update(&mut self) -> Result<Option<UpdateReport>, TrainError> {
        if !self.ready() {
            return Ok(None);
        }
        let mut envs = 0;
        let mut take = 0;
        while envs < self.config.batch_envs() {
            envs += self.pending[take].num_envs();
            take += 1;
        }
        let batch: Vec<TrajectoryChunk> = self.pending.drain(..take).collect();
        let mut log = IterationLog::default();
        let trained =
            self.trainer
                .update(&batch, envs, &self.config.ppo, &mut self.rng, &mut log)?;
        let lags: Vec<u64> = batch
            .iter()
            .map(|c| self.version - c.policy_version)
            .collect();
        let lag = LagStats {
            min: *lags.iter().min().expect("non-empty batch"),
            max: *lags.iter().max().expect("non-empty batch"),
            mean: lags.iter().sum::<u64>() as f64 / lags.len() as f64,
        };
        for c in &batch {
            if let Some(r) = self.run_mut(c.actor_id, c.run_id) {
                r.pending -= 1;
                r.applied += 1;
            }
        }
        let samples: usize = batch.iter().map(|c| c.samples()).sum();
        self.version += 1;
        self.counters.applied += batch.len() as u64;
        self.counters.samples_applied += samples as u64;
        self.counters.updates += 1;
        let (version, lag_max) = (self.version, self.config.max_policy_lag);
        let dropped_stale = self.drop_pending(
            |c| c.policy_version.saturating_add(lag_max) < version,
            RejectReason::Stale,
        );
        log.iteration = self.counters.updates as usize;
        log.env_steps = self.counters.samples_applied;
        (log.mean_return, log.mean_episode_length) = recent_means(&self.recent);
        Ok(Some(UpdateReport {
            version,
            log,
            lag,
            chunks: batch.len(),
            envs,
            samples,
            dropped_stale,
            counters: self.counters.clone(),
            distill: trained.distill,
            amp: trained.amp,
        }))
    }
}

/// Run (`actor_id`, `run_id`) among `actors`: one hash lookup, then at
/// most `max_runs_per_actor` entries.
fn find_run(
    actors: &mut HashMap<u32, Vec<RunState>>,
    actor_id: u32,
    run_id: u64,
) -> Option<&mut RunState> {
    actors
        .get_mut(&actor_id)?
        .iter_mut()
        .find(|r| r.run_id == run_id)
}

/// Names the first non-finite array of a chunk.
fn check_finite(c: &TrajectoryChunk) -> Result<(), String> {
    let episodes: Vec<f32> = c.episodes.iter().map(|e| e.0).collect();
    for (what, v) in [
        ("obs", &c.obs),
        ("actions", &c.actions),
        ("dist", &c.dist),
        ("log_std", &c.log_std),
        ("log_probs", &c.log_probs),
        ("values", &c.values),
        ("rewards", &c.rewards),
        ("truncation_values", &c.truncation_values),
        ("extras", &c.extras),
        ("last_values", &c.last_values),
        ("episodes", &episodes),
    ] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(format!("`{what}`[{i}] = {}", v[i]));
        }
    }
    Ok(())
}
