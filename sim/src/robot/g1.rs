//! The built-in Unitree G1 29-DoF (rev 1.0) in the project's format, written
//! from the public figures (link tree, inertials, joint axes and limits,
//! armature, torque limits, primitive colliders, keyframes).

use super::model::RobotModel;

/// The G1 description file, embedded.
pub const G1_TOML: &str = include_str!("../../robots/g1_29dof.toml");

/// The built-in G1 model.
pub fn g1() -> RobotModel {
    RobotModel::from_toml_str(G1_TOML, "robots/g1_29dof.toml")
        .expect("built-in G1 description is valid")
}
