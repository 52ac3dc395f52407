//! Robot tasks: environments on the physics arena.
//!
//! - [`tracker`]: Stage I motion tracking ([`tracker::TrackerEnv`]).

pub mod tracker;
