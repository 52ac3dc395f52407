//! Where every chunk went: reject reasons, counters, per-actor-run state
//! and the accounting identity.
//!
//! Every chunk message that reaches the learner is either *accepted* (it
//! waits in the batch: *pending*), later *applied* (used in an update) or
//! rejected with a [`RejectReason`]; a pending chunk can still be rejected
//! (`stale` after the version moved on, `stale_run` when its run is
//! superseded). Seq numbers a run skipped are counted as `lost`. Two
//! identities hold at all times ([`Accounting::check`]):
//!
//! ```text
//! messages:  received == applied + pending + Σ_{r ≠ lost} rejected[r]
//! per run:   next_seq == applied + pending + Σ_{r ≠ duplicate, malformed, actor_mismatch} rejected[r]
//!            sent     == next_seq + in_transit
//! ```
//!
//! where `next_seq` is one past the highest seq seen from the run, `sent`
//! is `max(chunks_sent of its last heartbeat, next_seq)` and `in_transit`
//! (`sent − next_seq`) the chunks the actor published that have not
//! arrived (yet). So summed over runs, `Σ sent == applied + pending +
//! rejected + in_transit`, with `rejected` counting each sent chunk once:
//! `duplicate` messages (a seq already accounted) are re-deliveries, and
//! `malformed` bytes and `actor_mismatch` forgeries belong to no run; they
//! are counted in `received` only. After a drain (every run sent its last
//! heartbeat and all of its chunks arrived) `in_transit` is 0.

use serde::{Deserialize, Serialize};

/// Why a chunk was not used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RejectReason {
    /// The bytes did not decode (counted by the caller, [`super::LearnerCore::count_malformed`]).
    Malformed,
    /// Steps, obs/action/dist widths or array lengths do not fit the policy.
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
    /// A seq already accounted (a duplicate, or a late arrival of one
    /// counted `lost`).
    Duplicate,
    /// Seq numbers skipped by a run (never arrived).
    Lost,
    /// A NaN/Inf in the chunk's numbers.
    NonFinite,
    /// Accepted and waiting in the batch when the learner checkpointed: a
    /// learner resumed from that checkpoint does not have it.
    Unsaved,
    /// Accepted and still waiting for a batch when the learner stopped.
    Unused,
}

impl RejectReason {
    pub const ALL: [RejectReason; 11] = [
        RejectReason::Malformed,
        RejectReason::WrongShape,
        RejectReason::ActorMismatch,
        RejectReason::StaleRun,
        RejectReason::Stale,
        RejectReason::FutureVersion,
        RejectReason::Duplicate,
        RejectReason::Lost,
        RejectReason::NonFinite,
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
            RejectReason::Lost => "lost",
            RejectReason::NonFinite => "non_finite",
            RejectReason::Unsaved => "unsaved",
            RejectReason::Unused => "unused",
        }
    }

    /// Counted against the sending run's `sent` (see the module doc).
    pub fn counts_as_sent(self) -> bool {
        !matches!(
            self,
            RejectReason::Duplicate | RejectReason::Malformed | RejectReason::ActorMismatch
        )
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
    pub lost: u64,
    pub non_finite: u64,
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
            RejectReason::Lost => &mut self.lost,
            RejectReason::NonFinite => &mut self.non_finite,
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
            RejectReason::Lost => self.lost,
            RejectReason::NonFinite => self.non_finite,
            RejectReason::Unsaved => self.unsaved,
            RejectReason::Unused => self.unused,
        }
    }
    pub fn add(&mut self, r: RejectReason, n: u64) {
        *self.slot(r) += n;
    }
    /// All reasons.
    pub fn total(&self) -> u64 {
        RejectReason::ALL.iter().map(|&r| self.get(r)).sum()
    }
    /// The reasons that count against a run's `sent`.
    pub fn total_sent(&self) -> u64 {
        RejectReason::ALL
            .iter()
            .filter(|r| r.counts_as_sent())
            .map(|&r| self.get(r))
            .sum()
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
    /// Samples (env steps) used in updates.
    pub samples_applied: u64,
    pub updates: u64,
}

/// What the learner knows about one run of one actor.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RunState {
    pub actor_id: u32,
    pub run_id: u64,
    /// A newer run of the same actor id appeared; this one's data is dropped.
    pub superseded: bool,
    /// This learner saw the run start (its Hello or its seq-0 chunk).
    pub fresh: bool,
    /// One past the highest seq seen.
    pub next_seq: u64,
    /// From the Hello (if it arrived): envs, threads, task, host, software.
    pub envs: u32,
    pub threads: u32,
    pub task: String,
    pub hostname: String,
    pub software: String,
    /// From the last heartbeat.
    pub chunks_sent: u64,
    pub env_steps: u64,
    pub policy_version: u64,
    pub steps_per_s: f32,
    pub rss_bytes: u64,
    pub heartbeats: u64,
    /// The final heartbeat (`last`) arrived.
    pub finished: bool,
    pub applied: u64,
    pub pending: u64,
    pub rejected: RejectCounts,
}

impl RunState {
    /// `max(chunks_sent, next_seq)`.
    pub fn sent(&self) -> u64 {
        self.chunks_sent.max(self.next_seq)
    }
    /// Published but not (yet) arrived.
    pub fn in_transit(&self) -> u64 {
        self.sent() - self.next_seq
    }
}

/// One run's line of the accounting.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct RunAccounting {
    pub actor_id: u32,
    pub run_id: u64,
    pub superseded: bool,
    pub finished: bool,
    pub sent: u64,
    pub applied: u64,
    pub pending: u64,
    /// Rejections that count against `sent` (every reason but duplicate,
    /// malformed, actor_mismatch; lost included).
    pub rejected: u64,
    pub lost: u64,
    pub in_transit: u64,
    pub duplicates: u64,
}

/// The whole accounting: totals and one line per run.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Accounting {
    pub runs: Vec<RunAccounting>,
    /// Σ runs' `sent`.
    pub sent: u64,
    pub received: u64,
    pub applied: u64,
    pub pending: u64,
    /// Σ runs' `rejected` (each sent chunk at most once).
    pub rejected: u64,
    pub in_transit: u64,
    /// Every rejection by reason (duplicates, malformed bytes and forged
    /// chunks included).
    pub reasons: RejectCounts,
}

impl Accounting {
    pub(crate) fn new(counters: &Counters, runs: &[RunState], pending: u64) -> Self {
        let lines: Vec<RunAccounting> = runs
            .iter()
            .map(|r| RunAccounting {
                actor_id: r.actor_id,
                run_id: r.run_id,
                superseded: r.superseded,
                finished: r.finished,
                sent: r.sent(),
                applied: r.applied,
                pending: r.pending,
                rejected: r.rejected.total_sent(),
                lost: r.rejected.lost,
                in_transit: r.in_transit(),
                duplicates: r.rejected.duplicate,
            })
            .collect();
        let sum = |f: fn(&RunAccounting) -> u64| lines.iter().map(f).sum::<u64>();
        Accounting {
            sent: sum(|r| r.sent),
            rejected: sum(|r| r.rejected),
            in_transit: sum(|r| r.in_transit),
            runs: lines,
            received: counters.received,
            applied: counters.applied,
            pending,
            reasons: counters.rejected.clone(),
        }
    }

    /// Checks both identities of the module doc; the error says which
    /// failed and by how much.
    pub fn check(&self) -> Result<(), String> {
        let r = &self.reasons;
        let not_lost = r.total() - r.lost;
        if self.received != self.applied + self.pending + not_lost {
            return Err(format!(
                "received {} != applied {} + pending {} + rejected (not lost) {not_lost}",
                self.received, self.applied, self.pending
            ));
        }
        for run in &self.runs {
            let accounted = run.applied + run.pending + run.rejected;
            if run.sent != accounted + run.in_transit {
                return Err(format!(
                    "actor {} run {:016x}: sent {} != applied {} + pending {} + rejected {} + in transit {}",
                    run.actor_id,
                    run.run_id,
                    run.sent,
                    run.applied,
                    run.pending,
                    run.rejected,
                    run.in_transit
                ));
            }
        }
        if self.sent != self.applied + self.pending + self.rejected + self.in_transit {
            return Err(format!(
                "Σ sent {} != applied {} + pending {} + rejected {} + in transit {} (a chunk without a run?)",
                self.sent, self.applied, self.pending, self.rejected, self.in_transit
            ));
        }
        Ok(())
    }
}
