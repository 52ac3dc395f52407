//! Physics engines behind one narrow interface ([`PhysicsEngine`]): rapier
//! (always built) and MuJoCo (cargo feature `mujoco`).

mod engine;
mod mjcf_scene;
#[cfg(feature = "mujoco")]
mod mujoco;
mod rapier;

pub use engine::{Body, ContactFilter, ContactForce, PhysicsEngine, RobotState, WorldVariation};
pub use mjcf_scene::{MjcfScene, MujocoConfig, arena_mjcf, scoped};
#[cfg(feature = "mujoco")]
pub use mujoco::{MujocoEngine, MujocoError};
pub use rapier::{RapierConfig, RapierEngine, SolverPoints};
