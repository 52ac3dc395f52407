//! The runtime's view of a robot ([`Robot`]) and of the boxer's opponent
//! ([`PoseSource`]): what a simulated robot and a real one both provide.

use nalgebra::Isometry3;
use striker_sim::physics::RobotState;
use striker_sim::robot::RobotModel;

/// A state reading with the robot clock's time it was taken at.
#[derive(Clone, Debug)]
pub struct Stamped {
    /// s, on the clock of [`Robot::now`].
    pub stamp: f64,
    pub state: RobotState,
}

/// One cycle's command per joint, model order, as the G1's motor drivers
/// take it: `τ = kp (q − θ) + kd (dq − θ̇) + tau`, clamped by the driver to
/// the joint's torque limit.
#[derive(Clone, Debug, PartialEq)]
pub struct JointCommand {
    pub q: Vec<f64>,
    pub dq: Vec<f64>,
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
    pub tau: Vec<f64>,
}

impl JointCommand {
    pub fn zeros(n: usize) -> Self {
        JointCommand {
            q: vec![0.0; n],
            dq: vec![0.0; n],
            kp: vec![0.0; n],
            kd: vec![0.0; n],
            tau: vec![0.0; n],
        }
    }
}

/// Why a robot call failed.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("robot: {0}")]
    Backend(String),
}

/// A robot the runtime drives at its control rate.
pub trait Robot {
    /// Its kinematic model: joint order, limits, armature, torque limits.
    fn model(&self) -> &RobotModel;
    /// The robot clock, s.
    fn now(&self) -> f64;
    /// The latest state reading (maybe old: the stamp says).
    fn read(&mut self) -> Result<Stamped, RobotError>;
    /// Sends a command; it holds until the next one.
    fn send(&mut self, cmd: &JointCommand) -> Result<(), RobotError>;
    /// Returns at robot time `t` (a simulator steps its physics until then,
    /// hardware sleeps).
    fn wait_until(&mut self, t: f64) -> Result<(), RobotError>;
}

/// What is known of the opponent: its root and its links' poses (model
/// order; in sim the other robot's, on hardware motion capture's).
#[derive(Clone, Debug)]
pub struct OpponentPose {
    /// s, on the robot clock.
    pub stamp: f64,
    /// Root position, orientation and linear velocity (joints unused).
    pub root: RobotState,
    pub links: Vec<Isometry3<f64>>,
}

/// Where the boxer's opponent comes from.
pub trait PoseSource {
    /// The latest opponent pose, if any has arrived.
    fn opponent(&mut self) -> Option<OpponentPose>;
}
