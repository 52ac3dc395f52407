//! Damped least-squares inverse kinematics for one leg (or any chain from
//! the root to an end link), used to keep the built-in clips' feet planted.
//!
//! For the chain joints `k` (world axis `a_k` through origin `o_k`) and the
//! end link at `p` with rotation `R`, the 6 × n Jacobian has columns
//! `[a_k × (p − o_k); a_k]`. The pose error is `e = [p* − p; log(R* Rᵀ)]`
//! and each step is `Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`, followed by clamping every
//! joint to its range. The G1 leg has exactly 6 joints, so a reachable,
//! in-range target is met to [`IK_TOLERANCE`].

use super::error::MotionError;
use crate::robot::{Kinematics, RobotModel, RobotPose};
use nalgebra::{Isometry3, Matrix6, SMatrix, Vector3, Vector6};

/// Converged when both the position error (m) and the rotation error (rad)
/// are below this.
pub const IK_TOLERANCE: f64 = 1e-7;
/// Damping `λ` of the least-squares step (keeps steps bounded near
/// singularities such as a straight knee).
const IK_DAMPING: f64 = 1e-3;
/// Iteration cap; a warm-started solve usually needs 2–4.
const IK_MAX_ITERS: usize = 200;
/// Chain length the solver is written for.
const LEG_JOINTS: usize = 6;

/// A 6-joint chain from the root to an end link.
#[derive(Clone, Debug)]
pub struct LegIk {
    kin: Kinematics,
    end: usize,
    /// `(link index, joint index, local axis, range)` from hip to ankle.
    chain: Vec<(usize, usize, Vector3<f64>, [f64; 2])>,
}

impl LegIk {
    /// The chain ending at link `end_link` (e.g. `left_ankle_roll_link`).
    pub fn new(model: &RobotModel, end_link: &str) -> Result<LegIk, MotionError> {
        let fail = |message: String| MotionError::Builtin {
            clip: "*".into(),
            message,
        };
        let end = model
            .link_index(end_link)
            .ok_or_else(|| fail(format!("robot `{}` has no link `{end_link}`", model.name)))?;
        let parents = model.parents();
        let jidx = model.link_joint_indices();
        let mut chain = Vec::new();
        let mut at = Some(end);
        while let Some(l) = at {
            if let (Some(j), Some(joint)) = (jidx[l], &model.links[l].joint) {
                chain.push((l, j, Vector3::from(joint.axis), joint.range));
            }
            at = parents[l];
        }
        chain.reverse();
        if chain.len() != LEG_JOINTS {
            return Err(fail(format!(
                "`{end_link}` is {} joints from the root, the leg solver needs {LEG_JOINTS}",
                chain.len()
            )));
        }
        Ok(LegIk {
            kin: Kinematics::new(model),
            end,
            chain,
        })
    }

    /// Indices (model order) of the chain's joints, hip to ankle.
    pub fn joint_indices(&self) -> impl Iterator<Item = usize> + '_ {
        self.chain.iter().map(|c| c.1)
    }

    /// World pose of the end link for `pose`.
    pub fn end_pose(&self, pose: &RobotPose) -> Isometry3<f64> {
        self.kin.forward(pose)[self.end]
    }

    /// Moves the chain's joints in `pose` (others untouched) until the end
    /// link reaches `target`. Returns the final `(position, rotation)`
    /// error; `Err` if it did not converge (unreachable or out of range).
    pub fn solve(
        &self,
        pose: &mut RobotPose,
        target: &Isometry3<f64>,
    ) -> Result<(f64, f64), String> {
        let mut links = Vec::with_capacity(self.kin.num_links());
        let mut err = (f64::INFINITY, f64::INFINITY);
        for _ in 0..IK_MAX_ITERS {
            self.kin.forward_into(pose, &mut links);
            let cur = links[self.end];
            let dp = target.translation.vector - cur.translation.vector;
            let dr = (target.rotation * cur.rotation.inverse()).scaled_axis();
            err = (dp.norm(), dr.norm());
            if err.0 < IK_TOLERANCE && err.1 < IK_TOLERANCE {
                return Ok(err);
            }
            let e = Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
            let mut jac = SMatrix::<f64, 6, LEG_JOINTS>::zeros();
            for (c, (l, _, axis, _)) in self.chain.iter().enumerate() {
                let a = links[*l].rotation * axis;
                let lever = a.cross(&(cur.translation.vector - links[*l].translation.vector));
                jac.fixed_view_mut::<3, 1>(0, c).copy_from(&lever);
                jac.fixed_view_mut::<3, 1>(3, c).copy_from(&a);
            }
            let jjt = jac * jac.transpose() + Matrix6::identity() * IK_DAMPING * IK_DAMPING;
            let Some(y) = jjt.cholesky().map(|ch| ch.solve(&e)) else {
                return Err("singular leg Jacobian".into());
            };
            let dq = jac.transpose() * y;
            for (c, (_, j, _, [lo, hi])) in self.chain.iter().enumerate() {
                pose.joints[*j] = (pose.joints[*j] + dq[c]).clamp(*lo, *hi);
            }
        }
        Err(format!(
            "no convergence: position error {:.2e} m, rotation error {:.2e} rad",
            err.0, err.1
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::g1;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn leg_reaches_a_flat_target_from_the_home_pose() {
        let m = g1();
        let ik = LegIk::new(&m, "left_ankle_roll_link").expect("G1 leg");
        let (z, joints) = m.keyframe("knees_bent").expect("keyframe");
        let mut pose = RobotPose {
            root_pos: Vector3::new(0.0, 0.0, z),
            root_quat: UnitQuaternion::identity(),
            joints,
        };
        let start = ik.end_pose(&pose);
        let target = Isometry3::from_parts(
            Translation3::from(start.translation.vector + Vector3::new(0.08, 0.02, 0.03)),
            UnitQuaternion::identity(),
        );
        let before = pose.joints.clone();
        let (ep, er) = ik.solve(&mut pose, &target).expect("reachable");
        assert!(ep < IK_TOLERANCE && er < IK_TOLERANCE);
        let got = ik.end_pose(&pose);
        assert!((got.translation.vector - target.translation.vector).norm() < 1e-6);
        // Only the left leg (joints 0..6) moved.
        assert!(pose.joints[6..] == before[6..]);
    }

    #[test]
    fn unreachable_targets_are_reported() {
        let m = g1();
        let ik = LegIk::new(&m, "right_ankle_roll_link").expect("G1 leg");
        let mut pose = RobotPose {
            root_pos: Vector3::new(0.0, 0.0, 0.8),
            root_quat: UnitQuaternion::identity(),
            joints: vec![0.0; 29],
        };
        let far = Isometry3::translation(0.0, -0.1, -1.0);
        assert!(ik.solve(&mut pose, &far).is_err());
        assert!(LegIk::new(&m, "torso_link").is_err());
    }
}
