//! The boxing arena: one or two robots on a ground plane, 200 Hz physics
//! under 50 Hz control, bout rules, metrics and domain randomisation.
//!
//! A control step takes joint-position targets per robot, runs
//! `decimation` physics steps, and reports hits and the bout end. Robots
//! spawn in the model's spawn keyframe, facing each other along x.

mod bout;
mod config;
mod env;
mod randomize;

pub use bout::{BoutEnd, BoutResult, BoutRules, EndReason, Hit, StepFrame};
pub use config::{ArenaConfig, BoutConfig, ConfigError, EngineKind, PdConfig, RandomizationConfig};
pub use env::{
    Arena, ArenaError, Controller, Gains, StepInfo, StepTimings, new_engine, spawn_pose,
    spawn_states,
};
pub use randomize::Randomizer;
