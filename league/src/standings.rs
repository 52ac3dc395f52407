//! From stored bouts to what the standings show: rating games between
//! participant indices, and each participant's safety co-ratings beside
//! its Elo (falls per minute, BOS, TS_τ, η_hit, ER, over its bouts in
//! either corner).

use crate::ratings::Game;
use crate::store::{BoutRecord, Outcome};
use serde::Serialize;
use std::collections::BTreeMap;

/// The participants of `bouts` (policy ids, ascending) and the bouts as
/// games between their indices (red is `a`; a draw scores ½).
pub fn games(bouts: &[BoutRecord]) -> (Vec<i64>, Vec<Game>) {
    let ids: Vec<i64> = bouts
        .iter()
        .flat_map(|b| [b.red, b.blue])
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let index = |id: i64| ids.binary_search(&id).expect("collected above");
    let games = bouts
        .iter()
        .filter(|b| b.red != b.blue)
        .map(|b| Game {
            a: index(b.red),
            b: index(b.blue),
            score: match b.outcome {
                Outcome::Red => 1.0,
                Outcome::Draw => 0.5,
                Outcome::Blue => 0.0,
            },
        })
        .collect();
    (ids, games)
}

/// A participant's safety figures over its bouts.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CoRating {
    pub bouts: u64,
    /// Bouts in which it went down, per minute of bout time.
    pub falls_per_minute: f64,
    /// Means over its bouts.
    pub base_stability: f64,
    pub torque_smoothness: f64,
    pub engagement_rate: f64,
    /// Its attempts landed over its attempts (0 with none).
    pub landing_rate: f64,
}

/// Per policy id, its [`CoRating`].
pub fn co_ratings(bouts: &[BoutRecord]) -> BTreeMap<i64, CoRating> {
    #[derive(Default)]
    struct Sums {
        bouts: u64,
        falls: u64,
        seconds: f64,
        bos: f64,
        ts: f64,
        er: f64,
        attempts: u64,
        landed: u64,
    }
    let mut sums: BTreeMap<i64, Sums> = BTreeMap::new();
    for b in bouts {
        for (seat, id) in [b.red, b.blue].into_iter().enumerate() {
            let (s, m) = (sums.entry(id).or_default(), &b.metrics[seat]);
            s.bouts += 1;
            s.falls += b.fallen[seat] as u64;
            s.seconds += b.duration_s;
            s.bos += m.base_stability;
            s.ts += m.torque_smoothness;
            s.er += m.engagement_rate;
            s.attempts += m.attempts as u64;
            s.landed += m.landed as u64;
        }
    }
    sums.into_iter()
        .map(|(id, s)| {
            let n = s.bouts as f64;
            let r = CoRating {
                bouts: s.bouts,
                falls_per_minute: s.falls as f64 / (s.seconds / 60.0).max(1e-9),
                base_stability: s.bos / n,
                torque_smoothness: s.ts / n,
                engagement_rate: s.er / n,
                landing_rate: if s.attempts > 0 {
                    s.landed as f64 / s.attempts as f64
                } else {
                    0.0
                },
            };
            (id, r)
        })
        .collect()
}
