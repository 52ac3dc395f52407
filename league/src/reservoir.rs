//! NFSP's supervised buffer `D_SL`, one per learning agent: a reservoir of
//! (observation, latent action) pairs from best-response play, kept by
//! Vitter's algorithm R (the `n`-th sample seen takes a uniformly drawn
//! slot with probability `K / n`; the first `K` fill the slots), so that
//! the retained samples are a uniform sample of the whole stream and the
//! average policy trained on them averages every best response so far.
//!
//! The reservoir lives in the league store (schema 3): its slots, the count
//! seen and the state of its random stream are written in the transaction
//! that adds a batch, so a server killed at any point continues, after a
//! restart, with exactly the reservoir and the stream it had acknowledged.
//! A capacity whose samples would not fit in the memory given for them
//! (the average policy trains on the reservoir in memory) is refused when
//! the reservoir is opened.

use crate::store::{Store, StoreError, Stored};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rusqlite::{OptionalExtension, params};

/// The paper's capacity per agent.
pub const DEFAULT_CAPACITY: u64 = 1_000_000;
/// The most floats one sample may hold (observation + action).
pub const MAX_SAMPLE_FLOATS: usize = 4096;

/// One reservoir's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct ReservoirSpec {
    pub agent: String,
    /// `K`, the slots.
    pub capacity: u64,
    pub obs_dim: usize,
    pub action_dim: usize,
    /// The seed of its slot draws.
    pub seed: u64,
}

impl ReservoirSpec {
    /// Bytes the full reservoir takes in memory (f32 samples).
    pub fn bytes(&self) -> u64 {
        self.capacity
            .saturating_mul(((self.obs_dim + self.action_dim) * 4) as u64)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ReservoirError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(
        "reservoir `{agent}`: {capacity} samples of {floats} floats take {need_mib} MiB, more than the {budget_mib} MiB given for it: lower the capacity or raise the memory budget"
    )]
    TooLarge {
        agent: String,
        capacity: u64,
        floats: usize,
        need_mib: u64,
        budget_mib: u64,
    },
    #[error("reservoir `{agent}`: {what}")]
    Invalid { agent: String, what: String },
    #[error("reservoir `{agent}` is stored with {stored}, not {asked}")]
    Mismatch {
        agent: String,
        stored: String,
        asked: String,
    },
}

/// An open reservoir: its spec, the samples seen so far, its stream, and
/// its slots in memory (the store's, read when it is opened and updated
/// after each commit: what the average policy trains on).
pub struct Reservoir {
    pub spec: ReservoirSpec,
    /// `n`, every sample ever offered.
    pub seen: u64,
    rng: ChaCha8Rng,
    held: Vec<Vec<f32>>,
}

impl Reservoir {
    /// The held samples, by slot (each the observation, then the action).
    pub fn held(&self) -> &[Vec<f32>] {
        &self.held
    }

    /// Samples held: `min(seen, K)`.
    pub fn len(&self) -> u64 {
        self.seen.min(self.spec.capacity)
    }
    pub fn is_empty(&self) -> bool {
        self.seen == 0
    }
}

fn invalid(agent: &str, what: String) -> ReservoirError {
    ReservoirError::Invalid {
        agent: agent.into(),
        what,
    }
}

impl Store {
    /// Opens agent `spec.agent`'s reservoir, creating it if absent; a
    /// stored one must have the same capacity and dimensions. Refused if
    /// it would not fit in `memory_budget` bytes.
    pub fn open_reservoir(
        &mut self,
        spec: &ReservoirSpec,
        memory_budget: u64,
    ) -> Result<Reservoir, ReservoirError> {
        let a = &spec.agent;
        if a.is_empty() || a.len() > crate::store::MAX_TEXT {
            return Err(invalid(a, "the agent name is empty or too long".into()));
        }
        let floats = spec.obs_dim + spec.action_dim;
        if spec.capacity == 0
            || spec.obs_dim == 0
            || spec.action_dim == 0
            || floats > MAX_SAMPLE_FLOATS
        {
            return Err(invalid(
                a,
                format!(
                    "capacity {} and dimensions {} + {}: all positive, at most {MAX_SAMPLE_FLOATS} floats",
                    spec.capacity, spec.obs_dim, spec.action_dim
                ),
            ));
        }
        if spec.bytes() > memory_budget {
            return Err(ReservoirError::TooLarge {
                agent: a.clone(),
                capacity: spec.capacity,
                floats,
                need_mib: spec.bytes() >> 20,
                budget_mib: memory_budget >> 20,
            });
        }
        let path = self.path().to_string();
        let sql = |source| StoreError::Sqlite {
            path: path.clone(),
            source,
        };
        let stored = self
            .conn()
            .query_row(
                "SELECT capacity, obs_dim, action_dim, seed, seen, word_pos FROM reservoirs WHERE agent = ?1",
                [a],
                |r| {
                    Ok((
                        r.get::<_, i64>(0)? as u64,
                        r.get::<_, i64>(1)? as usize,
                        r.get::<_, i64>(2)? as usize,
                        r.get::<_, i64>(3)? as u64,
                        r.get::<_, i64>(4)? as u64,
                        r.get::<_, String>(5)?,
                    ))
                },
            )
            .optional()
            .map_err(sql)?;
        match stored {
            Some((capacity, obs_dim, action_dim, seed, seen, word_pos)) => {
                let dims = |c, o, d| format!("capacity {c}, dimensions {o} + {d}");
                if (capacity, obs_dim, action_dim) != (spec.capacity, spec.obs_dim, spec.action_dim)
                {
                    return Err(ReservoirError::Mismatch {
                        agent: a.clone(),
                        stored: dims(capacity, obs_dim, action_dim),
                        asked: dims(spec.capacity, spec.obs_dim, spec.action_dim),
                    });
                }
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_word_pos(word_pos.parse().map_err(|_| {
                    invalid(
                        a,
                        format!("a stored stream position `{word_pos}` that does not parse"),
                    )
                })?);
                let mut r = Reservoir {
                    spec: ReservoirSpec {
                        seed,
                        ..spec.clone()
                    },
                    seen,
                    rng,
                    held: Vec::new(),
                };
                let slots = self.reservoir_samples(&r)?;
                if slots
                    .iter()
                    .enumerate()
                    .any(|(i, (slot, _))| *slot != i as u64)
                    || slots.len() as u64 != r.len()
                {
                    return Err(invalid(
                        a,
                        format!("{} slots stored for {} samples held", slots.len(), r.len()),
                    ));
                }
                r.held = slots.into_iter().map(|(_, v)| v).collect();
                Ok(r)
            }
            None => {
                self.conn()
                    .execute(
                        "INSERT INTO reservoirs (agent, capacity, obs_dim, action_dim, seed, seen, word_pos)
                         VALUES (?1, ?2, ?3, ?4, ?5, 0, '0')",
                        params![
                            a,
                            spec.capacity as i64,
                            spec.obs_dim as i64,
                            spec.action_dim as i64,
                            spec.seed as i64
                        ],
                    )
                    .map_err(sql)?;
                Ok(Reservoir {
                    spec: spec.clone(),
                    seen: 0,
                    rng: ChaCha8Rng::seed_from_u64(spec.seed),
                    held: Vec::new(),
                })
            }
        }
    }

    /// Offers `samples` (each `obs_dim + action_dim` finite floats: the
    /// observation, then the action) to `r` by algorithm R, in one
    /// transaction with the new count and stream state; returns how many
    /// took a slot. A bad sample refuses the whole batch, naming it.
    pub fn reservoir_add(
        &mut self,
        r: &mut Reservoir,
        samples: &[Vec<f32>],
    ) -> Result<u64, ReservoirError> {
        self.add_samples(r, None, samples).map(|(taken, _)| taken)
    }

    /// [`Store::reservoir_add`] of batch `seq` from `sender`, exactly once:
    /// batches of a sender are numbered 1, 2, ... and each is sent until
    /// it is acknowledged, so a batch at or below the sender's last stored
    /// one is a re-delivery (nothing changes, [`Stored::Duplicate`]), and
    /// one that skips a number is refused.
    pub fn reservoir_add_batch(
        &mut self,
        r: &mut Reservoir,
        sender: &str,
        seq: u64,
        samples: &[Vec<f32>],
    ) -> Result<Stored, ReservoirError> {
        if sender.is_empty() || sender.len() > crate::store::MAX_TEXT || seq == 0 {
            return Err(invalid(
                &r.spec.agent,
                format!("batch {seq} from {sender:?}: a sender name and a number from 1"),
            ));
        }
        self.add_samples(r, Some((sender, seq)), samples)
            .map(|(_, stored)| stored)
    }

    fn add_samples(
        &mut self,
        r: &mut Reservoir,
        batch: Option<(&str, u64)>,
        samples: &[Vec<f32>],
    ) -> Result<(u64, Stored), ReservoirError> {
        let floats = r.spec.obs_dim + r.spec.action_dim;
        for (i, s) in samples.iter().enumerate() {
            if s.len() != floats {
                return Err(invalid(
                    &r.spec.agent,
                    format!("sample {i} has {} floats, not {floats}", s.len()),
                ));
            }
            if let Some(j) = s.iter().position(|v| !v.is_finite()) {
                return Err(invalid(
                    &r.spec.agent,
                    format!("sample {i}: value {j} is {}", s[j]),
                ));
            }
        }
        // Draw on a copy: the stream moves only if the commit does.
        let (mut rng, mut seen, k) = (r.rng.clone(), r.seen, r.spec.capacity);
        let path = self.path().to_string();
        let sql = |source| StoreError::Sqlite {
            path: path.clone(),
            source,
        };
        let tx = self.conn_mut().transaction().map_err(sql)?;
        if let Some((sender, seq)) = batch {
            let last: u64 = tx
                .query_row(
                    "SELECT last_seq FROM reservoir_senders WHERE agent = ?1 AND sender = ?2",
                    params![r.spec.agent, sender],
                    |row| row.get::<_, i64>(0),
                )
                .optional()
                .map_err(sql)?
                .map_or(0, |v| v as u64);
            if seq <= last {
                return Ok((0, Stored::Duplicate));
            }
            if seq != last + 1 {
                return Err(invalid(
                    &r.spec.agent,
                    format!(
                        "batch {seq} from `{sender}` after its batch {last}: batches are sent in order"
                    ),
                ));
            }
            tx.execute(
                "INSERT OR REPLACE INTO reservoir_senders (agent, sender, last_seq) VALUES (?1, ?2, ?3)",
                params![r.spec.agent, sender, seq as i64],
            )
            .map_err(sql)?;
        }
        let mut taken = Vec::new();
        {
            let mut put = tx
                .prepare_cached(
                    "INSERT OR REPLACE INTO reservoir_slots (agent, slot, sample) VALUES (?1, ?2, ?3)",
                )
                .map_err(sql)?;
            for s in samples {
                seen += 1;
                let slot = if seen <= k {
                    Some(seen - 1)
                } else {
                    let j = rng.random_range(0..seen);
                    (j < k).then_some(j)
                };
                if let Some(slot) = slot {
                    let bytes: Vec<u8> = s.iter().flat_map(|v| v.to_le_bytes()).collect();
                    put.execute(params![r.spec.agent, slot as i64, bytes])
                        .map_err(sql)?;
                    taken.push((slot as usize, s));
                }
            }
        }
        tx.execute(
            "UPDATE reservoirs SET seen = ?2, word_pos = ?3 WHERE agent = ?1",
            params![r.spec.agent, seen as i64, rng.get_word_pos().to_string()],
        )
        .map_err(sql)?;
        tx.commit().map_err(sql)?;
        r.rng = rng;
        r.seen = seen;
        let n = taken.len() as u64;
        for (slot, s) in taken {
            if slot == r.held.len() {
                r.held.push(s.clone());
            } else {
                r.held[slot].clone_from(s);
            }
        }
        Ok((n, Stored::New))
    }

    /// Every held sample of `r`, by slot: `(slot, floats)`.
    pub fn reservoir_samples(&self, r: &Reservoir) -> Result<Vec<(u64, Vec<f32>)>, ReservoirError> {
        let path = self.path().to_string();
        let sql = |source| StoreError::Sqlite {
            path: path.clone(),
            source,
        };
        let mut st = self
            .conn()
            .prepare("SELECT slot, sample FROM reservoir_slots WHERE agent = ?1 ORDER BY slot")
            .map_err(sql)?;
        let rows = st
            .query_map([&r.spec.agent], |row| {
                let bytes: Vec<u8> = row.get(1)?;
                Ok((row.get::<_, i64>(0)? as u64, bytes))
            })
            .map_err(sql)?;
        let floats = r.spec.obs_dim + r.spec.action_dim;
        let mut out = Vec::new();
        for row in rows {
            let (slot, bytes) = row.map_err(sql)?;
            if bytes.len() != floats * 4 {
                return Err(invalid(
                    &r.spec.agent,
                    format!(
                        "slot {slot} holds {} bytes, not {}",
                        bytes.len(),
                        floats * 4
                    ),
                ));
            }
            let v = bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            out.push((slot, v));
        }
        Ok(out)
    }
}
