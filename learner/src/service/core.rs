//! [`LearnerCore`]: the learner as a pure state machine, no threads and no
//! I/O. The service loop ([`super::run`]) feeds it decoded messages; tests
//! feed it structs.
//!
//! ```text
//! offer(chunk) ─▶ checks ─▶ pending (arrival order) ─▶ update() when Σ envs ≥ ppo.num_envs
//!                   │                                    │  assemble [T, ΣN] → GAE → PPO → version += 1
//!                   ▼                                    ▼
//!               rejected[reason]          pending chunks now > max_policy_lag old → rejected[stale]
//! ```
//!
//! Checks, in order: the transport-vouched actor id (`actor_mismatch`);
//! the run (a run id not seen before for this actor id supersedes the
//! current run, whose pending chunks become `stale_run`, unless it shows
//! up mid-stream after the current run was seen starting: then it is a
//! straggler of an older run; chunks of a superseded run are `stale_run`); the seq (`duplicate` below the next
//! expected, a gap counts the skipped seqs `lost`); the shape
//! (`wrong_shape`: `T` must be `ppo.steps_per_env`, widths those of the
//! policy, every array its documented length); the numbers (`non_finite`);
//! the policy version (`future_version` above the current one, `stale`
//! below `current − max_policy_lag`). See [`super::accounting`] for the
//! identities the counters keep.
//!
//! A batch takes pending chunks in arrival order until they hold at least
//! `ppo.num_envs` environments; the update runs over all of their
//! `T·ΣN` samples (the minibatch count stays `ppo.minibatches`).

use super::accounting::{Accounting, Counters, RejectReason, RunState};
use super::batch::batch_returns;
use super::config::{LearnerConfigError, LearnerServiceConfig};
use crate::ppo::{ActorCritic, IterationLog, PpoConfig, TrainError, observe_rollout, ppo_update};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::VecDeque;
use striker_proto::{Heartbeat, Hello, PolicySnapshot, TrajectoryChunk};
use striker_tasks::policy::{AcWorkspace, PolicyArch, TASK_SPEC_KEY, snapshot_of};
use striker_tasks::rollout::{Rollout, push_recent, recent_means};
use striker_tasks::{EnvMaker, TaskRegistry, TaskSpec};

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
    /// Losses, KL, explained variance, returns of the last 100 episodes.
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
    pub(super) ac: ActorCritic,
    ws: AcWorkspace,
    pub(super) rng: ChaCha8Rng,
    pub(super) version: u64,
    pub(super) learner_run_id: u64,
    pub(super) runs: Vec<RunState>,
    pub(super) pending: VecDeque<TrajectoryChunk>,
    pub(super) counters: Counters,
    pub(super) recent: VecDeque<(f64, usize)>,
    ro: Rollout,
    last_values: Vec<f32>,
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
            env.obs_dim(),
            env.action_space(),
            &config.ppo.net(),
            config.ppo.steps_per_env,
        );
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let ac = ActorCritic::new(&config.ppo, arch.obs_dim, &arch.action_space, &mut rng);
        Ok(LearnerCore {
            config,
            arch,
            spec,
            envs,
            ac,
            ws: AcWorkspace::default(),
            rng,
            version: 0,
            learner_run_id,
            runs: Vec::new(),
            pending: VecDeque::new(),
            counters: Counters::default(),
            recent: VecDeque::new(),
            ro: Rollout::default(),
            last_values: Vec::new(),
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
    /// The policy being trained.
    pub fn policy(&self) -> &ActorCritic {
        &self.ac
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
    /// Every actor run seen, in order of first sight.
    pub fn runs(&self) -> &[RunState] {
        &self.runs
    }
    /// Chunks accepted and not yet used.
    pub fn pending_chunks(&self) -> usize {
        self.pending.len()
    }
    /// Mean return and length of the last 100 episodes of accepted chunks.
    pub fn recent_means(&self) -> (f64, f64) {
        recent_means(&self.recent)
    }
    /// Episodes in the window of [`LearnerCore::recent_means`].
    pub fn recent_episodes(&self) -> usize {
        self.recent.len()
    }
    /// The current policy as a snapshot.
    pub fn snapshot(&self) -> PolicySnapshot {
        let mut s = snapshot_of(
            &self.ac.policy,
            &self.arch,
            self.version,
            self.learner_run_id,
        );
        s.metadata.push((TASK_SPEC_KEY.into(), self.spec.to_toml()));
        s
    }
    /// The accounting of every chunk so far.
    pub fn accounting(&self) -> Accounting {
        Accounting::new(&self.counters, &self.runs, self.pending.len() as u64)
    }

    /// Counts bytes that did not decode as a message.
    pub fn count_malformed(&mut self) {
        self.counters.received += 1;
        self.counters.rejected.add(RejectReason::Malformed, 1);
    }

    /// Index of run (`actor_id`, `run_id`); a run not seen before is added
    /// and supersedes the actor's current run, whose pending chunks are
    /// rejected as `stale_run`. `fresh`: the message shows the run's start
    /// (a Hello, a chunk of seq 0). An unseen run that shows up mid-stream
    /// while the current run was seen starting is a straggler of an older
    /// run (the current one's Hello came after it): it is added already
    /// superseded instead.
    fn run_index(&mut self, actor_id: u32, run_id: u64, fresh: bool) -> usize {
        if let Some(i) = self
            .runs
            .iter()
            .position(|r| r.actor_id == actor_id && r.run_id == run_id)
        {
            self.runs[i].fresh |= fresh;
            return i;
        }
        let current = self
            .runs
            .iter()
            .position(|r| r.actor_id == actor_id && !r.superseded);
        let straggler = !fresh && current.is_some_and(|c| self.runs[c].fresh);
        if let (Some(c), false) = (current, straggler) {
            self.runs[c].superseded = true;
            let old = self.runs[c].run_id;
            self.drop_pending(
                |ch| ch.actor_id == actor_id && ch.run_id == old,
                RejectReason::StaleRun,
            );
        }
        self.runs.push(RunState {
            actor_id,
            run_id,
            superseded: straggler,
            fresh,
            ..RunState::default()
        });
        self.runs.len() - 1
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
        let mut dropped = 0;
        let runs = &mut self.runs;
        let counters = &mut self.counters;
        self.pending.retain(|c| {
            if !which(c) {
                return true;
            }
            if let Some(r) = runs
                .iter_mut()
                .find(|r| r.actor_id == c.actor_id && r.run_id == c.run_id)
            {
                r.pending -= 1;
                r.rejected.add(reason, 1);
            }
            counters.rejected.add(reason, 1);
            dropped += 1;
            false
        });
        dropped
    }

    /// A run announced itself (it may supersede the actor's previous run).
    pub fn hello(&mut self, h: &Hello) {
        let i = self.run_index(h.actor_id, h.run_id, true);
        let r = &mut self.runs[i];
        r.envs = h.envs;
        r.threads = h.threads;
        r.task = h.task.clone();
        r.hostname = h.hostname.clone();
        r.software = h.software.clone();
    }

    /// Liveness and load of a run.
    pub fn heartbeat(&mut self, hb: &Heartbeat) {
        let i = self.run_index(hb.actor_id, hb.run_id, false);
        let r = &mut self.runs[i];
        r.chunks_sent = r.chunks_sent.max(hb.chunks_sent);
        r.env_steps = hb.env_steps;
        r.policy_version = hb.policy_version;
        r.steps_per_s = hb.steps_per_s;
        r.rss_bytes = hb.rss_bytes;
        r.heartbeats += 1;
        r.finished |= hb.last;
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
        if let Some(from) = from_actor
            && from != actor_id
        {
            self.counters.rejected.add(RejectReason::ActorMismatch, 1);
            return Err(reject(
                RejectReason::ActorMismatch,
                format!("the transport says it came from actor {from}"),
            ));
        }
        let i = self.run_index(actor_id, run_id, seq == 0);
        let verdict = self.check(&chunk, i);
        let run = &mut self.runs[i];
        if let Err((reason, detail)) = verdict {
            run.rejected.add(reason, 1);
            self.counters.rejected.add(reason, 1);
            return Err(reject(reason, detail));
        }
        run.pending += 1;
        for &(ret, len) in &chunk.episodes {
            push_recent(&mut self.recent, ret as f64, len as usize);
        }
        let samples = chunk.samples();
        self.pending.push_back(chunk);
        Ok(Accepted {
            samples,
            ready: self.ready(),
        })
    }

    /// The checks after the actor id, in order; advances the run's seq.
    fn check(&mut self, c: &TrajectoryChunk, i: usize) -> Result<(), (RejectReason, String)> {
        let run = &mut self.runs[i];
        if c.seq < run.next_seq {
            return Err((
                RejectReason::Duplicate,
                format!("seq below the next expected {}", run.next_seq),
            ));
        }
        if c.seq > run.next_seq {
            let gap = c.seq - run.next_seq;
            run.rejected.add(RejectReason::Lost, gap);
            self.counters.rejected.add(RejectReason::Lost, gap);
        }
        run.next_seq = c.seq + 1;
        if run.superseded {
            return Err((
                RejectReason::StaleRun,
                "a newer run of this actor id exists".into(),
            ));
        }
        self.check_shape(c)
            .map_err(|d| (RejectReason::WrongShape, d))?;
        check_finite(c).map_err(|d| (RejectReason::NonFinite, d))?;
        if c.policy_version > self.version {
            return Err((
                RejectReason::FutureVersion,
                format!("policy v{}, learner at v{}", c.policy_version, self.version),
            ));
        }
        if c.policy_version + self.config.max_policy_lag < self.version {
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
        let p = self.ac.policy.actor.dist_width();
        if t != self.config.ppo.steps_per_env {
            return Err(format!(
                "{t} steps, the learner takes {}",
                self.config.ppo.steps_per_env
            ));
        }
        if n == 0 {
            return Err("no environments".into());
        }
        for (what, got, want) in [
            ("obs_dim", c.obs_dim as usize, d),
            ("action_dim", c.action_dim as usize, w),
            ("dist_dim", c.dist_dim as usize, p),
        ] {
            if got != want {
                return Err(format!("{what} {got}, the policy has {want}"));
            }
        }
        let s = t * n;
        let gaussian = matches!(
            self.arch.action_space,
            striker_tasks::ActionSpace::Box { .. }
        );
        let log_std = if gaussian { w } else { 0 };
        for (what, got, want) in [
            ("obs", c.obs.len(), s * d),
            ("actions", c.actions.len(), s * w),
            ("dist", c.dist.len(), s * p),
            ("log_std", c.log_std.len(), log_std),
            ("log_probs", c.log_probs.len(), s),
            ("values", c.values.len(), s),
            ("rewards", c.rewards.len(), s),
            ("truncation_values", c.truncation_values.len(), s),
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

    /// Σ envs of the pending chunks reach `ppo.num_envs`.
    pub fn ready(&self) -> bool {
        self.pending.iter().map(|c| c.num_envs()).sum::<usize>() >= self.config.ppo.num_envs
    }

    /// Runs one PPO update over the next batch if the pending chunks make
    /// one; `None` otherwise.
    pub fn update(&mut self) -> Result<Option<UpdateReport>, TrainError> {
        if !self.ready() {
            return Ok(None);
        }
        let mut envs = 0;
        let mut take = 0;
        while envs < self.config.ppo.num_envs {
            envs += self.pending[take].num_envs();
            take += 1;
        }
        let batch: Vec<TrajectoryChunk> = self.pending.drain(..take).collect();
        let refs: Vec<&TrajectoryChunk> = batch.iter().collect();
        let ppo = PpoConfig {
            num_envs: envs,
            ..self.config.ppo.clone()
        };
        let mut log = IterationLog {
            explained_variance: batch_returns(&refs, &ppo, &mut self.ro, &mut self.last_values),
            ..IterationLog::default()
        };
        ppo_update(
            &mut self.ac,
            &mut self.ws,
            &self.ro,
            &ppo,
            &mut self.rng,
            &mut log,
        )?;
        // As the local trainer: the normaliser holds still over the batch
        // and its update, and takes the batch in afterwards.
        observe_rollout(&mut self.ac, &self.ro);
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
            if let Some(r) = self
                .runs
                .iter_mut()
                .find(|r| r.actor_id == c.actor_id && r.run_id == c.run_id)
            {
                r.pending -= 1;
                r.applied += 1;
            }
        }
        let samples = self.ro.len();
        self.version += 1;
        self.counters.applied += batch.len() as u64;
        self.counters.samples_applied += samples as u64;
        self.counters.updates += 1;
        let (version, lag_max) = (self.version, self.config.max_policy_lag);
        let dropped_stale = self.drop_pending(
            |c| c.policy_version + lag_max < version,
            RejectReason::Stale,
        );
        log.iteration = self.counters.updates as usize;
        log.env_steps = self.counters.samples_applied;
        (log.mean_return, log.mean_episode_length) = recent_means(&self.recent);
        log.learning_rate = self.ac.actor_opt.lr();
        Ok(Some(UpdateReport {
            version,
            log,
            lag,
            chunks: batch.len(),
            envs,
            samples,
            dropped_stale,
            counters: self.counters.clone(),
        }))
    }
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
        ("last_values", &c.last_values),
        ("episodes", &episodes),
    ] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(format!("`{what}`[{i}] = {}", v[i]));
        }
    }
    Ok(())
}
