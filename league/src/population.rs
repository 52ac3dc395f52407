//! Self-play's population (store schema 4): every policy an agent's
//! opponents may be drawn from, versioned, with the matches its learning
//! seat played against them, and the matchmaking of each method.
//!
//! **Entries** (`population` table): an id (`br-{version}`: a snapshot
//! of the learner's best response at that policy version;
//! `avg-{version}`: the average policy `π̄` after `version` fits of
//! NFSP; `fixed`: a frozen opponent), the agent, the kind, the version,
//! the encoded [`PolicySnapshot`](striker_proto::PolicySnapshot) and its
//! sha256, and, for a task with a known answer, the entry's
//! exploitability.
//!
//! **Matches** (`matches` table): one per (sender, seq) of the reserved
//! [`MatchResult`](striker_proto::MatchResult) message, so a re-sent
//! result is stored once: the learner's version, the opponent, the
//! learning seat's score and the task's figures.
//!
//! **Matchmaking** ([`matchup`]), the opponent mixture every actor
//! environment draws from, per episode:
//!
//! | method | opponent |
//! |---|---|
//! | `ls-nfsp` | NFSP's `σ` of the agent: its latest best response with probability `η`, its latest average `π̄` otherwise (the best response alone before the first `π̄`) |
//! | `naive-sp` | the latest best response |
//! | `fictitious-sp` | uniform over every best-response snapshot so far (no average network) |
//! | `fixed` | the frozen opponent (PPO-only; the learner trains against it alone) |

use crate::store::{Store, StoreError, Stored, sha256_hex};
use rusqlite::{OptionalExtension, params};
use serde::{Deserialize, Serialize};

/// How an agent's opponents are drawn (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    LsNfsp,
    NaiveSp,
    FictitiousSp,
    Fixed,
}

impl Method {
    /// Whether the method keeps a reservoir and an average policy.
    pub fn averages(self) -> bool {
        self == Method::LsNfsp
    }
}

/// What a population entry is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EntryKind {
    BestResponse,
    Average,
    Fixed,
}

impl EntryKind {
    fn name(self) -> &'static str {
        match self {
            EntryKind::BestResponse => "best_response",
            EntryKind::Average => "average",
            EntryKind::Fixed => "fixed",
        }
    }

    fn parse(s: &str) -> Option<Self> {
        [
            EntryKind::BestResponse,
            EntryKind::Average,
            EntryKind::Fixed,
        ]
        .into_iter()
        .find(|k| k.name() == s)
    }

    /// The entry id of version `version`.
    pub fn id(self, version: u64) -> String {
        match self {
            EntryKind::BestResponse => format!("br-{version}"),
            EntryKind::Average => format!("avg-{version}"),
            EntryKind::Fixed => "fixed".into(),
        }
    }
}

/// One population entry without its snapshot bytes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub id: String,
    pub agent: String,
    pub kind: EntryKind,
    pub version: u64,
    pub sha256: String,
    /// Unix seconds.
    pub created: f64,
    /// For a task with a known answer (the circle): what a best response
    /// earns against the entry.
    pub exploitability: Option<f64>,
}

/// Episodes of a learning seat against a population entry (one
/// [`MatchResult`](striker_proto::MatchResult)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Match {
    pub sender: String,
    pub seq: u64,
    pub agent: String,
    pub learner_version: u64,
    pub opponent: String,
    pub episodes: u64,
    /// The learning seat's mean, in `[0, 1]`.
    pub score: f64,
    pub steps: u64,
    /// Summed over the episodes: name → (learning seat, opponent).
    pub figures: Vec<(String, [f64; 2])>,
    /// Unix seconds.
    pub at: f64,
}

/// The opponent mixture of `method` over `entries` (an agent's, in
/// creation order): (entry id, probability), summing to 1; empty while
/// there is nothing to draw.
pub fn matchup(method: Method, eta: f64, entries: &[Entry]) -> Vec<(String, f64)> {
    let latest = |kind| entries.iter().rev().find(|e| e.kind == kind);
    let br = latest(EntryKind::BestResponse);
    match method {
        Method::NaiveSp => br.map(|e| vec![(e.id.clone(), 1.0)]).unwrap_or_default(),
        Method::LsNfsp => match (br, latest(EntryKind::Average)) {
            (Some(b), Some(a)) => vec![(b.id.clone(), eta), (a.id.clone(), 1.0 - eta)],
            (Some(b), None) => vec![(b.id.clone(), 1.0)],
            (None, Some(a)) => vec![(a.id.clone(), 1.0)],
            (None, None) => Vec::new(),
        },
        Method::FictitiousSp => {
            let all: Vec<&Entry> = entries
                .iter()
                .filter(|e| e.kind == EntryKind::BestResponse)
                .collect();
            let p = 1.0 / all.len().max(1) as f64;
            all.into_iter().map(|e| (e.id.clone(), p)).collect()
        }
        Method::Fixed => latest(EntryKind::Fixed)
            .map(|e| vec![(e.id.clone(), 1.0)])
            .unwrap_or_default(),
    }
}

/// `[selfplay]`: a league server's self-play agent; every field documents
/// its default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SelfPlayConfig {
    /// The matchmaking (module docs). Default `ls-nfsp`.
    pub method: Method,
    /// The learning agent's name. Default `agent`.
    pub agent: String,
    /// NFSP's anticipatory parameter: the probability that the opponent
    /// plays the best response rather than `π̄`. Default 0.1 (the paper's).
    pub eta: f64,
    /// Learner policy versions between best-response snapshots entering
    /// the population (the first one always enters). Default 5.
    pub snapshot_every: u64,
    /// `K`, the reservoir's slots (NFSP). Default 10^6 (the paper's).
    pub reservoir_capacity: u64,
    /// The reservoir's slot draws. Default 0.
    pub reservoir_seed: u64,
    /// `π̄`'s Adam step size. Default 3e-3.
    pub sl_lr: f64,
    /// Adam steps per fit of `π̄`, on minibatches of `sl_batch`. Defaults 20 and 128.
    pub sl_steps: usize,
    pub sl_batch: usize,
    /// New reservoir samples per fit of `π̄` (the fits keep pace with the
    /// best response's data, as NFSP's alternate updates do). Default 1024.
    pub sl_samples_per_fit: u64,
    /// Fits between `π̄` versions entering the population. Default 5.
    pub average_every: u64,
    /// For `fixed`: the opponent, a policy checkpoint (a warmup or learner
    /// run's `checkpoints/latest.safetensors`) of the learner's
    /// architecture. Default none.
    pub fixed: Option<std::path::PathBuf>,
}

impl Default for SelfPlayConfig {
    fn default() -> Self {
        SelfPlayConfig {
            method: Method::LsNfsp,
            agent: "agent".into(),
            eta: 0.1,
            snapshot_every: 5,
            reservoir_capacity: crate::reservoir::DEFAULT_CAPACITY,
            reservoir_seed: 0,
            sl_lr: 3e-3,
            sl_steps: 20,
            sl_batch: 128,
            sl_samples_per_fit: 1024,
            average_every: 5,
            fixed: None,
        }
    }
}

impl SelfPlayConfig {
    /// Refuses settings out of range, naming the key.
    pub fn validate(&self) -> Result<(), String> {
        let bad = |key: &str, why: &str| Err(format!("selfplay.{key}: {why}"));
        if !(self.eta > 0.0 && self.eta <= 1.0) {
            return bad("eta", "must lie in (0, 1]");
        }
        if self.snapshot_every == 0 || self.average_every == 0 {
            return bad("snapshot_every / average_every", "must be at least 1");
        }
        if self.reservoir_capacity == 0 || self.sl_batch == 0 {
            return bad("reservoir_capacity / sl_batch", "must be at least 1");
        }
        if !(self.sl_lr > 0.0 && self.sl_lr.is_finite()) {
            return bad("sl_lr", "must be a positive number");
        }
        if self.sl_samples_per_fit == 0 {
            return bad("sl_samples_per_fit", "must be at least 1");
        }
        if !crate::wire::valid_actor_name(&self.agent) {
            return bad("agent", "1–100 characters of [A-Za-z0-9_.-]");
        }
        if (self.method == Method::Fixed) != self.fixed.is_some() {
            return bad("fixed", "a checkpoint for method `fixed`, and only for it");
        }
        Ok(())
    }
}

/// The learning seat's figures over one stretch of training: the matches
/// its best-response snapshot `entry` (versions from `version` to the
/// next snapshot's) played.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    pub entry: String,
    pub version: u64,
    /// When the snapshot entered, Unix seconds.
    pub created: f64,
    pub episodes: u64,
    /// Mean score against the opponents met (1 win, ½ draw, 0 loss).
    pub score: f64,
    /// Per episode: hits landed, falls; η_hit = landed / attempts; ER
    /// (mean engagement rate). `NaN` where the task has no such figure.
    pub hits: f64,
    pub falls: f64,
    pub landing_rate: f64,
    pub engagement_rate: f64,
    /// The snapshot's Elo from [`match_elo`] (`NaN` if it has none).
    pub elo: f64,
}

/// Training curves from the matches: one point per best-response
/// snapshot that played, in version order.
pub fn curves(entries: &[Entry], matches: &[Match]) -> Vec<CurvePoint> {
    let mut brs: Vec<&Entry> = entries
        .iter()
        .filter(|e| e.kind == EntryKind::BestResponse)
        .collect();
    brs.sort_by_key(|e| e.version);
    let elo: std::collections::BTreeMap<String, f64> = match_elo(entries, matches)
        .map(|v| v.into_iter().collect())
        .unwrap_or_default();
    let mut sums: Vec<(u64, f64, std::collections::BTreeMap<&str, f64>)> =
        vec![(0, 0.0, Default::default()); brs.len()];
    for m in matches {
        let Some(k) = brs.iter().rposition(|e| e.version <= m.learner_version) else {
            continue;
        };
        let s = &mut sums[k];
        s.0 += m.episodes;
        s.1 += m.score * m.episodes as f64;
        for (name, v) in &m.figures {
            *s.2.entry(name.as_str()).or_default() += v[0];
        }
    }
    brs.iter()
        .zip(sums)
        .filter(|(_, s)| s.0 > 0)
        .map(|(e, (n, score, f))| {
            let per = |name: &str| f.get(name).map_or(f64::NAN, |v| v / n as f64);
            let landing_rate = match (f.get("landed"), f.get("attempts")) {
                (Some(l), Some(a)) if *a > 0.0 => l / a,
                (Some(_), Some(_)) => 0.0,
                _ => f64::NAN,
            };
            CurvePoint {
                entry: e.id.clone(),
                version: e.version,
                created: e.created,
                episodes: n,
                score: score / n as f64,
                hits: per("hits"),
                falls: per("fell"),
                landing_rate,
                engagement_rate: per("engagement_rate"),
                elo: elo.get(&e.id).copied().unwrap_or(f64::NAN),
            }
        })
        .collect()
}

/// The index of `name` in `names`, appended if absent.
fn index_of(names: &mut Vec<String>, name: &str) -> usize {
    match names.iter().position(|n| n == name) {
        Some(i) => i,
        None => {
            names.push(name.to_string());
            names.len() - 1
        }
    }
}

/// Virtual draws of every entry with the anchor in [`match_elo`].
pub const PRIOR_DRAWS: f64 = 2.0;

/// Elo (anchored on the first entry, 0) of every entry that played, from
/// the matches: the learning seat counts as the best-response entry of
/// its version (the latest at or below it), its opponent as the entry it
/// met; games between an entry and itself are left out. Every entry
/// also gets [`PRIOR_DRAWS`] virtual draws with the anchor (BayesElo's
/// prior), so that an entry met a few times, or one that never scored,
/// still has a finite rating, pulled toward the anchor's.
pub fn match_elo(
    entries: &[Entry],
    matches: &[Match],
) -> Result<Vec<(String, f64)>, crate::ratings::RatingError> {
    use crate::ratings::{ELO_PER_NAT, Record, bradley_terry_records};
    let mut brs: Vec<(u64, &str)> = entries
        .iter()
        .filter(|e| e.kind == EntryKind::BestResponse)
        .map(|e| (e.version, e.id.as_str()))
        .collect();
    brs.sort();
    let mut names: Vec<String> = Vec::new();
    let mut sums: std::collections::BTreeMap<(usize, usize), (f64, f64)> = Default::default();
    for m in matches {
        let Some(&(_, own)) = brs.iter().rev().find(|(v, _)| *v <= m.learner_version) else {
            continue;
        };
        if own == m.opponent || !entries.iter().any(|e| e.id == m.opponent) {
            continue;
        }
        let (a, b) = (index_of(&mut names, own), index_of(&mut names, &m.opponent));
        let e = sums.entry((a, b)).or_default();
        e.0 += m.score * m.episodes as f64;
        e.1 += m.episodes as f64;
    }
    let mut records: Vec<Record> = sums
        .into_iter()
        .map(|((a, b), (score, count))| Record { a, b, score, count })
        .collect();
    if names.is_empty() {
        return Ok(Vec::new());
    }
    // Anchored on the earliest entry that played.
    let first = (0..names.len())
        .min_by_key(|&i| entries.iter().position(|e| e.id == names[i]))
        .unwrap_or(0);
    records.extend((0..names.len()).filter(|&i| i != first).map(|i| Record {
        a: i,
        b: first,
        score: PRIOR_DRAWS / 2.0,
        count: PRIOR_DRAWS,
    }));
    let theta = bradley_terry_records(names.len(), &records)?;
    Ok(names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.to_string(), ELO_PER_NAT * (theta[i] - theta[first])))
        .collect())
}

fn now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

impl Store {
    /// Adds an entry with its encoded snapshot; an id stored before is a
    /// [`Stored::Duplicate`] if its bytes are the same, a conflict if not.
    pub fn add_entry(
        &mut self,
        agent: &str,
        kind: EntryKind,
        version: u64,
        snapshot: &[u8],
    ) -> Result<(Entry, Stored), StoreError> {
        let id = kind.id(version);
        let sha = sha256_hex(snapshot);
        if let Some(old) = self.entry(&id)? {
            if old.sha256 == sha && old.agent == agent {
                return Ok((old, Stored::Duplicate));
            }
            return Err(StoreError::Conflict {
                id,
                field: "population snapshot",
            });
        }
        let created = now();
        self.conn()
            .execute(
                "INSERT INTO population (id, agent, kind, version, sha256, snapshot, created)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                params![
                    id,
                    agent,
                    kind.name(),
                    version as i64,
                    sha,
                    snapshot,
                    created
                ],
            )
            .map_err(|e| self.sql(e))?;
        let entry = Entry {
            id,
            agent: agent.into(),
            kind,
            version,
            sha256: sha,
            created,
            exploitability: None,
        };
        Ok((entry, Stored::New))
    }

    /// Records an entry's exploitability.
    pub fn set_exploitability(&mut self, id: &str, value: f64) -> Result<(), StoreError> {
        self.conn()
            .execute(
                "UPDATE population SET exploitability = ?2 WHERE id = ?1",
                params![id, value],
            )
            .map_err(|e| self.sql(e))?;
        Ok(())
    }

    fn entry_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<Entry> {
        let kind: String = r.get(2)?;
        Ok(Entry {
            id: r.get(0)?,
            agent: r.get(1)?,
            kind: EntryKind::parse(&kind).unwrap_or(EntryKind::Fixed),
            version: r.get::<_, i64>(3)? as u64,
            sha256: r.get(4)?,
            created: r.get(5)?,
            exploitability: r.get(6)?,
        })
    }

    const ENTRY_COLUMNS: &str = "id, agent, kind, version, sha256, created, exploitability";

    /// The entry `id`.
    pub fn entry(&self, id: &str) -> Result<Option<Entry>, StoreError> {
        let sql = format!(
            "SELECT {} FROM population WHERE id = ?1",
            Self::ENTRY_COLUMNS
        );
        self.conn()
            .query_row(&sql, params![id], Self::entry_row)
            .optional()
            .map_err(|e| self.sql(e))
    }

    /// Agent `agent`'s entries in creation order.
    pub fn entries(&self, agent: &str) -> Result<Vec<Entry>, StoreError> {
        let sql = format!(
            "SELECT {} FROM population WHERE agent = ?1 ORDER BY created, version",
            Self::ENTRY_COLUMNS
        );
        let mut st = self.conn().prepare(&sql).map_err(|e| self.sql(e))?;
        let rows = st
            .query_map(params![agent], Self::entry_row)
            .and_then(|r| r.collect::<Result<Vec<_>, _>>());
        rows.map_err(|e| self.sql(e))
    }

    /// The encoded snapshot of entry `id`.
    pub fn entry_snapshot(&self, id: &str) -> Result<Option<Vec<u8>>, StoreError> {
        self.conn()
            .query_row(
                "SELECT snapshot FROM population WHERE id = ?1",
                params![id],
                |r| r.get(0),
            )
            .optional()
            .map_err(|e| self.sql(e))
    }

    /// Stores a match once per (sender, seq).
    pub fn record_match(&mut self, m: &Match) -> Result<Stored, StoreError> {
        let figures = serde_json::to_string(&m.figures).expect("figures serialise");
        let n = self
            .conn()
            .execute(
                "INSERT OR IGNORE INTO matches (sender, seq, agent, learner_version, opponent, episodes, score, steps, figures, at)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
                params![
                    m.sender,
                    m.seq as i64,
                    m.agent,
                    m.learner_version as i64,
                    m.opponent,
                    m.episodes as i64,
                    m.score,
                    m.steps as i64,
                    figures,
                    m.at
                ],
            )
            .map_err(|e| self.sql(e))?;
        Ok(if n == 1 {
            Stored::New
        } else {
            Stored::Duplicate
        })
    }

    /// Agent `agent`'s matches in the order they were stored.
    pub fn matches(&self, agent: &str) -> Result<Vec<Match>, StoreError> {
        let mut st = self
            .conn()
            .prepare(
                "SELECT sender, seq, agent, learner_version, opponent, episodes, score, steps, figures, at
                 FROM matches WHERE agent = ?1 ORDER BY rowid",
            )
            .map_err(|e| self.sql(e))?;
        let rows = st
            .query_map(params![agent], |r| {
                let figures: String = r.get(8)?;
                Ok(Match {
                    sender: r.get(0)?,
                    seq: r.get::<_, i64>(1)? as u64,
                    agent: r.get(2)?,
                    learner_version: r.get::<_, i64>(3)? as u64,
                    opponent: r.get(4)?,
                    episodes: r.get::<_, i64>(5)? as u64,
                    score: r.get(6)?,
                    steps: r.get::<_, i64>(7)? as u64,
                    figures: serde_json::from_str(&figures).unwrap_or_default(),
                    at: r.get(9)?,
                })
            })
            .and_then(|r| r.collect::<Result<Vec<_>, _>>());
        rows.map_err(|e| self.sql(e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(id: &str, kind: EntryKind) -> Entry {
        Entry {
            id: id.into(),
            agent: "a".into(),
            kind,
            version: 0,
            sha256: String::new(),
            created: 0.0,
            exploitability: None,
        }
    }

    #[test]
    fn each_method_draws_its_opponents() {
        use EntryKind::*;
        let pop = vec![
            entry("br-0", BestResponse),
            entry("br-5", BestResponse),
            entry("avg-1", Average),
            entry("br-10", BestResponse),
        ];
        assert_eq!(
            matchup(Method::NaiveSp, 0.1, &pop),
            vec![("br-10".into(), 1.0)]
        );
        assert_eq!(
            matchup(Method::LsNfsp, 0.1, &pop),
            vec![("br-10".into(), 0.1), ("avg-1".into(), 0.9)]
        );
        let fsp = matchup(Method::FictitiousSp, 0.1, &pop);
        assert_eq!(fsp.len(), 3);
        assert!(fsp.iter().all(|(_, p)| (p - 1.0 / 3.0).abs() < 1e-12));
        assert!(matchup(Method::Fixed, 0.1, &pop).is_empty());
        assert_eq!(
            matchup(Method::LsNfsp, 0.1, &pop[..1]),
            vec![("br-0".into(), 1.0)]
        );
        assert!(matchup(Method::NaiveSp, 0.1, &[]).is_empty());
    }

    #[test]
    fn match_elo_rates_the_learners_snapshots_against_their_opponents() {
        use EntryKind::*;
        let mut br5 = entry("br-5", BestResponse);
        br5.version = 5;
        let pop = vec![entry("br-0", BestResponse), br5, entry("avg-1", Average)];
        let m = |v: u64, opp: &str, score: f64, episodes: u64| Match {
            sender: "s".into(),
            seq: 0,
            agent: "a".into(),
            learner_version: v,
            opponent: opp.into(),
            episodes,
            score,
            steps: episodes,
            figures: Vec::new(),
            at: 0.0,
        };
        let matches = vec![
            // Versions 0–4 play as br-0, 5 on as br-5.
            m(2, "avg-1", 0.25, 100),
            m(7, "avg-1", 0.75, 100),
            m(9, "br-0", 0.6, 50),
            // Against itself: left out; an unknown opponent too.
            m(6, "br-5", 0.5, 10),
            m(6, "gone", 1.0, 10),
        ];
        let elo: std::collections::BTreeMap<String, f64> =
            match_elo(&pop, &matches).unwrap().into_iter().collect();
        assert_eq!(elo.len(), 3);
        assert_eq!(elo["br-0"], 0.0);
        assert!(
            elo["br-5"] > elo["avg-1"] && elo["avg-1"] > elo["br-0"],
            "{elo:?}"
        );
        // A snapshot that never scores still has a finite rating, below.
        let lost = match_elo(&pop, &[m(2, "avg-1", 0.0, 10)]).unwrap();
        assert!(lost.iter().all(|(_, e)| e.is_finite()), "{lost:?}");
        assert!(lost.iter().find(|(n, _)| n == "avg-1").unwrap().1 > 100.0);
    }

    #[test]
    fn curves_follow_the_snapshots_figures() {
        use EntryKind::*;
        let mut br5 = entry("br-5", BestResponse);
        br5.version = 5;
        let pop = vec![entry("br-0", BestResponse), br5, entry("avg-1", Average)];
        let m = |v: u64, score: f64, figures: Vec<(&str, [f64; 2])>| Match {
            sender: "s".into(),
            seq: 0,
            agent: "a".into(),
            learner_version: v,
            opponent: "avg-1".into(),
            episodes: 2,
            score,
            steps: 100,
            figures: figures
                .into_iter()
                .map(|(n, v)| (n.to_string(), v))
                .collect(),
            at: 0.0,
        };
        let fig = |hits, attempts, landed, fell| {
            vec![
                ("hits", [hits, 0.0]),
                ("attempts", [attempts, 0.0]),
                ("landed", [landed, 0.0]),
                ("fell", [fell, 0.0]),
                ("engagement_rate", [1.0, 0.0]),
            ]
        };
        let matches = vec![
            m(1, 0.25, fig(2.0, 4.0, 1.0, 2.0)),
            m(3, 0.75, fig(0.0, 4.0, 1.0, 0.0)),
            m(6, 1.0, fig(8.0, 10.0, 5.0, 0.0)),
        ];
        let c = curves(&pop, &matches);
        assert_eq!(c.len(), 2);
        assert_eq!((c[0].entry.as_str(), c[0].episodes), ("br-0", 4));
        assert_eq!(c[0].score, 0.5);
        assert_eq!((c[0].hits, c[0].falls, c[0].landing_rate), (0.5, 0.5, 0.25));
        assert_eq!(c[0].engagement_rate, 0.5);
        assert_eq!(
            (c[1].entry.as_str(), c[1].hits, c[1].landing_rate),
            ("br-5", 4.0, 0.5)
        );
        assert!(c[1].elo > c[0].elo);
    }

    #[test]
    fn entries_and_matches_are_stored_once() {
        let mut s = Store::open(std::path::Path::new(":memory:")).unwrap();
        let (e, st) = s
            .add_entry("a", EntryKind::BestResponse, 3, b"snap")
            .unwrap();
        assert_eq!((e.id.as_str(), st), ("br-3", Stored::New));
        assert_eq!(
            s.add_entry("a", EntryKind::BestResponse, 3, b"snap")
                .unwrap()
                .1,
            Stored::Duplicate
        );
        assert!(
            s.add_entry("a", EntryKind::BestResponse, 3, b"other")
                .is_err()
        );
        assert_eq!(s.entry_snapshot("br-3").unwrap().unwrap(), b"snap");
        s.set_exploitability("br-3", 0.25).unwrap();
        assert_eq!(s.entries("a").unwrap()[0].exploitability, Some(0.25));
        let m = Match {
            sender: "actor-1".into(),
            seq: 1,
            agent: "a".into(),
            learner_version: 4,
            opponent: "br-3".into(),
            episodes: 4,
            score: 0.5,
            steps: 1,
            figures: vec![("payoff".into(), [0.0, 0.0])],
            at: 1.0,
        };
        assert_eq!(s.record_match(&m).unwrap(), Stored::New);
        assert_eq!(s.record_match(&m).unwrap(), Stored::Duplicate);
        assert_eq!(s.matches("a").unwrap(), vec![m]);
    }
}
