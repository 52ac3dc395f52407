//! Physics engines behind one narrow interface ([`PhysicsEngine`]).

mod engine;
mod rapier;

pub use engine::{Body, ContactForce, PhysicsEngine, RobotState, WorldVariation};
pub use rapier::{RapierConfig, RapierEngine};
