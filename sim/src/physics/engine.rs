//! The narrow interface between the arena and a physics engine.
//!
//! In: robot states (for resets), per-joint PD targets and gains, pushes.
//! Out: robot states, link world poses, applied joint torques and contact
//! forces between robots and with the ground. Observations, rewards, bout
//! rules and metrics are computed from these outputs only, so a second
//! engine (MuJoCo) can be added by implementing [`PhysicsEngine`].

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

/// Generalised state of one robot (world frame, z up).
#[derive(Clone, Debug, PartialEq)]
pub struct RobotState {
    /// Root link origin, m.
    pub root_pos: Vector3<f64>,
    pub root_quat: UnitQuaternion<f64>,
    /// Root linear velocity (of the root link origin), m/s.
    pub root_lin_vel: Vector3<f64>,
    /// Root angular velocity, world frame, rad/s.
    pub root_ang_vel: Vector3<f64>,
    /// Joint angles in model order, rad.
    pub joint_pos: Vec<f64>,
    /// Joint velocities, rad/s.
    pub joint_vel: Vec<f64>,
}

impl RobotState {
    /// A robot at rest in the given pose.
    pub fn at_rest(
        root_pos: Vector3<f64>,
        root_quat: UnitQuaternion<f64>,
        joint_pos: Vec<f64>,
    ) -> Self {
        let n = joint_pos.len();
        RobotState {
            root_pos,
            root_quat,
            root_lin_vel: Vector3::zeros(),
            root_ang_vel: Vector3::zeros(),
            joint_pos,
            joint_vel: vec![0.0; n],
        }
    }

    /// True if every number is finite.
    pub fn is_finite(&self) -> bool {
        self.root_pos
            .iter()
            .chain(self.root_lin_vel.iter())
            .chain(self.root_ang_vel.iter())
            .all(|v| v.is_finite())
            && self.root_quat.coords.iter().all(|v| v.is_finite())
            && self
                .joint_pos
                .iter()
                .chain(&self.joint_vel)
                .all(|v| v.is_finite())
    }
}

/// One side of a contact: a robot's link, or the ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Body {
    Ground,
    Link { robot: usize, link: usize },
}

/// Contact force between two bodies during the last physics step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForce {
    /// Ordered so that `a < b` (the ground sorts first).
    pub a: Body,
    pub b: Body,
    /// The normal force, summed over the contact points between the two
    /// bodies, N: the solver's normal impulse / dt on rapier, the normal
    /// component of `mj_contactForce` on MuJoCo. Friction is not included,
    /// on either engine.
    pub force: f64,
}

/// Which contacts an engine reads back and reports ([`PhysicsEngine::contacts`]).
/// Link indices are in model order and apply to every robot.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactFilter {
    /// Per link: whether its contacts with the ground are reported.
    pub ground: Vec<bool>,
    /// `between[a][b]`: whether contacts between link `a` of one robot and
    /// link `b` of another are reported (kept symmetric by [`Self::pair`]).
    pub between: Vec<Vec<bool>>,
}

impl ContactFilter {
    /// Every robot–ground and robot–robot contact (the engines' default).
    pub fn all(links: usize) -> Self {
        ContactFilter {
            ground: vec![true; links],
            between: vec![vec![true; links]; links],
        }
    }

    /// No contact at all.
    pub fn none(links: usize) -> Self {
        ContactFilter {
            ground: vec![false; links],
            between: vec![vec![false; links]; links],
        }
    }

    /// Reports contacts between link `a` of one robot and link `b` of
    /// another (either way round).
    pub fn pair(&mut self, a: usize, b: usize) {
        self.between[a][b] = true;
        self.between[b][a] = true;
    }

    /// Whether a contact between `a` and `b` is reported (self-contacts never are).
    pub fn wants(&self, a: Body, b: Body) -> bool {
        match (a, b) {
            (Body::Ground, Body::Link { link, .. }) | (Body::Link { link, .. }, Body::Ground) => {
                self.ground[link]
            }
            (
                Body::Link {
                    robot: ra,
                    link: la,
                },
                Body::Link {
                    robot: rb,
                    link: lb,
                },
            ) => ra != rb && self.between[la][lb],
            (Body::Ground, Body::Ground) => false,
        }
    }
}

/// Adds `force` (> 0) to the `a`–`b` entry of `contacts`, creating it with
/// the bodies ordered `a < b`; contacts within one robot are not reported.
pub(crate) fn add_contact(contacts: &mut Vec<ContactForce>, a: Body, b: Body, force: f64) {
    let same_robot =
        matches!((a, b), (Body::Link { robot: ra, .. }, Body::Link { robot: rb, .. }) if ra == rb);
    if same_robot || !(force > 0.0) {
        return;
    }
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    match contacts.iter_mut().find(|c| c.a == a && c.b == b) {
        Some(c) => c.force += force,
        None => contacts.push(ContactForce { a, b, force }),
    }
}

/// Per-episode physical variations (domain randomisation) applied at reset.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldVariation {
    /// Ground friction coefficient.
    pub ground_friction: f64,
    /// Extra centre-of-mass offset per robot for one link: `(link, offset m)`.
    pub com_offsets: Vec<Vec<(usize, Vector3<f64>)>>,
}

/// A physics engine hosting one or more copies of a robot model.
pub trait PhysicsEngine: Send {
    /// Physics time step, s.
    fn dt(&self) -> f64;
    fn num_robots(&self) -> usize;
    /// Puts every robot in the given state (velocities included) and
    /// applies the variation; clears contacts and torques.
    fn reset(&mut self, states: &[RobotState], variation: &WorldVariation);
    /// Sets the PD targets (rad) and gains (N·m/rad, N·m·s/rad) of a robot's
    /// joint actuators; they hold until changed.
    fn set_pd(&mut self, robot: usize, targets: &[f64], kp: &[f64], kd: &[f64]);
    /// Advances one physics step.
    fn step(&mut self);
    /// Current state of a robot.
    fn state(&self, robot: usize, out: &mut RobotState);
    /// World pose of each link of a robot, model order.
    fn link_poses(&self, robot: usize, out: &mut Vec<Isometry3<f64>>);
    /// Joint torques the actuators applied during the last step, N·m.
    fn torques(&self, robot: usize) -> &[f64];
    /// Contacts between different bodies (robot–robot, robot–ground) with
    /// force > 0 during the last step, among those the contact filter
    /// selects (all by default). Self-contacts are not reported.
    fn contacts(&self) -> &[ContactForce];
    /// Reads back and reports only the contacts `filter` selects from the
    /// next step on (an engine may then skip computing the others' forces).
    fn set_contact_filter(&mut self, filter: &ContactFilter);
    /// Adds a velocity change to a robot's root (an external push), m/s.
    fn push(&mut self, robot: usize, delta_v: Vector3<f64>);
}
