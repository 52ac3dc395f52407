//! Harness of the fault tests (`tests/faults.rs`, `tests/netns.rs`): the
//! `striker` processes they start, signals, `/proc` sampling, the learner's
//! run folder read with deadlines, iceoryx2 leftovers, network namespaces.
//!
//! - [`Proc`]: a child process that cannot outlive its test: dropped (also
//!   while a failing test unwinds) it is continued and killed (`SIGKILL`),
//!   then reaped. Its stdout and stderr go to files in the test's folder;
//!   a failure message quotes their tail.
//! - [`wait_for`]: polls a condition until a deadline and fails naming what
//!   it waited for. The polls observe; they never pace the system.
//! - [`RunDir`]: `status.json` (rewritten every second by the learner) and
//!   `report.json` (written at exit), `updates.jsonl`, the checkpoint.
//! - [`rss_bytes`]: `VmRSS` of a process from `/proc/PID/status`.
//! - [`assert_no_stale_shm`]: no dead iceoryx2 node and no file left for a
//!   prefix.
//! - [`Fleet`], [`wait_status`], [`finish`]: a learner and its actors
//!   as processes: kill and restart actors, follow the learner's phases,
//!   stop the actors once training ended and collect the report.
//! - [`NetnsPair`]: two network namespaces joined by a veth pair, deleted
//!   on drop.
#![allow(dead_code, unused_imports)]

mod netns;
mod proc;
mod rundir;
mod training;

pub use netns::{NetnsPair, in_netns};
pub use proc::{Proc, Signal, poll_until, wait_for};
pub use rundir::{RunDir, assert_no_stale_shm, iceoryx2_prefix, rss_bytes};
pub use training::{
    ActorLauncher, Fleet, GRACEFUL, finish, phase, runs_with_chunks, striker, wait_status,
};

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_striker");
