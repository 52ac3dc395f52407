//! Tournament manifests (TOML) and the bouts they schedule.
//!
//! ```toml
//! name = "warmup-rr"
//! participants = ["latent", "latent-no-amp", "raw", "raw-amp", "standing", "boxer"]
//! format = "round-robin"        # or "gauntlet" with challenger = "NAME"
//! bouts_per_pairing = 100       # even: pairs with the corners swapped
//! seed = 1
//! engine = "mujoco"
//!
//! [bout]                        # optional; what is absent keeps the server's config
//! spawn_distance = [0.6, 1.5]   # root distance at the start, uniform in [min, max], m
//! seconds = 20.0                # the clock
//! randomization = false         # the arena's domain randomisation
//!
//! [sprt]                        # optional, gauntlets only: stop a pairing early
//! elo0 = 0.0                    # H0 / H1 in normalised Elo of the challenger
//! elo1 = 5.0
//! alpha = 0.05
//! beta = 0.05
//! ```
//!
//! A pairing `p` (its two participants in manifest order) plays rounds
//! `r = 0 .. bouts_per_pairing / 2`; each round is a pair of bouts on one
//! seed, `seed_of(seed, p, r)`, corner 0 with the first participant red and
//! corner 1 with the corners swapped. A bout's id is
//! [`bout_id`](crate::store::bout_id)`(name, p, r, corner)`, so the store is
//! the tournament's progress: [`pending`] is what it has not stored yet.

use crate::sprt::Sprt;
use crate::store::{Store, StoreError, bout_id};
use serde::{Deserialize, Serialize};

/// The most bouts one pairing may ask for.
pub const MAX_BOUTS_PER_PAIRING: u32 = 1_000_000;
/// The most participants of a tournament.
pub const MAX_PARTICIPANTS: usize = 256;

/// A tournament's manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    /// `rapier` or `mujoco`: what every bout of the tournament runs on.
    pub engine: String,
    /// Bout settings over the server's configuration.
    #[serde(default)]
    pub bout: BoutSettings,
    /// A gauntlet's sequential stop, per pairing.
    #[serde(default)]
    pub sprt: Option<SprtSettings>,
}

/// A manifest's `[bout]` table: each key set replaces the server's
/// configuration value.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoutSettings {
    /// `boxing.spawn_distance`, m.
    pub spawn_distance: Option<[f64; 2]>,
    /// `arena.bout.max_seconds`.
    pub seconds: Option<f64>,
    /// `arena.randomization.enabled`.
    pub randomization: Option<bool>,
}

/// A manifest's `[sprt]` table ([`Sprt`]'s defaults for what is absent).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SprtSettings {
    pub elo0: f64,
    pub elo1: f64,
    pub alpha: f64,
    pub beta: f64,
}

impl Default for SprtSettings {
    fn default() -> Self {
        let s = Sprt::default();
        SprtSettings {
            elo0: s.elo0,
            elo1: s.elo1,
            alpha: s.alpha,
            beta: s.beta,
        }
    }
}

impl SprtSettings {
    pub fn test(&self) -> Sprt {
        Sprt {
            elo0: self.elo0,
            elo1: self.elo1,
            alpha: self.alpha,
            beta: self.beta,
        }
    }
}

/// The longest bout clock a manifest may set, s.
pub const MAX_BOUT_SECONDS: f64 = 600.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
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
        if !["rapier", "mujoco"].contains(&self.engine.as_str()) {
            return Err(bad(format!(
                "engine `{}`: `rapier` or `mujoco`",
                self.engine
            )));
        }
        let bt = &self.bout;
        if let Some([lo, hi]) = bt.spawn_distance
            && !(0.3 <= lo && lo <= hi && hi <= 5.0)
        {
            return Err(bad(format!(
                "bout.spawn_distance = [{lo}, {hi}]: 0.3 ≤ min ≤ max ≤ 5 m"
            )));
        }
        if let Some(t) = bt.seconds
            && !(t > 0.0 && t <= MAX_BOUT_SECONDS)
        {
            return Err(bad(format!(
                "bout.seconds = {t}: above 0 and at most {MAX_BOUT_SECONDS}"
            )));
        }
        if let Some(s) = &self.sprt {
            if self.format != Format::Gauntlet {
                return Err(bad(
                    "[sprt] stops a gauntlet's pairings: set format = \"gauntlet\"".into(),
                ));
            }
            let rate = |v: f64| v > 0.0 && v < 0.5;
            if !(rate(s.alpha)
                && rate(s.beta)
                && s.elo0.is_finite()
                && s.elo0 < s.elo1
                && s.elo1.is_finite())
            {
                return Err(bad(format!(
                    "sprt: elo0 = {}, elo1 = {}, alpha = {}, beta = {}: elo0 < elo1, alpha and beta in (0, 0.5)",
                    s.elo0, s.elo1, s.alpha, s.beta
                )));
            }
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

/// The pentanomial counts ([`crate::sprt::OUTCOMES`] order) of the pairs
/// in `bouts` (one pairing's, in round order) whose two bouts are both
/// stored, scored for the pairing's first participant (a gauntlet's
/// challenger): its half-points over the pair (win 2, draw 1) index them.
pub fn pair_counts(bouts: &[crate::BoutRecord]) -> [u64; 5] {
    let mut n = [0u64; 5];
    for pair in bouts.windows(2) {
        let [a, b] = pair else { continue };
        if a.round != b.round || (a.corner, b.corner) != (0, 1) {
            continue;
        }
        // Corner 0: the first participant is red; corner 1: blue.
        let points = |b: &crate::BoutRecord, seat: usize| match (b.outcome, seat) {
            (crate::Outcome::Draw, _) => 1,
            (crate::Outcome::Red, 0) | (crate::Outcome::Blue, 1) => 2,
            _ => 0,
        };
        n[points(a, 0) + points(b, 1)] += 1;
    }
    n
}
