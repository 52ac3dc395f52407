//! Harness of the fault tests (`tests/faults.rs`, `tests/netns.rs`), on top
//! of the shared helpers of `tests/common` (child guards that kill their
//! process on drop, bounded waits, JSON files): a test file declares both,
//! `mod common; mod harness;`.
//!
//! - [`Fleet`]: actor processes `0..n` that are killed with `kill -9` and
//!   restarted (crash-only: each start is a new run id).
//! - [`wait_status`], [`finish`]: follow the learner through `status.json`,
//!   failing early if it exits; once training ended, stop the actors
//!   gracefully and collect `report.json`.
//! - [`freeze`]: `SIGSTOP` a process and wait until the kernel shows it
//!   stopped.
//! - [`RunDir`]: the learner's run folder: `status.json` (rewritten every
//!   second), `report.json`, `updates.jsonl` (one line per update, at
//!   once), the checkpoint's metadata.
//! - [`rss_bytes`]: `VmRSS` of a process from `/proc/PID/status`.
//! - [`assert_no_stale_shm`]: no dead iceoryx2 node and no file left for a
//!   prefix.
//! - [`NetnsPair`], [`in_netns`]: two network namespaces joined by a veth
//!   pair, deleted on drop; a closure run inside one of them.
//!
//! Polls ([`poll_until`]) observe; they never pace what is tested, and
//! every one has a deadline.
#![allow(dead_code, unused_imports)]

mod netns;
mod rundir;
mod training;

pub use netns::{NetnsPair, in_netns};
pub use rundir::{RunDir, assert_no_stale_shm, rss_bytes};
pub use training::{
    ActorLauncher, Fleet, GRACEFUL, finish, freeze, poll_until, runs_with_chunks, striker,
    wait_status,
};

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_striker");
