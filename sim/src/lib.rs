//! # striker-sim
//!
//! The physical ground of Striker: the Unitree G1 robot model, the rapier
//! boxing arena, the motion library, bout metrics and MCAP recordings.
//!
//! - [`robot`]: [`robot::RobotModel`], the built-in [`robot::g1`], MJCF
//!   import and forward kinematics.
//! - [`physics`]: the [`physics::PhysicsEngine`] interface and its rapier
//!   implementation.
//! - [`arena`]: [`arena::Arena`], one or two robots under 50 Hz control,
//!   bout rules, domain randomisation.
//! - [`metrics`]: landing rate, engagement, base stability, torque
//!   smoothness, MPKPE. [`obs`]: observation layouts.
//! - [`motion`]: [`motion::MotionClip`]s at 50 Hz from LAFAN-style CSVs,
//!   the built-in boxing clips, mirroring and a binary cache.
//! - [`record`]: MCAP recordings for Foxglove and their summaries.
//!
//! ```
//! use striker_sim::robot::{g1, Kinematics, RobotPose};
//! let model = g1();
//! assert_eq!(model.num_joints(), 29);
//! let (z, q) = model.keyframe("home").unwrap();
//! let pose = RobotPose { root_pos: [0.0, 0.0, z].into(), root_quat: Default::default(), joints: q };
//! let links = Kinematics::new(&model).forward(&pose);
//! assert_eq!(links.len(), model.links.len());
//! ```

pub mod arena;
pub mod metrics;
pub mod motion;
pub mod obs;
pub mod physics;
pub mod record;
pub mod robot;
