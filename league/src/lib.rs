//! # striker-league
//!
//! The league: who boxes, what every bout gave, the ratings and tests
//! built on them, and the tournaments that play them.
//!
//! - [`store`]: the durable store, SQLite in WAL mode with full fsync and a
//!   versioned schema: participants ([`PolicyRecord`]: checkpoints with
//!   their sha256, or scripted opponents) and bouts ([`BoutRecord`], one row
//!   per deterministic [`bout_id`], so a result delivered twice is stored
//!   once and a conflicting one is refused).
//! - [`ratings`]: Bradley–Terry maximum-likelihood ratings on the Elo scale
//!   with bootstrap intervals.
//! - [`payoff`]: the payoff matrix with Wilson intervals, and the cycles
//!   of its majority graph.
//! - [`standings`]: stored bouts as rating games, and each participant's
//!   safety co-ratings (falls per minute, BOS, TS_τ, η_hit, ER).
//! - [`sprt`]: the pentanomial GSPRT with normalised-Elo bounds, for a
//!   gauntlet's early stop.
//! - [`tournament`]: TOML manifests (round robin, gauntlet) and the bouts
//!   they schedule: seeded pairs with the corners swapped, resumable from
//!   the store.
//! - [`dispatch`]: a tournament's bouts lent to actors, taken back from
//!   actors that are gone.
//! - [`wire`]: the server's messages to and from actors.
//! - [`report`]: standings, payoff matrix, cycles, progress and Table I,
//!   for every way the standings are shown.
//! - [`reservoir`]: NFSP's per-agent reservoirs (Vitter's algorithm R),
//!   durable in the store, and [`average`]: the average policy fit to one.
//! - [`population`]: self-play's versioned opponents, the matches against
//!   them and each method's matchmaking.
//!
//! ```
//! use striker_league::store::{Participant, Store};
//! let dir = tempfile::tempdir().unwrap();
//! let mut store = Store::open(&dir.path().join("league.db")).unwrap();
//! let id = store.add_policy(&Participant::scripted("standing", "standing")).unwrap();
//! assert_eq!(store.policy(id).unwrap().name, "standing");
//! ```

pub mod average;
pub mod dispatch;
pub mod payoff;
pub mod population;
pub mod ratings;
pub mod report;
pub mod reservoir;
pub mod sprt;
pub mod standings;
pub mod store;
pub mod tournament;
pub mod wire;

/// The standings page `striker league serve --http` serves: plain HTML and
/// JS that polls the server's JSON (no build step).
pub const STANDINGS_PAGE: &str = include_str!("standings.html");

pub use store::{
    BoutRecord, Kind, Outcome, Participant, PolicyRecord, Store, StoreError, Stored,
    TournamentRecord, bout_id,
};
