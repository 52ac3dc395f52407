//! Tournament manifests (TOML) and the bouts they schedule.
//!
//! ```toml
//! name = "warmup-rr"
//! participants = ["latent", "latent-no-amp", "raw", "raw-amp", "standing", "boxer"]
//! format = "round-robin"        # or "gauntlet" with challenger = "NAME"
//! bouts_per_pairing = 100       # even: pairs with the corners swapped
//! seed = 1
//! engine = "mujoco"
//! ```
//!
//! A pairing `p` (its two participants in manifest order) plays rounds
//! `r = 0 .. bouts_per_pairing / 2`; each round is a pair of bouts on one
//! seed, `seed_of(seed, p, r)`, corner 0 with the first participant red and
//! corner 1 with the corners swapped. A bout's id is
//! [`bout_id`](crate::store::bout_id)`(name, p, r, corner)`, so the store is
//! the tournament's progress: [`pending`] is what it has not stored yet.

use crate::store::{Store, StoreError, bout_id};
use serde::Deserialize;

/// The most bouts one pairing may ask for.
pub const MAX_BOUTS_PER_PAIRING: u32 = 1_000_000;
/// The most participants of a tournament.
pub const MAX_PARTICIPANTS: usize = 256;

/// A tournament's manifest.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub name: String,
    /// Participant names as registered in the store.
    pub participants: Vec<String>,
    pub format: Format,
    /// For a gauntlet: the challenger, who meets every other participant.
    #[serde(default)]
    pub challenger: Option<String>,
    pub bouts_per_pairing: u32,
    pub seed: u64,
    pub engine: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    RoundRobin,
    Gauntlet,
}

#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    #[error("tournament manifest: {0}")]
    Parse(String),
    #[error("tournament `{name}`: {problem}")]
    Invalid { name: String, problem: String },
}

/// One scheduled bout.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scheduled {
    pub id: String,
    pub pairing: u32,
    pub round: u32,
    pub corner: u8,
    pub red: String,
    pub blue: String,
    pub seed: u64,
}

impl Manifest {
    pub fn parse(text: &str) -> Result<Manifest, ManifestError> {
        let m: Manifest = toml::from_str(text).map_err(|e| ManifestError::Parse(e.to_string()))?;
        m.validate()?;
        Ok(m)
    }

    fn validate(&self) -> Result<(), ManifestError> {
        let bad = |problem: String| ManifestError::Invalid {
            name: self.name.clone(),
            problem,
        };
        if self.name.is_empty() || self.name.contains('/') || self.name.len() > 200 {
            return Err(bad("the name must be 1–200 characters without `/`".into()));
        }
        let n = self.participants.len();
        if !(2..=MAX_PARTICIPANTS).contains(&n) {
            return Err(bad(format!("{n} participants (2 to {MAX_PARTICIPANTS})")));
        }
        let mut seen = std::collections::BTreeSet::new();
        for p in &self.participants {
            if p.is_empty() || !seen.insert(p) {
                return Err(bad(format!("participant `{p}` is empty or listed twice")));
            }
        }
        let b = self.bouts_per_pairing;
        if b == 0 || b % 2 == 1 || b > MAX_BOUTS_PER_PAIRING {
            return Err(bad(format!(
                "bouts_per_pairing = {b}: an even number from 2 to {MAX_BOUTS_PER_PAIRING}"
            )));
        }
        match (self.format, &self.challenger) {
            (Format::Gauntlet, Some(c)) if self.participants.contains(c) => Ok(()),
            (Format::Gauntlet, c) => Err(bad(format!(
                "a gauntlet's challenger {c:?} must be one of the participants"
            ))),
            (Format::RoundRobin, None) => Ok(()),
            (Format::RoundRobin, Some(_)) => Err(bad("a round robin has no challenger".into())),
        }
    }

    /// The pairings `(first, second)` (indices into `participants`).
    pub fn pairings(&self) -> Vec<(usize, usize)> {
        let n = self.participants.len();
        match self.format {
            Format::RoundRobin => (0..n)
                .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
                .collect(),
            Format::Gauntlet => {
                let c = self.challenger.as_ref().expect("validated");
                let ci = self
                    .participants
                    .iter()
                    .position(|p| p == c)
                    .expect("validated");
                (0..n).filter(|&j| j != ci).map(|j| (ci, j)).collect()
            }
        }
    }

    /// Every bout, in (pairing, round, corner) order.
    pub fn schedule(&self) -> Vec<Scheduled> {
        let mut out = Vec::new();
        for (p, (i, j)) in self.pairings().into_iter().enumerate() {
            let p = p as u32;
            for r in 0..self.bouts_per_pairing / 2 {
                let seed = seed_of(self.seed, p, r);
                for corner in 0..2u8 {
                    let (red, blue) = if corner == 0 { (i, j) } else { (j, i) };
                    out.push(Scheduled {
                        id: bout_id(&self.name, p, r, corner),
                        pairing: p,
                        round: r,
                        corner,
                        red: self.participants[red].clone(),
                        blue: self.participants[blue].clone(),
                        seed,
                    });
                }
            }
        }
        out
    }
}

/// The seed of round `round` of pairing `pairing` (SplitMix64 of the three).
pub fn seed_of(seed: u64, pairing: u32, round: u32) -> u64 {
    let mut z = seed ^ ((pairing as u64) << 32 | round as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The scheduled bouts the store has no result for yet.
pub fn pending(manifest: &Manifest, store: &Store) -> Result<Vec<Scheduled>, StoreError> {
    let mut out = Vec::new();
    for s in manifest.schedule() {
        if store.bout(&s.id)?.is_none() {
            out.push(s);
        }
    }
    Ok(out)
}
