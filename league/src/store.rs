//! The league's durable store: one SQLite file in WAL mode with
//! `synchronous = FULL` (a committed result survives a crash of the
//! process or the machine) and foreign keys on.
//!
//! **Schema** (version [`SCHEMA_VERSION`], kept in `PRAGMA user_version`;
//! [`MIGRATIONS`] take a file from any older version to it, each in one
//! transaction; a newer file is refused):
//!
//! | table | rows |
//! |---|---|
//! | `policies` | participants: id, unique name, kind (`checkpoint` / `scripted`), origin (run folder or scripted spec), checkpoint path and its sha256, action space, created |
//! | `bouts` | one per [`bout_id`]: tournament, pairing, round, corner, red and blue policy ids, seed, engine, config hash, binary version, outcome, who went down (bit 0 red, bit 1 blue), per-seat metrics (JSON), duration, the actor that played it, stored |
//! | `ratings` | rating snapshots: tournament, time, the table as JSON |
//! | `tournaments` | name, manifest (TOML), the bout configuration every bout ran (TOML) and its sha256 (the bouts' `config_hash`) |
//! | `sprt_decisions` | a gauntlet pairing's SPRT stop: decision, LLR, pairs |
//! | `reservoirs`, `reservoir_slots` | NFSP's per-agent reservoirs ([`crate::reservoir`]) |
//! | `population`, `matches` | self-play's opponents and the matches against them ([`crate::population`]) |
//!
//! **Results exactly once.** A bout's id is a function of (tournament,
//! pairing, round, corner) alone, so [`Store::record_bout`] stores a
//! re-delivered or replayed result once ([`Stored::Duplicate`]) and
//! refuses one whose content differs from the stored one
//! ([`StoreError::Conflict`]). It returns only after the commit: that is
//! when a sender may be told its result is safe.

use rusqlite::{Connection, OptionalExtension, params};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use striker_sim::metrics::BoutMetrics;

/// The schema this build writes.
pub const SCHEMA_VERSION: i64 = 4;

/// `MIGRATIONS[v]` takes a file from version `v` to `v + 1`.
pub const MIGRATIONS: [&str; 4] = [
    r#"
CREATE TABLE policies (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL UNIQUE,
    kind TEXT NOT NULL CHECK (kind IN ('checkpoint', 'scripted')),
    origin TEXT NOT NULL,
    checkpoint TEXT,
    sha256 TEXT,
    action_space TEXT NOT NULL,
    created_unix REAL NOT NULL
);
CREATE TABLE bouts (
    id TEXT PRIMARY KEY,
    tournament TEXT NOT NULL,
    pairing INTEGER NOT NULL,
    round INTEGER NOT NULL,
    corner INTEGER NOT NULL CHECK (corner IN (0, 1)),
    red INTEGER NOT NULL REFERENCES policies(id),
    blue INTEGER NOT NULL REFERENCES policies(id),
    seed INTEGER NOT NULL,
    engine TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    binary_version TEXT NOT NULL,
    outcome TEXT NOT NULL CHECK (outcome IN ('red', 'blue', 'draw')),
    fallen INTEGER NOT NULL CHECK (fallen BETWEEN 0 AND 3),
    metrics TEXT NOT NULL,
    duration_s REAL NOT NULL,
    actor TEXT NOT NULL,
    stored_unix REAL NOT NULL
);
CREATE INDEX bouts_by_tournament ON bouts (tournament, pairing, round);
CREATE TABLE ratings (
    id INTEGER PRIMARY KEY,
    tournament TEXT,
    taken_unix REAL NOT NULL,
    table_json TEXT NOT NULL
);
"#,
    // 2: tournaments (manifest and bout configuration, for resuming and
    // re-simulating) and gauntlet SPRT decisions.
    r#"
CREATE TABLE tournaments (
    name TEXT PRIMARY KEY,
    manifest TEXT NOT NULL,
    config TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    created_unix REAL NOT NULL
);
CREATE TABLE sprt_decisions (
    tournament TEXT NOT NULL REFERENCES tournaments(name),
    pairing INTEGER NOT NULL,
    decision TEXT NOT NULL CHECK (decision IN ('H0', 'H1')),
    llr REAL NOT NULL,
    pairs INTEGER NOT NULL,
    decided_unix REAL NOT NULL,
    PRIMARY KEY (tournament, pairing)
);
"#,
    // 3: NFSP reservoirs (`crate::reservoir`): per agent its settings, the
    // samples seen and its stream's position, its slots, and per sender
    // the last batch stored (a re-sent batch is stored once).
    r#"
CREATE TABLE reservoirs (
    agent TEXT PRIMARY KEY,
    capacity INTEGER NOT NULL CHECK (capacity > 0),
    obs_dim INTEGER NOT NULL,
    action_dim INTEGER NOT NULL,
    seed INTEGER NOT NULL,
    seen INTEGER NOT NULL,
    word_pos TEXT NOT NULL
);
CREATE TABLE reservoir_slots (
    agent TEXT NOT NULL REFERENCES reservoirs(agent),
    slot INTEGER NOT NULL,
    sample BLOB NOT NULL,
    PRIMARY KEY (agent, slot)
);
CREATE TABLE reservoir_senders (
    agent TEXT NOT NULL REFERENCES reservoirs(agent),
    sender TEXT NOT NULL,
    last_seq INTEGER NOT NULL,
    PRIMARY KEY (agent, sender)
);
"#,
    // 3 → 4: self-play's population and the matches played against it
    // (crate::population).
    r#"
CREATE TABLE population (
    id TEXT PRIMARY KEY,
    agent TEXT NOT NULL,
    kind TEXT NOT NULL,
    version INTEGER NOT NULL,
    sha256 TEXT NOT NULL,
    snapshot BLOB NOT NULL,
    created REAL NOT NULL,
    exploitability REAL
);
CREATE TABLE matches (
    sender TEXT NOT NULL,
    seq INTEGER NOT NULL,
    agent TEXT NOT NULL,
    learner_version INTEGER NOT NULL,
    opponent TEXT NOT NULL,
    episodes INTEGER NOT NULL CHECK (episodes > 0),
    score REAL NOT NULL,
    steps INTEGER NOT NULL,
    figures TEXT NOT NULL,
    at REAL NOT NULL,
    PRIMARY KEY (sender, seq)
);
"#,
];

/// The longest name, origin, tournament or other text field stored.
pub const MAX_TEXT: usize = 1024;

/// Errors of the store; each names the file, bout or field concerned.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("league store {path}: {source}")]
    Sqlite {
        path: String,
        #[source]
        source: rusqlite::Error,
    },
    #[error(
        "league store {path}: schema version {found} is newer than this build's {SCHEMA_VERSION}"
    )]
    NewerSchema { path: String, found: i64 },
    #[error("checkpoint {path}: {source}")]
    Checkpoint {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("policy `{name}` is registered already with other content (id {id})")]
    NameTaken { name: String, id: i64 },
    #[error("no policy with id {0}")]
    UnknownPolicy(i64),
    #[error("bout {id}: `{field}` = {value}: {reason}")]
    Invalid {
        id: String,
        field: &'static str,
        value: String,
        reason: &'static str,
    },
    #[error("bout {id}: a result is stored already and this one differs in `{field}`")]
    Conflict { id: String, field: &'static str },
    #[error(
        "tournament `{name}` is stored already with another {what}: give the new one another name"
    )]
    TournamentChanged { name: String, what: &'static str },
}

/// A registered tournament.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TournamentRecord {
    pub name: String,
    /// The manifest's TOML.
    pub manifest: String,
    /// The bout configuration's TOML and its hex sha256.
    pub config: String,
    pub config_hash: String,
    pub created_unix: f64,
}

/// A gauntlet pairing's SPRT stop.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SprtDecision {
    pub pairing: u32,
    /// `H0` or `H1`.
    pub decision: String,
    pub llr: f64,
    pub pairs: u64,
}

/// A stored rating snapshot.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RatingSnapshot {
    pub taken_unix: f64,
    pub table: serde_json::Value,
}

/// Hex sha256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    format!("{:x}", Sha256::digest(bytes))
}

/// Hex sha256 of the file at `path`.
pub fn file_sha256(path: &Path) -> Result<String, StoreError> {
    let bytes = std::fs::read(path).map_err(|source| StoreError::Checkpoint {
        path: path.display().to_string(),
        source,
    })?;
    Ok(sha256_hex(&bytes))
}

/// What a participant is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// A trained policy: a checkpoint file.
    Checkpoint,
    /// A scripted opponent (standing, a clip replayer, idle).
    Scripted,
}

impl Kind {
    fn as_str(self) -> &'static str {
        match self {
            Kind::Checkpoint => "checkpoint",
            Kind::Scripted => "scripted",
        }
    }
    fn parse(s: &str) -> Kind {
        if s == "checkpoint" {
            Kind::Checkpoint
        } else {
            Kind::Scripted
        }
    }
}

/// A participant to register.
#[derive(Clone, Debug, PartialEq)]
pub struct Participant {
    pub name: String,
    pub kind: Kind,
    /// A run folder, or a scripted spec (`standing`, `clip:guard,jab`).
    pub origin: String,
    /// The checkpoint file of a [`Kind::Checkpoint`] participant.
    pub checkpoint: Option<PathBuf>,
    /// e.g. `latent-32`, `raw-29`, `scripted`.
    pub action_space: String,
}

impl Participant {
    pub fn scripted(name: &str, spec: &str) -> Self {
        Participant {
            name: name.into(),
            kind: Kind::Scripted,
            origin: spec.into(),
            checkpoint: None,
            action_space: "scripted".into(),
        }
    }
    pub fn checkpoint(name: &str, origin: &str, file: &Path, action_space: &str) -> Self {
        Participant {
            name: name.into(),
            kind: Kind::Checkpoint,
            origin: origin.into(),
            checkpoint: Some(file.to_path_buf()),
            action_space: action_space.into(),
        }
    }
}

/// A registered participant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyRecord {
    pub id: i64,
    pub name: String,
    pub kind: Kind,
    pub origin: String,
    pub checkpoint: Option<String>,
    /// Hex sha256 of the checkpoint file when it was registered.
    pub sha256: Option<String>,
    pub action_space: String,
    pub created_unix: f64,
}

/// How a bout ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Red,
    Blue,
    Draw,
}

impl Outcome {
    fn as_str(self) -> &'static str {
        match self {
            Outcome::Red => "red",
            Outcome::Blue => "blue",
            Outcome::Draw => "draw",
        }
    }
    fn parse(s: &str) -> Outcome {
        match s {
            "red" => Outcome::Red,
            "blue" => Outcome::Blue,
            _ => Outcome::Draw,
        }
    }
}

/// One bout's result, as an actor reports it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoutRecord {
    pub tournament: String,
    pub pairing: u32,
    pub round: u32,
    /// 0: the pairing's first participant is red; 1: corners swapped.
    pub corner: u8,
    pub red: i64,
    pub blue: i64,
    pub seed: u64,
    pub engine: String,
    pub config_hash: String,
    pub binary_version: String,
    pub outcome: Outcome,
    /// Whether red, blue went down.
    pub fallen: [bool; 2],
    /// Red's and blue's metrics.
    pub metrics: [BoutMetrics; 2],
    pub duration_s: f64,
    /// Which actor run played it.
    pub actor: String,
}

impl BoutRecord {
    pub fn id(&self) -> String {
        bout_id(&self.tournament, self.pairing, self.round, self.corner)
    }

    /// Refuses what no honest bout reports: out-of-range fields, non-finite
    /// figures, oversized text.
    fn validate(&self) -> Result<(), StoreError> {
        let id = self.id();
        let bad = |field, value: String, reason| StoreError::Invalid {
            id: id.clone(),
            field,
            value,
            reason,
        };
        for (field, text) in [
            ("tournament", &self.tournament),
            ("engine", &self.engine),
            ("config_hash", &self.config_hash),
            ("binary_version", &self.binary_version),
            ("actor", &self.actor),
        ] {
            if text.is_empty() || text.len() > MAX_TEXT {
                let shown: String = text.chars().take(40).collect();
                return Err(bad(
                    field,
                    format!("{shown:?}"),
                    "empty or longer than MAX_TEXT",
                ));
            }
        }
        if self.corner > 1 {
            return Err(bad("corner", self.corner.to_string(), "not 0 or 1"));
        }
        if !(self.duration_s >= 0.0 && self.duration_s.is_finite()) {
            return Err(bad(
                "duration_s",
                self.duration_s.to_string(),
                "not a finite time ≥ 0",
            ));
        }
        for m in &self.metrics {
            for (field, v) in [
                ("landing_rate", m.landing_rate),
                ("engagement_rate", m.engagement_rate),
                ("base_stability", m.base_stability),
            ] {
                if !(0.0..=1.0).contains(&v) {
                    return Err(bad(field, v.to_string(), "not in [0, 1]"));
                }
            }
            for (field, v) in [
                ("torque_smoothness", m.torque_smoothness),
                ("max_hit_force", m.max_hit_force),
            ] {
                if !(v >= 0.0 && v.is_finite()) {
                    return Err(bad(field, v.to_string(), "not finite and ≥ 0"));
                }
            }
        }
        Ok(())
    }
}

/// The deterministic id of a bout: `tournament/pairing/round/corner`.
pub fn bout_id(tournament: &str, pairing: u32, round: u32, corner: u8) -> String {
    format!("{tournament}/{pairing}/{round}/{corner}")
}

/// What [`Store::record_bout`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stored {
    /// The result is new and committed.
    New,
    /// The same result was stored already; nothing changed.
    Duplicate,
}

/// The league's database.
pub struct Store {
    conn: Connection,
    path: String,
}

impl Store {
    /// Opens (creating if absent) and migrates the store at `path`.
    pub fn open(path: &Path) -> Result<Store, StoreError> {
        let name = path.display().to_string();
        let sql = |source| StoreError::Sqlite {
            path: name.clone(),
            source,
        };
        let mut conn = Connection::open(path).map_err(sql)?;
        conn.pragma_update(None, "journal_mode", "WAL")
            .map_err(sql)?;
        conn.pragma_update(None, "synchronous", "FULL")
            .map_err(sql)?;
        conn.pragma_update(None, "foreign_keys", true)
            .map_err(sql)?;
        conn.busy_timeout(std::time::Duration::from_secs(10))
            .map_err(sql)?;
        let found: i64 = conn
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .map_err(sql)?;
        if found > SCHEMA_VERSION {
            return Err(StoreError::NewerSchema { path: name, found });
        }
        for (v, step) in MIGRATIONS.iter().enumerate().skip(found.max(0) as usize) {
            let tx = conn.transaction().map_err(sql)?;
            tx.execute_batch(step).map_err(sql)?;
            tx.pragma_update(None, "user_version", v as i64 + 1)
                .map_err(sql)?;
            tx.commit().map_err(sql)?;
        }
        Ok(Store { conn, path: name })
    }

    /// The file's path, as errors name it.
    pub fn path(&self) -> &str {
        &self.path
    }
    pub(crate) fn conn(&self) -> &Connection {
        &self.conn
    }
    pub(crate) fn conn_mut(&mut self) -> &mut Connection {
        &mut self.conn
    }

    pub(crate) fn sql(&self, source: rusqlite::Error) -> StoreError {
        StoreError::Sqlite {
            path: self.path.clone(),
            source,
        }
    }

    /// The schema version of the open file.
    pub fn schema_version(&self) -> Result<i64, StoreError> {
        self.pragma("user_version")
    }

    /// An integer pragma of this connection (`synchronous`: 2 is FULL).
    pub fn pragma(&self, name: &str) -> Result<i64, StoreError> {
        self.conn
            .pragma_query_value(None, name, |r| r.get(0))
            .map_err(|e| self.sql(e))
    }

    /// Registers a participant (hashing its checkpoint) and returns its id;
    /// the same participant again returns the id it has.
    pub fn add_policy(&mut self, p: &Participant) -> Result<i64, StoreError> {
        let sha256 = match &p.checkpoint {
            Some(file) => Some(file_sha256(file)?),
            None => None,
        };
        let checkpoint = p.checkpoint.as_ref().map(|f| f.display().to_string());
        if let Some(old) = self.policy_named(&p.name)? {
            let same = (
                old.kind,
                &old.origin,
                &old.checkpoint,
                &old.sha256,
                &old.action_space,
            ) == (p.kind, &p.origin, &checkpoint, &sha256, &p.action_space);
            return match same {
                true => Ok(old.id),
                false => Err(StoreError::NameTaken {
                    name: p.name.clone(),
                    id: old.id,
                }),
            };
        }
        self.conn
            .execute(
                "INSERT INTO policies (name, kind, origin, checkpoint, sha256, action_space, created_unix)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                params![p.name, p.kind.as_str(), p.origin, checkpoint, sha256, p.action_space, now()],
            )
            .map_err(|e| self.sql(e))?;
        Ok(self.conn.last_insert_rowid())
    }

    const POLICY_COLUMNS: &'static str =
        "id, name, kind, origin, checkpoint, sha256, action_space, created_unix";

    fn policy_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<PolicyRecord> {
        Ok(PolicyRecord {
            id: r.get(0)?,
            name: r.get(1)?,
            kind: Kind::parse(&r.get::<_, String>(2)?),
            origin: r.get(3)?,
            checkpoint: r.get(4)?,
            sha256: r.get(5)?,
            action_space: r.get(6)?,
            created_unix: r.get(7)?,
        })
    }

    fn policy_named(&self, name: &str) -> Result<Option<PolicyRecord>, StoreError> {
        let q = format!(
            "SELECT {} FROM policies WHERE name = ?1",
            Self::POLICY_COLUMNS
        );
        self.conn
            .query_row(&q, [name], Self::policy_row)
            .optional()
            .map_err(|e| self.sql(e))
    }

    pub fn policy(&self, id: i64) -> Result<PolicyRecord, StoreError> {
        let q = format!(
            "SELECT {} FROM policies WHERE id = ?1",
            Self::POLICY_COLUMNS
        );
        self.conn
            .query_row(&q, [id], Self::policy_row)
            .optional()
            .map_err(|e| self.sql(e))?
            .ok_or(StoreError::UnknownPolicy(id))
    }

    /// Every participant, by id.
    pub fn policies(&self) -> Result<Vec<PolicyRecord>, StoreError> {
        let q = format!("SELECT {} FROM policies ORDER BY id", Self::POLICY_COLUMNS);
        let mut st = self.conn.prepare(&q).map_err(|e| self.sql(e))?;
        let rows = st
            .query_map([], Self::policy_row)
            .map_err(|e| self.sql(e))?;
        rows.collect::<Result<_, _>>().map_err(|e| self.sql(e))
    }

    /// Stores `b` exactly once (module docs); returns after the commit.
    pub fn record_bout(&mut self, b: &BoutRecord) -> Result<Stored, StoreError> {
        b.validate()?;
        for id in [b.red, b.blue] {
            self.policy(id)?;
        }
        let id = b.id();
        let metrics = serde_json::to_string(&b.metrics).expect("metrics serialise");
        // `tx` borrows the connection: errors are made without `self.sql`.
        let path = self.path.clone();
        let sql = |source| StoreError::Sqlite {
            path: path.clone(),
            source,
        };
        let tx = self.conn.transaction().map_err(sql)?;
        let inserted = tx
            .execute(
                "INSERT OR IGNORE INTO bouts (id, tournament, pairing, round, corner, red, blue, seed,
                   engine, config_hash, binary_version, outcome, fallen, metrics, duration_s, actor,
                   stored_unix)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17)",
                params![
                    id,
                    b.tournament,
                    b.pairing,
                    b.round,
                    b.corner,
                    b.red,
                    b.blue,
                    b.seed as i64,
                    b.engine,
                    b.config_hash,
                    b.binary_version,
                    b.outcome.as_str(),
                    b.fallen[0] as u8 | (b.fallen[1] as u8) << 1,
                    metrics,
                    b.duration_s,
                    b.actor,
                    now()
                ],
            )
            .map_err(sql)?;
        tx.commit().map_err(sql)?;
        if inserted == 1 {
            return Ok(Stored::New);
        }
        let old = self
            .bout(&id)?
            .expect("an ignored insert means the id is stored");
        match differing_field(&old, b) {
            None => Ok(Stored::Duplicate),
            Some(field) => Err(StoreError::Conflict { id, field }),
        }
    }

    const BOUT_COLUMNS: &'static str =
        "tournament, pairing, round, corner, red, blue, seed, engine,
        config_hash, binary_version, outcome, fallen, metrics, duration_s, actor";

    fn bout_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<BoutRecord> {
        let metrics: String = r.get(12)?;
        let metrics = serde_json::from_str(&metrics).map_err(|e| {
            rusqlite::Error::FromSqlConversionFailure(12, rusqlite::types::Type::Text, Box::new(e))
        })?;
        let fallen: u8 = r.get(11)?;
        Ok(BoutRecord {
            tournament: r.get(0)?,
            pairing: r.get(1)?,
            round: r.get(2)?,
            corner: r.get(3)?,
            red: r.get(4)?,
            blue: r.get(5)?,
            seed: r.get::<_, i64>(6)? as u64,
            engine: r.get(7)?,
            config_hash: r.get(8)?,
            binary_version: r.get(9)?,
            outcome: Outcome::parse(&r.get::<_, String>(10)?),
            fallen: [fallen & 1 != 0, fallen & 2 != 0],
            metrics,
            duration_s: r.get(13)?,
            actor: r.get(14)?,
        })
    }

    /// The stored bout `id`, if any.
    pub fn bout(&self, id: &str) -> Result<Option<BoutRecord>, StoreError> {
        let q = format!("SELECT {} FROM bouts WHERE id = ?1", Self::BOUT_COLUMNS);
        self.conn
            .query_row(&q, [id], Self::bout_row)
            .optional()
            .map_err(|e| self.sql(e))
    }

    /// A tournament's bouts in (pairing, round, corner) order.
    pub fn bouts(&self, tournament: &str) -> Result<Vec<BoutRecord>, StoreError> {
        self.select_bouts("WHERE tournament = ?1", [tournament])
    }

    /// One pairing's bouts of a tournament, in (round, corner) order.
    pub fn pairing_bouts(
        &self,
        tournament: &str,
        pairing: u32,
    ) -> Result<Vec<BoutRecord>, StoreError> {
        self.select_bouts(
            "WHERE tournament = ?1 AND pairing = ?2",
            params![tournament, pairing],
        )
    }

    /// Every stored bout, in (tournament, pairing, round, corner) order.
    pub fn all_bouts(&self) -> Result<Vec<BoutRecord>, StoreError> {
        self.select_bouts("", [])
    }

    fn select_bouts<P: rusqlite::Params>(
        &self,
        filter: &str,
        params: P,
    ) -> Result<Vec<BoutRecord>, StoreError> {
        let q = format!(
            "SELECT {} FROM bouts {filter} ORDER BY tournament, pairing, round, corner",
            Self::BOUT_COLUMNS
        );
        let mut st = self.conn.prepare(&q).map_err(|e| self.sql(e))?;
        let rows = st
            .query_map(params, Self::bout_row)
            .map_err(|e| self.sql(e))?;
        rows.collect::<Result<_, _>>().map_err(|e| self.sql(e))
    }

    /// A tournament's `limit` most recently stored bouts, newest first.
    pub fn recent_bouts(
        &self,
        tournament: &str,
        limit: usize,
    ) -> Result<Vec<BoutRecord>, StoreError> {
        let q = format!(
            "SELECT {} FROM bouts WHERE tournament = ?1 ORDER BY stored_unix DESC, id LIMIT ?2",
            Self::BOUT_COLUMNS
        );
        let mut st = self.conn.prepare(&q).map_err(|e| self.sql(e))?;
        let rows = st
            .query_map(params![tournament, limit as i64], Self::bout_row)
            .map_err(|e| self.sql(e))?;
        rows.collect::<Result<_, _>>().map_err(|e| self.sql(e))
    }

    /// Bouts stored of one tournament.
    pub fn count_bouts(&self, tournament: &str) -> Result<u64, StoreError> {
        self.conn
            .query_row(
                "SELECT COUNT(*) FROM bouts WHERE tournament = ?1",
                [tournament],
                |r| r.get::<_, i64>(0),
            )
            .map(|n| n as u64)
            .map_err(|e| self.sql(e))
    }

    /// Bouts stored, over all tournaments.
    pub fn bout_count(&self) -> Result<u64, StoreError> {
        self.conn
            .query_row("SELECT COUNT(*) FROM bouts", [], |r| r.get::<_, i64>(0))
            .map(|n| n as u64)
            .map_err(|e| self.sql(e))
    }

    /// Registers tournament `name` with its manifest and bout
    /// configuration (TOML texts) and returns its record; the same again
    /// returns the stored one, a different manifest or configuration under
    /// a stored name is refused (its bouts would not be one tournament).
    pub fn register_tournament(
        &mut self,
        name: &str,
        manifest: &str,
        config: &str,
    ) -> Result<TournamentRecord, StoreError> {
        if let Some(old) = self.tournament(name)? {
            let what = if old.manifest != manifest {
                "manifest"
            } else if old.config != config {
                "bout configuration"
            } else {
                return Ok(old);
            };
            return Err(StoreError::TournamentChanged {
                name: name.into(),
                what,
            });
        }
        let t = TournamentRecord {
            name: name.into(),
            manifest: manifest.into(),
            config: config.into(),
            config_hash: sha256_hex(config.as_bytes()),
            created_unix: now(),
        };
        self.conn
            .execute(
                "INSERT INTO tournaments (name, manifest, config, config_hash, created_unix)
                 VALUES (?1, ?2, ?3, ?4, ?5)",
                params![t.name, t.manifest, t.config, t.config_hash, t.created_unix],
            )
            .map_err(|e| self.sql(e))?;
        Ok(t)
    }

    pub fn tournament(&self, name: &str) -> Result<Option<TournamentRecord>, StoreError> {
        self.conn
            .query_row(
                "SELECT name, manifest, config, config_hash, created_unix FROM tournaments WHERE name = ?1",
                [name],
                |r| {
                    Ok(TournamentRecord {
                        name: r.get(0)?,
                        manifest: r.get(1)?,
                        config: r.get(2)?,
                        config_hash: r.get(3)?,
                        created_unix: r.get(4)?,
                    })
                },
            )
            .optional()
            .map_err(|e| self.sql(e))
    }

    /// Every tournament's name, oldest first.
    pub fn tournament_names(&self) -> Result<Vec<String>, StoreError> {
        let mut st = self
            .conn
            .prepare("SELECT name FROM tournaments ORDER BY created_unix, name")
            .map_err(|e| self.sql(e))?;
        let rows = st.query_map([], |r| r.get(0)).map_err(|e| self.sql(e))?;
        rows.collect::<Result<_, _>>().map_err(|e| self.sql(e))
    }

    /// Records a pairing's SPRT stop (the first decision stands).
    pub fn record_decision(
        &mut self,
        tournament: &str,
        d: &SprtDecision,
    ) -> Result<(), StoreError> {
        self.conn
            .execute(
                "INSERT OR IGNORE INTO sprt_decisions (tournament, pairing, decision, llr, pairs, decided_unix)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                params![tournament, d.pairing, d.decision, d.llr, d.pairs as i64, now()],
            )
            .map_err(|e| self.sql(e))?;
        Ok(())
    }

    /// A tournament's SPRT stops, by pairing.
    pub fn decisions(&self, tournament: &str) -> Result<Vec<SprtDecision>, StoreError> {
        let mut st = self
            .conn
            .prepare(
                "SELECT pairing, decision, llr, pairs FROM sprt_decisions WHERE tournament = ?1 ORDER BY pairing",
            )
            .map_err(|e| self.sql(e))?;
        let rows = st
            .query_map([tournament], |r| {
                Ok(SprtDecision {
                    pairing: r.get(0)?,
                    decision: r.get(1)?,
                    llr: r.get(2)?,
                    pairs: r.get::<_, i64>(3)? as u64,
                })
            })
            .map_err(|e| self.sql(e))?;
        rows.collect::<Result<_, _>>().map_err(|e| self.sql(e))
    }

    /// Stores a rating snapshot of `tournament` (for Elo over time).
    pub fn record_ratings(
        &mut self,
        tournament: &str,
        table: &serde_json::Value,
    ) -> Result<(), StoreError> {
        self.conn
            .execute(
                "INSERT INTO ratings (tournament, taken_unix, table_json) VALUES (?1, ?2, ?3)",
                params![tournament, now(), table.to_string()],
            )
            .map_err(|e| self.sql(e))?;
        Ok(())
    }

    /// A tournament's rating snapshots, oldest first.
    pub fn rating_history(&self, tournament: &str) -> Result<Vec<RatingSnapshot>, StoreError> {
        let mut st = self
            .conn
            .prepare("SELECT taken_unix, table_json FROM ratings WHERE tournament = ?1 ORDER BY id")
            .map_err(|e| self.sql(e))?;
        let rows = st
            .query_map([tournament], |r| {
                let text: String = r.get(1)?;
                let table = serde_json::from_str(&text).map_err(|e| {
                    rusqlite::Error::FromSqlConversionFailure(
                        1,
                        rusqlite::types::Type::Text,
                        Box::new(e),
                    )
                })?;
                Ok(RatingSnapshot {
                    taken_unix: r.get(0)?,
                    table,
                })
            })
            .map_err(|e| self.sql(e))?;
        rows.collect::<Result<_, _>>().map_err(|e| self.sql(e))
    }

    /// `PRAGMA integrity_check`'s verdict (`"ok"` for a sound file).
    pub fn integrity_check(&self) -> Result<String, StoreError> {
        self.conn
            .query_row("PRAGMA integrity_check", [], |r| r.get(0))
            .map_err(|e| self.sql(e))
    }
}

/// The first field in which a stored result and a re-delivered one differ
/// (the actor that played it and the time it was stored may).
fn differing_field(a: &BoutRecord, b: &BoutRecord) -> Option<&'static str> {
    [
        ("red", a.red == b.red),
        ("blue", a.blue == b.blue),
        ("seed", a.seed == b.seed),
        ("engine", a.engine == b.engine),
        ("config_hash", a.config_hash == b.config_hash),
        ("binary_version", a.binary_version == b.binary_version),
        ("outcome", a.outcome == b.outcome),
        ("fallen", a.fallen == b.fallen),
        ("metrics", a.metrics == b.metrics),
        ("duration_s", a.duration_s == b.duration_s),
    ]
    .into_iter()
    .find(|(_, same)| !same)
    .map(|(f, _)| f)
}

fn now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}
