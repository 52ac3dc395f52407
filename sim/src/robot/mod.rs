//! Robot descriptions: the project's own format ([`RobotModel`]), the
//! built-in Unitree G1, the MJCF importer and forward kinematics.

mod fk;
mod g1;
mod mjcf;
mod model;

pub use fk::{Kinematics, RobotPose, inertial_frame, link_min_z};
pub use g1::{G1_TOML, g1};
pub use mjcf::{import_mjcf, import_mjcf_str};
pub use model::*;
