//! What the standings show, in one structure for the command line, the
//! Zenoh query and the web page: Bradley–Terry Elo with bootstrap
//! intervals and the safety co-ratings per participant, the payoff matrix
//! with Wilson intervals, the majority graph's cycles, and, for a
//! tournament, its progress and the paper's Table I (row's win rate
//! against each column, then η_hit, ER, BOS and falls per minute),
//! printable as Markdown and CSV.

use crate::payoff::{Cell, cycles, payoff};
use crate::ratings::elo_with_intervals;
use crate::standings::{CoRating, co_ratings, games};
use crate::store::{BoutRecord, Outcome, SprtDecision, Store, StoreError};
use crate::tournament::Manifest;
use serde::Serialize;
use std::collections::BTreeMap;

/// One participant's line.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub id: i64,
    pub name: String,
    /// Anchored Elo and its 95 % bootstrap interval (`None` while the
    /// results have no finite maximum-likelihood rating: see `elo_error`).
    pub elo: Option<f64>,
    pub elo_lo: Option<f64>,
    pub elo_hi: Option<f64>,
    pub co: CoRating,
}

/// A tournament's progress.
#[derive(Clone, Debug, Serialize)]
pub struct Progress {
    pub scheduled: usize,
    pub stored: usize,
    /// Per pairing: its two participants, bouts stored and scheduled.
    pub pairings: Vec<PairingProgress>,
    pub decisions: Vec<SprtDecision>,
}

#[derive(Clone, Debug, Serialize)]
pub struct PairingProgress {
    pub pairing: u32,
    pub first: String,
    pub second: String,
    pub stored: usize,
    pub scheduled: usize,
}

/// The standings of a set of bouts.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub tournament: Option<String>,
    pub bouts: usize,
    /// The participant at Elo 0.
    pub anchor: Option<String>,
    pub elo_error: Option<String>,
    /// By Elo, best first (participants without a rating last).
    pub standings: Vec<Row>,
    /// The matrices' order: the manifest's, else by id.
    pub names: Vec<String>,
    /// `payoff[i][j]`: row i's mean score against column j (win 1, draw ½).
    pub payoff: Vec<Vec<Cell>>,
    /// `win_rate[i][j]`: row i's wins over its bouts against column j.
    pub win_rate: Vec<Vec<Option<f64>>>,
    /// 3-cycles of the majority graph, by name.
    pub cycles: Vec<[String; 3]>,
    pub progress: Option<Progress>,
    /// Per name, its co-ratings (Table I's right-hand columns).
    #[serde(skip)]
    co_by_name: BTreeMap<String, CoRating>,
}

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("no tournament `{0}` in the store")]
    UnknownTournament(String),
    #[error("tournament `{name}`: its stored manifest: {error}")]
    Manifest { name: String, error: String },
}

/// The report of `tournament`'s bouts (all bouts with `None`), with
/// `resamples` bootstrap refits for the Elo intervals (seeded).
pub fn report(
    store: &Store,
    tournament: Option<&str>,
    resamples: usize,
) -> Result<Report, ReportError> {
    let (bouts, manifest) = match tournament {
        Some(t) => {
            let rec = store
                .tournament(t)?
                .ok_or_else(|| ReportError::UnknownTournament(t.into()))?;
            let m = Manifest::parse(&rec.manifest).map_err(|e| ReportError::Manifest {
                name: t.into(),
                error: e.to_string(),
            })?;
            (store.bouts(t)?, Some(m))
        }
        None => (store.all_bouts()?, None),
    };
    let names_by_id: BTreeMap<i64, String> = store
        .policies()?
        .into_iter()
        .map(|p| (p.id, p.name))
        .collect();
    let (ids, g) = games(&bouts);
    let co = co_ratings(&bouts);
    let rated = match ids.len() {
        0 | 1 => Err("fewer than two participants have bouts".to_string()),
        n => elo_with_intervals(n, &g, 0, resamples, 0).map_err(|e| e.to_string()),
    };
    let name = |id: i64| names_by_id.get(&id).cloned().unwrap_or(format!("#{id}"));
    let mut standings: Vec<Row> = ids
        .iter()
        .enumerate()
        .map(|(k, &id)| {
            let r = rated.as_ref().ok().map(|r| r[k]);
            Row {
                id,
                name: name(id),
                elo: r.map(|r| r.0),
                elo_lo: r.map(|r| r.1),
                elo_hi: r.map(|r| r.2),
                co: co[&id].clone(),
            }
        })
        .collect();
    standings.sort_by(|a, b| {
        let key = |r: &Row| r.elo.unwrap_or(f64::NEG_INFINITY);
        key(b).total_cmp(&key(a)).then(a.id.cmp(&b.id))
    });
    // The matrices' order and the bouts as games between its indices.
    let names: Vec<String> = match &manifest {
        Some(m) => m.participants.clone(),
        None => ids.iter().map(|&id| name(id)).collect(),
    };
    let index: BTreeMap<String, usize> = names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.clone(), i))
        .collect();
    let n = names.len();
    let mut wins = vec![0u32; n * n];
    let mut count = vec![0u32; n * n];
    let mut matrix_games = Vec::new();
    for b in &bouts {
        let (Some(&i), Some(&j)) = (index.get(&name(b.red)), index.get(&name(b.blue))) else {
            continue;
        };
        if i == j {
            continue;
        }
        count[i * n + j] += 1;
        count[j * n + i] += 1;
        match b.outcome {
            Outcome::Red => wins[i * n + j] += 1,
            Outcome::Blue => wins[j * n + i] += 1,
            Outcome::Draw => {}
        }
        matrix_games.push(crate::ratings::Game {
            a: i,
            b: j,
            score: match b.outcome {
                Outcome::Red => 1.0,
                Outcome::Draw => 0.5,
                Outcome::Blue => 0.0,
            },
        });
    }
    let cells = payoff(n, &matrix_games);
    let cyc = cycles(n, &cells)
        .into_iter()
        .map(|c| c.map(|i| names[i].clone()))
        .collect();
    let progress = match (&manifest, tournament) {
        (Some(m), Some(t)) => Some(progress(m, &bouts, store.decisions(t)?)),
        _ => None,
    };
    let co_by_name = co.iter().map(|(&id, c)| (name(id), c.clone())).collect();
    Ok(Report {
        tournament: tournament.map(str::to_owned),
        bouts: bouts.len(),
        anchor: ids.first().map(|&id| name(id)),
        elo_error: rated.err(),
        standings,
        payoff: cells.chunks(n.max(1)).map(<[Cell]>::to_vec).collect(),
        win_rate: (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        let k = count[i * n + j];
                        (k > 0).then(|| wins[i * n + j] as f64 / k as f64)
                    })
                    .collect()
            })
            .collect(),
        names,
        cycles: cyc,
        progress,
        co_by_name,
    })
}

fn progress(m: &Manifest, bouts: &[BoutRecord], decisions: Vec<SprtDecision>) -> Progress {
    let per = m.bouts_per_pairing as usize;
    let pairings: Vec<PairingProgress> = m
        .pairings()
        .into_iter()
        .enumerate()
        .map(|(p, (i, j))| PairingProgress {
            pairing: p as u32,
            first: m.participants[i].clone(),
            second: m.participants[j].clone(),
            stored: bouts.iter().filter(|b| b.pairing == p as u32).count(),
            scheduled: per,
        })
        .collect();
    Progress {
        scheduled: pairings.len() * per,
        stored: bouts.len(),
        pairings,
        decisions,
    }
}

impl Report {
    /// Table I's header and rows: participant, win rate against each
    /// column (`-` on the diagonal and without bouts), η_hit, ER, BOS,
    /// falls per minute.
    fn table(&self) -> (Vec<String>, Vec<Vec<String>>) {
        let mut header = vec!["row vs column".to_string()];
        header.extend(self.names.iter().cloned());
        header.extend(["eta_hit", "ER", "BOS", "falls/min"].map(String::from));
        let rows = self
            .names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let mut r = vec![name.clone()];
                r.extend(self.win_rate[i].iter().map(|w| match w {
                    Some(w) => format!("{w:.2}"),
                    None => "-".into(),
                }));
                match self.co_by_name.get(name) {
                    Some(c) => r.extend([
                        format!("{:.3}", c.landing_rate),
                        format!("{:.3}", c.engagement_rate),
                        format!("{:.3}", c.base_stability),
                        format!("{:.2}", c.falls_per_minute),
                    ]),
                    None => r.extend(["-"; 4].map(String::from)),
                }
                r
            })
            .collect();
        (header, rows)
    }

    /// Table I as a Markdown table.
    pub fn table_markdown(&self) -> String {
        let (header, rows) = self.table();
        let mut out = format!("| {} |\n", header.join(" | "));
        out += &format!("|{}\n", "---|".repeat(header.len()));
        for r in rows {
            out += &format!("| {} |\n", r.join(" | "));
        }
        out
    }

    /// Table I as CSV (names quoted).
    pub fn table_csv(&self) -> String {
        let (header, rows) = self.table();
        let quote = |s: &String| format!("\"{}\"", s.replace('"', "\"\""));
        let mut out = header.iter().map(quote).collect::<Vec<_>>().join(",") + "\n";
        for r in rows {
            out += &(r.iter().map(quote).collect::<Vec<_>>().join(",") + "\n");
        }
        out
    }
}
