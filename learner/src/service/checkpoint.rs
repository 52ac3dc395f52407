//! Checkpoint and resume of a [`LearnerCore`], taken between updates.
//!
//! The safetensors file holds the [`ActorCritic`](crate::ppo::ActorCritic)
//! (networks, normaliser, both Adam states and the adaptive learning rate,
//! see `ppo::policy`) plus metadata:
//!
//! | key | value |
//! |---|---|
//! | `learner.version` | policy version |
//! | `learner.run_id` | learner run id (hex; a resumed learner keeps it) |
//! | `learner.rng` | the shuffle RNG: ChaCha8 seed (hex), stream, word position |
//! | `learner.counters` | [`Counters`] as JSON |
//! | `learner.runs` | the held [`RunState`]s as JSON (at most `max_actors · max_runs_per_actor`; runs let go are summed in the counters' `retired`) |
//! | `learner.recent` | the last 100 verified episodes as `[f64 bits, length]` pairs |
//! | `learner.config` | the [`LearnerServiceConfig`] it ran with (for reference) |
//!
//! Floats go through their bit patterns, so a resumed learner continues
//! bit-identically. Pending chunks are not stored: the resumed learner
//! counts them as rejected `unsaved` (the accounting stays balanced).
//! Restored runs lose their `fresh` mark (an actor may have restarted
//! while no learner listened), so any new run id of an actor supersedes.

use super::accounting::{Counters, RejectReason, RunState};
use super::config::LearnerServiceConfig;
use super::core::{CoreError, LearnerCore};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use striker_nn::{Checkpoint, CheckpointError};

/// Resuming failed: the file does not fit this configuration.
#[derive(Debug, thiserror::Error)]
pub enum ResumeError {
    #[error(transparent)]
    Core(#[from] CoreError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error("learner checkpoint: metadata `{key}`: {problem}")]
    Metadata { key: &'static str, problem: String },
}

#[derive(Serialize, Deserialize)]
struct RngState {
    seed: String,
    stream: u64,
    /// u128 as a decimal string (JSON numbers stop at 2^64).
    word_pos: String,
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(s: &str) -> Option<[u8; 32]> {
    if s.len() != 64 {
        return None;
    }
    let mut out = [0u8; 32];
    for (i, o) in out.iter_mut().enumerate() {
        *o = u8::from_str_radix(s.get(2 * i..2 * i + 2)?, 16).ok()?;
    }
    Some(out)
}

impl LearnerCore {
    /// Everything needed to continue bit-identically (see the module doc).
    pub fn save(&self) -> Checkpoint {
        let mut ck = Checkpoint::new();
        self.trainer.save(&mut ck);
        ck.set_metadata("learner.version", self.version.to_string());
        ck.set_metadata("learner.run_id", format!("{:016x}", self.learner_run_id));
        let rng = RngState {
            seed: hex(&self.rng.get_seed()),
            stream: self.rng.get_stream(),
            word_pos: self.rng.get_word_pos().to_string(),
        };
        ck.set_metadata("learner.rng", json(&rng));
        ck.set_metadata("learner.counters", json(&self.counters));
        ck.set_metadata("learner.runs", json(&self.runs()));
        let recent: Vec<(u64, usize)> =
            self.recent.iter().map(|&(r, l)| (r.to_bits(), l)).collect();
        ck.set_metadata("learner.recent", json(&recent));
        ck.set_metadata("learner.config", json(&self.config));
        ck
    }

    /// A core for `config` continuing from `ck` (written by
    /// [`LearnerCore::save`]): same policy, optimiser, version, run id,
    /// counters, runs and RNG position.
    /// A fresh core (version 0) whose networks start from `ck` (e.g. the
    /// packed warmup policy: self-play from the warmup), its optimisers
    /// fresh; names and shapes are checked.
    pub fn initialised(
        config: LearnerServiceConfig,
        learner_run_id: u64,
        ck: &Checkpoint,
    ) -> Result<Self, ResumeError> {
        let mut core = Self::new(config, learner_run_id)?;
        core.trainer.load_networks(ck)?;
        Ok(core)
    }

    pub fn load(config: LearnerServiceConfig, ck: &Checkpoint) -> Result<Self, ResumeError> {
        fn get<'a>(ck: &'a Checkpoint, key: &'static str) -> Result<&'a str, ResumeError> {
            ck.metadata(key).ok_or(ResumeError::Metadata {
                key,
                problem: "missing".into(),
            })
        }
        fn parse<T: serde::de::DeserializeOwned>(
            ck: &Checkpoint,
            key: &'static str,
        ) -> Result<T, ResumeError> {
            serde_json::from_str(get(ck, key)?).map_err(|e| ResumeError::Metadata {
                key,
                problem: format!("invalid JSON: {e}"),
            })
        }
        let bad = |key: &'static str, v: &str| ResumeError::Metadata {
            key,
            problem: format!("`{v}`"),
        };
        let v = get(ck, "learner.version")?;
        let version: u64 = v.parse().map_err(|_| bad("learner.version", v))?;
        let v = get(ck, "learner.run_id")?;
        let run_id = u64::from_str_radix(v, 16).map_err(|_| bad("learner.run_id", v))?;
        let mut core = LearnerCore::new(config, run_id)?;
        core.trainer.load(ck)?;
        let rng: RngState = parse(ck, "learner.rng")?;
        let seed = unhex(&rng.seed).ok_or_else(|| bad("learner.rng", &rng.seed))?;
        let word_pos: u128 = rng
            .word_pos
            .parse()
            .map_err(|_| bad("learner.rng", &rng.word_pos))?;
        core.rng = ChaCha8Rng::from_seed(seed);
        core.rng.set_stream(rng.stream);
        core.rng.set_word_pos(word_pos);
        core.version = version;
        core.counters = parse::<Counters>(ck, "learner.counters")?;
        let runs = parse::<Vec<RunState>>(ck, "learner.runs")?;
        let recent: Vec<(u64, usize)> = parse(ck, "learner.recent")?;
        core.recent = recent
            .into_iter()
            .map(|(r, l)| (f64::from_bits(r), l))
            .collect::<VecDeque<_>>();
        for mut r in runs {
            // Runs may have restarted while no learner listened (their
            // Hellos lost): the next run id seen of an actor supersedes.
            r.fresh = false;
            if r.pending > 0 {
                r.rejected.add(RejectReason::Unsaved, r.pending);
                core.counters.rejected.add(RejectReason::Unsaved, r.pending);
                r.pending = 0;
            }
            core.next_order = core.next_order.max(r.order.saturating_add(1));
            core.actors.entry(r.actor_id).or_default().push(r);
        }
        Ok(core)
    }
}

/// JSON of a metadata value (these plain-data types always serialise).
fn json<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).expect("plain data serialises")
}
