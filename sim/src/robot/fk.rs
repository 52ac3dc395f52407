//! Forward kinematics in nalgebra, independent of any physics engine.
//!
//! `T_world(link) = T_world(parent) · T_offset(link) · R(axis, q_joint)`,
//! with the root's world pose given by the floating base.

use super::model::{RobotModel, Shape, quat_wxyz};
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

/// Root pose plus joint angles: the robot's generalised position.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotPose {
    /// World position of the root link origin, m.
    pub root_pos: Vector3<f64>,
    /// World orientation of the root.
    pub root_quat: UnitQuaternion<f64>,
    /// Joint angles in model order, rad.
    pub joints: Vec<f64>,
}

impl RobotPose {
    /// The root as an isometry.
    pub fn root(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.root_pos), self.root_quat)
    }
}

/// Precomputed kinematic tree for fast repeated FK.
#[derive(Clone, Debug)]
pub struct Kinematics {
    parents: Vec<Option<usize>>,
    offsets: Vec<Isometry3<f64>>,
    axes: Vec<Option<(usize, Unit<Vector3<f64>>)>>,
    num_joints: usize,
}

impl Kinematics {
    pub fn new(model: &RobotModel) -> Self {
        let jidx = model.link_joint_indices();
        Kinematics {
            parents: model.parents(),
            offsets: model.links.iter().map(|l| l.parent_offset()).collect(),
            axes: model
                .links
                .iter()
                .zip(&jidx)
                .map(|(l, j)| {
                    let j = (*j)?;
                    Some((
                        j,
                        Unit::new_normalize(Vector3::from(l.joint.as_ref()?.axis)),
                    ))
                })
                .collect(),
            num_joints: model.num_joints(),
        }
    }

    /// Number of links.
    pub fn num_links(&self) -> usize {
        self.parents.len()
    }

    /// World pose of every link. Panics if `pose.joints` has the wrong length.
    pub fn forward(&self, pose: &RobotPose) -> Vec<Isometry3<f64>> {
        let mut out = Vec::with_capacity(self.num_links());
        self.forward_into(pose, &mut out);
        out
    }

    /// As [`Self::forward`], reusing `out`'s allocation.
    pub fn forward_into(&self, pose: &RobotPose, out: &mut Vec<Isometry3<f64>>) {
        assert_eq!(pose.joints.len(), self.num_joints, "joint vector length");
        out.clear();
        for i in 0..self.parents.len() {
            let local = match self.axes[i] {
                Some((j, axis)) => {
                    self.offsets[i] * UnitQuaternion::from_axis_angle(&axis, pose.joints[j])
                }
                None => Isometry3::identity(),
            };
            let world = match self.parents[i] {
                Some(p) => out[p] * local,
                None => pose.root() * local,
            };
            out.push(world);
        }
    }
}

/// World-space centres of each link's colliders' lowest points: the
/// minimum z over all colliders of a link (used for foot-height checks).
pub fn link_min_z(model: &RobotModel, link: usize, world: &Isometry3<f64>) -> f64 {
    let mut z = f64::INFINITY;
    for g in &model.links[link].geoms {
        match g.shape {
            Shape::Sphere { center, radius } => {
                z = z.min((world * Point3::from(center)).z - radius);
            }
            Shape::Capsule { from, to, radius } => {
                let a = (world * Point3::from(from)).z;
                let b = (world * Point3::from(to)).z;
                z = z.min(a.min(b) - radius);
            }
        }
    }
    z
}

/// Inertial frame of a link, in the link frame.
pub fn inertial_frame(model: &RobotModel, link: usize) -> Isometry3<f64> {
    let i = &model.links[link].inertial;
    Isometry3::from_parts(Translation3::from(Vector3::from(i.com)), quat_wxyz(i.quat))
}
