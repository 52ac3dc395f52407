//! Where every chunk went: reject reasons, counters, per-actor-run state
//! and the accounting identities.
//!
//! Every chunk message that reaches the learner is either *accepted* (it
//! waits in the batch: *pending*), later *applied* (used in an update) or
//! rejected with a [`RejectReason`]; a pending chunk can still be rejected
//! (`stale` after the version moved on, `stale_run` when its run is
//! superseded, `expired` when its run goes idle). A rejection is
//! *charged* to a run when the chunk is one of that run's seqs taken in
//! order (wrong shape, non-finite, stale, ...); it is charged to no run
//! when the chunk cannot be one of the run's sent chunks (`duplicate`,
//! `out_of_window`, `actor_mismatch`, `malformed`, `table_full`, and any
//! chunk of a run the learner does not hold, which creates nothing).
//!
//! What a run *sent* is the actor's own count: the largest `chunks_sent`
//! of its heartbeats (its final heartbeat, `last`, carries the final
//! count). Seqs a run skipped (a jump inside `seq_window`) are counted
//! `lost`: known missing, not accounted. Per run:
//!
//! ```text
//! next_seq    == applied + pending + rejected (charged) + lost       (bookkeeping, always)
//! accounted   =  applied + pending + rejected (charged)
//! unaccounted =  sent − accounted   where sent > accounted  (published, never arrived: lost or in transit)
//! unannounced =  accounted − sent   where accounted > sent  (arrived beyond the actor's count so far)
//! ```
//!
//! and for all messages `received == applied + pending + Σ rejected[r]`.
//! Runs the learner lets go (a superseded run beyond `max_runs_per_actor`,
//! a run idle for `run_idle_s`) are folded into [`RunTotals`] (`retired`)
//! so that the sums still cover them. [`Accounting::check_consistent`]
//! checks the bookkeeping at any time; [`Accounting::check`] also demands
//! that nothing is unaccounted, which is what "the identity holds" means
//! after a drained stop (every live run said its final count and all of
//! it arrived).

use serde::{Deserialize, Serialize};

/// Why a chunk was not used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RejectReason {
    /// The bytes did not decode, or exceed the limits derived from the
    /// task's shapes (counted by the caller, [`super::LearnerCore::count_malformed`]).
    Malformed,
    /// Steps, env count, obs/action/dist widths or array lengths do not
    /// fit the policy, or env ids repeat.
    WrongShape,
    /// `chunk.actor_id` differs from the actor id the transport vouches for.
    ActorMismatch,
    /// The chunk's run was superseded by a newer run of the same actor id
    /// (the actor restarted); its queued data is dropped too (SEED RL).
    StaleRun,
    /// Produced by a policy more than `max_policy_lag` versions old.
    Stale,
    /// Claims a policy version the learner has not published.
    FutureVersion,
    /// A seq already accounted (a re-delivery, or a late arrival of one
    /// counted `lost`).
    Duplicate,
    /// The seq jumps `seq_window` or more past the run's next expected
    /// one (or a run not held starts that far from 0).
    OutOfWindow,
    /// A new actor id while `max_actors` actor ids are held.
    TableFull,
    /// A NaN/Inf in the chunk's numbers.
    NonFinite,
    /// Accepted and waiting in the batch when its run went idle for
    /// `run_idle_s` and was let go.
    Expired,
    /// Accepted and waiting in the batch when the learner checkpointed: a
    /// learner resumed from that checkpoint does not have it.
    Unsaved,
    /// Accepted and still waiting for a batch when the learner stopped.
    Unused,
}

impl RejectReason {
    pub const ALL: [RejectReason; 13] = [
        RejectReason::Malformed,
        RejectReason::WrongShape,
        RejectReason::ActorMismatch,
        RejectReason::StaleRun,
        RejectReason::Stale,
        RejectReason::FutureVersion,
        RejectReason::Duplicate,
        RejectReason::OutOfWindow,
        RejectReason::TableFull,
        RejectReason::NonFinite,
        RejectReason::Expired,
        RejectReason::Unsaved,
        RejectReason::Unused,
    ];

    /// The snake_case name used in logs and status.
    pub fn name(self) -> &'static str {
        match self {
            RejectReason::Malformed => "malformed",
            RejectReason::WrongShape => "wrong_shape",
            RejectReason::ActorMismatch => "actor_mismatch",
            RejectReason::StaleRun => "stale_run",
            RejectReason::Stale => "stale",
            RejectReason::FutureVersion => "future_version",
            RejectReason::Duplicate => "duplicate",
            RejectReason::OutOfWindow => "out_of_window",
            RejectReason::TableFull => "table_full",
            RejectReason::NonFinite => "non_finite",
            RejectReason::Expired => "expired",
            RejectReason::Unsaved => "unsaved",
            RejectReason::Unused => "unused",
        }
    }
}

/// Rejections per reason.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct RejectCounts {
    pub malformed: u64,
    pub wrong_shape: u64,
    pub actor_mismatch: u64,
    pub stale_run: u64,
    pub stale: u64,
    pub future_version: u64,
    pub duplicate: u64,
    pub out_of_window: u64,
    pub table_full: u64,
    pub non_finite: u64,
    pub expired: u64,
    pub unsaved: u64,
    pub unused: u64,
}

impl RejectCounts {
    fn slot(&mut self, r: RejectReason) -> &mut u64 {
        match r {
            RejectReason::Malformed => &mut self.malformed,
            RejectReason::WrongShape => &mut self.wrong_shape,
            RejectReason::ActorMismatch => &mut self.actor_mismatch,
            RejectReason::StaleRun => &mut self.stale_run,
            RejectReason::Stale => &mut self.stale,
            RejectReason::FutureVersion => &mut self.future_version,
            RejectReason::Duplicate => &mut self.duplicate,
            RejectReason::OutOfWindow => &mut self.out_of_window,
            RejectReason::TableFull => &mut self.table_full,
            RejectReason::NonFinite => &mut self.non_finite,
            RejectReason::Expired => &mut self.expired,
            RejectReason::Unsaved => &mut self.unsaved,
            RejectReason::Unused => &mut self.unused,
        }
    }
    /// The count for `r`.
    pub fn get(&self, r: RejectReason) -> u64 {
        match r {
            RejectReason::Malformed => self.malformed,
            RejectReason::WrongShape => self.wrong_shape,
            RejectReason::ActorMismatch => self.actor_mismatch,
            RejectReason::StaleRun => self.stale_run,
            RejectReason::Stale => self.stale,
            RejectReason::FutureVersion => self.future_version,
            RejectReason::Duplicate => self.duplicate,
            RejectReason::OutOfWindow => self.out_of_window,
            RejectReason::TableFull => self.table_full,
            RejectReason::NonFinite => self.non_finite,
            RejectReason::Expired => self.expired,
            RejectReason::Unsaved => self.unsaved,
            RejectReason::Unused => self.unused,
        }
    }
    /// Counts `n` more rejections for `r` (`n` is a count of messages the
    /// learner holds or held, far from 2^64).
    pub fn add(&mut self, r: RejectReason, n: u64) {
        *self.slot(r) += n;
    }
    /// All reasons.
    pub fn total(&self) -> u64 {
        RejectReason::ALL.iter().map(|&r| self.get(r)).sum()
    }
}

/// Hellos and heartbeats: taken, and refused by reason. A refused one
/// changes nothing but these counts.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct ControlCounts {
    pub hellos: u64,
    pub heartbeats: u64,
    /// The actor id differs from the one the transport vouches for.
    pub actor_mismatch: u64,
    /// A hello for another task than the learner's.
    pub wrong_task: u64,
    /// A hello string longer than the decoder's limit, a non-finite
    /// `steps_per_s`.
    pub invalid: u64,
    /// A heartbeat of a run the learner does not hold (no hello and no
    /// chunk of it was taken, or it was let go): nothing is stored.
    pub unknown_run: u64,
    /// A heartbeat whose `chunks_sent` is `seq_window` or more past the
    /// run's next expected seq.
    pub out_of_window: u64,
    /// A hello of a new actor id while `max_actors` are held.
    pub table_full: u64,
}

impl ControlCounts {
    /// Every refused control message.
    pub fn refused(&self) -> u64 {
        self.actor_mismatch
            + self.wrong_task
            + self.invalid
            + self.unknown_run
            + self.out_of_window
            + self.table_full
    }
}

/// Episodes as the learner recomputed them from accepted chunks' rewards
/// and done flags, beside what the chunks claimed (`episodes` field,
/// used for nothing but this cross-check).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct EpisodeCounts {
    /// Episodes seen whole (start and end) in consecutive accepted chunks
    /// of one run: these feed the returns window and `target_return`.
    pub verified: u64,
    /// Episodes that ended but whose start the learner did not see (the
    /// run's first chunk arrived mid-episode, or a chunk in between was
    /// not accepted): not used.
    pub unverifiable: u64,
    /// Episodes the accepted chunks claimed.
    pub claimed: u64,
    /// Accepted chunks in which every ending episode was verifiable but
    /// the claimed episodes differ (count, or sum of returns beyond f32
    /// rounding).
    pub mismatched_chunks: u64,
}

/// Sums over runs the learner let go.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct RunTotals {
    pub runs: u64,
    pub sent: u64,
    pub applied: u64,
    pub rejected: u64,
    pub lost: u64,
    pub unaccounted: u64,
    pub unannounced: u64,
}

impl RunTotals {
    fn add(&mut self, r: &RunAccounting) {
        self.runs += 1;
        self.sent = self.sent.saturating_add(r.sent);
        self.applied += r.applied;
        self.rejected += r.rejected;
        self.lost += r.lost;
        self.unaccounted = self.unaccounted.saturating_add(r.unaccounted);
        self.unannounced += r.unannounced;
    }
}

/// The learner's message counters.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Counters {
    /// Chunk messages offered, malformed bytes included.
    pub received: u64,
    /// Chunks used in an update.
    pub applied: u64,
    pub rejected: RejectCounts,
    /// Seqs skipped by runs (jumps inside `seq_window`); never arrived.
    pub lost: u64,
    /// Samples (env steps) used in updates.
    pub samples_applied: u64,
    pub updates: u64,
    pub control: ControlCounts,
    pub episodes: EpisodeCounts,
    /// Runs let go (superseded beyond `max_runs_per_actor`, or idle).
    pub retired: RunTotals,
}

/// An episode in progress in one env of a run, summed from the chunks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Partial {
    pub env_id: u32,
    /// Σ rewards so far, as f64 bits (a resumed learner continues exactly).
    pub return_bits: u64,
    pub length: u64,
    /// The learner saw the episode start.
    pub start_seen: bool,
}

/// What the learner knows about one run of one actor.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RunState {
    pub actor_id: u32,
    pub run_id: u64,
    /// Order of creation among this learner's runs.
    pub order: u64,
    /// A newer run of the same actor id appeared; this one's data is dropped.
    pub superseded: bool,
    /// This learner saw the run start (its Hello or its seq-0 chunk).
    pub fresh: bool,
    /// One past the highest seq taken in order.
    pub next_seq: u64,
    /// From the Hello (if it arrived): envs, threads, task, host, software.
    pub envs: u32,
    pub threads: u32,
    pub task: String,
    pub hostname: String,
    pub software: String,
    /// The largest `chunks_sent` of its heartbeats: what it says it sent.
    pub chunks_sent: u64,
    /// From the last heartbeat.
    pub env_steps: u64,
    pub policy_version: u64,
    pub steps_per_s: f32,
    pub rss_bytes: u64,
    pub heartbeats: u64,
    /// The final heartbeat (`last`) arrived.
    pub finished: bool,
    pub applied: u64,
    pub pending: u64,
    /// Rejections charged to this run.
    pub rejected: RejectCounts,
    /// Seqs this run skipped.
    pub lost: u64,
    /// Duplicates of its seqs (charged to no run).
    pub duplicates: u64,
    /// Episodes in progress per env of its last accepted chunk.
    pub partials: Vec<Partial>,
    /// The seq the partials continue with (`None`: start afresh).
    pub partials_next: Option<u64>,
    /// The core's clock at its last accepted message (not saved: a
    /// resumed learner counts its runs as seen when it loads them).
    #[serde(skip)]
    pub last_seen_s: f64,
}

impl RunState {
    /// Chunks of this run that arrived in order and were counted.
    pub fn accounted(&self) -> u64 {
        self.applied + self.pending + self.rejected.total()
    }
    /// What it says it sent that has not been accounted.
    pub fn unaccounted(&self) -> u64 {
        self.chunks_sent.saturating_sub(self.accounted())
    }
    /// What was accounted beyond what it says it sent (so far).
    pub fn unannounced(&self) -> u64 {
        self.accounted().saturating_sub(self.chunks_sent)
    }
    /// Its line of the accounting.
    pub fn line(&self) -> RunAccounting {
        RunAccounting {
            actor_id: self.actor_id,
            run_id: self.run_id,
            superseded: self.superseded,
            finished: self.finished,
            sent: self.chunks_sent,
            next_seq: self.next_seq,
            applied: self.applied,
            pending: self.pending,
            rejected: self.rejected.total(),
            lost: self.lost,
            unaccounted: self.unaccounted(),
            unannounced: self.unannounced(),
            duplicates: self.duplicates,
        }
    }
    /// Folds the run into `totals` (the run is let go; nothing pending).
    pub(super) fn retire_into(&self, totals: &mut RunTotals) {
        totals.add(&self.line());
    }
}

/// One run's line of the accounting.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct RunAccounting {
    pub actor_id: u32,
    pub run_id: u64,
    pub superseded: bool,
    pub finished: bool,
    /// The actor's own count (largest `chunks_sent` of its heartbeats).
    pub sent: u64,
    /// One past the highest seq taken in order.
    pub next_seq: u64,
    pub applied: u64,
    pub pending: u64,
    /// Rejections charged to the run.
    pub rejected: u64,
    /// Seqs skipped (part of `unaccounted` while `sent` covers them).
    pub lost: u64,
    pub unaccounted: u64,
    pub unannounced: u64,
    pub duplicates: u64,
}

/// The whole accounting: totals and one line per held run.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Accounting {
    /// The runs held, in order of creation.
    pub runs: Vec<RunAccounting>,
    /// Runs let go, summed.
    pub retired: RunTotals,
    /// Σ over held and retired runs of what the actors say they sent.
    pub sent: u64,
    pub received: u64,
    pub applied: u64,
    pub pending: u64,
    /// Σ rejections charged to runs (each sent chunk at most once).
    pub rejected: u64,
    pub lost: u64,
    /// Σ runs' `unaccounted`: 0 after a drained stop, or chunks are missing.
    pub unaccounted: u64,
    pub unannounced: u64,
    /// Every rejection by reason (the uncharged ones included).
    pub reasons: RejectCounts,
    pub control: ControlCounts,
    pub episodes: EpisodeCounts,
}

impl Accounting {
    pub(crate) fn new<'a>(
        counters: &Counters,
        runs: impl Iterator<Item = &'a RunState>,
        pending: u64,
    ) -> Self {
        let mut held: Vec<&RunState> = runs.collect();
        held.sort_by_key(|r| r.order);
        let lines: Vec<RunAccounting> = held.iter().map(|r| r.line()).collect();
        let t = &counters.retired;
        let sum = |f: fn(&RunAccounting) -> u64, retired: u64| {
            lines
                .iter()
                .map(f)
                .fold(retired, |a, b| a.saturating_add(b))
        };
        Accounting {
            sent: sum(|r| r.sent, t.sent),
            rejected: sum(|r| r.rejected, t.rejected),
            lost: sum(|r| r.lost, t.lost),
            unaccounted: sum(|r| r.unaccounted, t.unaccounted),
            unannounced: sum(|r| r.unannounced, t.unannounced),
            runs: lines,
            retired: t.clone(),
            received: counters.received,
            applied: counters.applied,
            pending,
            reasons: counters.rejected.clone(),
            control: counters.control.clone(),
            episodes: counters.episodes.clone(),
        }
    }

    /// The bookkeeping identities of the module doc, true at all times;
    /// the error says which failed and by how much.
    pub fn check_consistent(&self) -> Result<(), String> {
        let rejected = self.reasons.total();
        if self.received != self.applied + self.pending + rejected {
            return Err(format!(
                "received {} != applied {} + pending {} + rejected {rejected}",
                self.received, self.applied, self.pending
            ));
        }
        for run in &self.runs {
            let taken = run.applied + run.pending + run.rejected + run.lost;
            if run.next_seq != taken {
                return Err(format!(
                    "actor {} run {:016x}: next seq {} != applied {} + pending {} + rejected {} + lost {}",
                    run.actor_id,
                    run.run_id,
                    run.next_seq,
                    run.applied,
                    run.pending,
                    run.rejected,
                    run.lost
                ));
            }
        }
        let applied = self.runs.iter().map(|r| r.applied).sum::<u64>() + self.retired.applied;
        let pending = self.runs.iter().map(|r| r.pending).sum::<u64>();
        if applied != self.applied || pending != self.pending {
            return Err(format!(
                "runs hold applied {applied}, pending {pending}; the learner counted applied {}, pending {}",
                self.applied, self.pending
            ));
        }
        if self.rejected > rejected {
            return Err(format!(
                "runs were charged {} rejections, only {rejected} were counted",
                self.rejected
            ));
        }
        Ok(())
    }

    /// [`Accounting::check_consistent`] and nothing unaccounted: every
    /// chunk an actor says it sent was applied or rejected with a reason.
    pub fn check(&self) -> Result<(), String> {
        self.check_consistent()?;
        if self.unaccounted == 0 {
            return Ok(());
        }
        let worst = self.runs.iter().max_by_key(|r| r.unaccounted);
        let example = worst.filter(|r| r.unaccounted > 0).map_or_else(
            || format!("{} in runs let go", self.retired.unaccounted),
            |r| {
                format!(
                    "actor {} run {:016x} sent {}, applied {} + pending {} + rejected {}",
                    r.actor_id, r.run_id, r.sent, r.applied, r.pending, r.rejected
                )
            },
        );
        Err(format!(
            "{} chunks the actors counted as sent are unaccounted ({} of them skipped seqs); e.g. {example}",
            self.unaccounted, self.lost
        ))
    }
}
