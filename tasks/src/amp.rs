//! AMP features: what the discriminator `C(o_t, o_t+1)` of Stage IIIa
//! sees of one robot state, from the arena (the policy's transitions) or
//! from a motion clip replayed kinematically (the reference transitions).
//!
//! One state, in the root frame where it has a direction ([`AmpLinks::state_dim`]):
//!
//! | values | what |
//! |---|---|
//! | `J` | joint angles − default pose, rad |
//! | `J` | joint velocities, rad/s |
//! | 3 | root angular velocity, root frame, rad/s |
//! | 1 | root height, m |
//! | 3 | projected gravity (the root's tilt) |
//! | 3 per link | fists and feet positions relative to the root, root frame, m |
//!
//! A transition is two consecutive control-step states back to back.

use nalgebra::{Isometry3, Vector3};
use striker_sim::motion::{MotionClip, MotionLibrary};
use striker_sim::physics::RobotState;
use striker_sim::robot::{Kinematics, RobotModel};

/// The end-effector links the features place (fists, then feet).
#[derive(Clone, Debug, PartialEq)]
pub struct AmpLinks {
    pub links: Vec<usize>,
    joints: usize,
}

impl AmpLinks {
    /// The arena's fists and feet ([`striker_sim::arena::BoutConfig`]'s
    /// `fist_links` and `foot_links`).
    pub fn new(model: &RobotModel, names: &[String]) -> Result<Self, String> {
        let links = names
            .iter()
            .map(|n| {
                model
                    .link_index(n)
                    .ok_or_else(|| format!("AMP features: no link `{n}`"))
            })
            .collect::<Result<_, _>>()?;
        Ok(AmpLinks {
            links,
            joints: model.num_joints(),
        })
    }

    /// The G1's wrists and ankles of the default bout config.
    pub fn default_for(model: &RobotModel) -> Result<Self, String> {
        let b = striker_sim::arena::BoutConfig::default();
        let names: Vec<String> = b.fist_links.iter().chain(&b.foot_links).cloned().collect();
        Self::new(model, &names)
    }

    /// Values per state.
    pub fn state_dim(&self) -> usize {
        2 * self.joints + 7 + 3 * self.links.len()
    }

    /// Appends one state's features.
    pub fn write(
        &self,
        s: &RobotState,
        links: &[Isometry3<f64>],
        default_q: &[f64],
        out: &mut Vec<f32>,
    ) {
        let inv = s.root_quat.inverse();
        out.extend(
            s.joint_pos
                .iter()
                .zip(default_q)
                .map(|(q, d)| (q - d) as f32),
        );
        out.extend(s.joint_vel.iter().map(|v| *v as f32));
        let put = |out: &mut Vec<f32>, v: Vector3<f64>| out.extend(v.iter().map(|x| *x as f32));
        put(out, inv * s.root_ang_vel);
        out.push(s.root_pos.z as f32);
        put(out, inv * Vector3::new(0.0, 0.0, -1.0));
        for &l in &self.links {
            put(out, inv * (links[l].translation.vector - s.root_pos));
        }
    }

    /// Every transition of `clip` replayed kinematically, row-major
    /// `[frames − 1, 2 · state_dim]` appended to `out`.
    pub fn clip_transitions(
        &self,
        fk: &Kinematics,
        clip: &MotionClip,
        default_q: &[f64],
        out: &mut Vec<f32>,
    ) {
        let mut states: Vec<f32> = Vec::with_capacity(clip.frames.len() * self.state_dim());
        let mut links = Vec::new();
        for (i, f) in clip.frames.iter().enumerate() {
            fk.forward_into(&clip.pose(i), &mut links);
            let s = RobotState {
                root_pos: f.root_pos,
                root_quat: f.root_quat,
                root_lin_vel: f.root_lin_vel,
                root_ang_vel: f.root_ang_vel,
                joint_pos: f.joints.clone(),
                joint_vel: f.joint_vel.clone(),
            };
            self.write(&s, &links, default_q, &mut states);
        }
        let d = self.state_dim();
        for i in 0..clip.frames.len().saturating_sub(1) {
            out.extend_from_slice(&states[i * d..(i + 2) * d]);
        }
    }

    /// [`clip_transitions`](Self::clip_transitions) of every clip of `lib`.
    pub fn library_transitions(&self, model: &RobotModel, lib: &MotionLibrary) -> Vec<f32> {
        let fk = Kinematics::new(model);
        let default_q = model
            .keyframe("home")
            .map(|(_, q)| q)
            .unwrap_or_else(|| vec![0.0; model.num_joints()]);
        let mut out = Vec::new();
        for clip in &lib.clips {
            self.clip_transitions(&fk, clip, &default_q, &mut out);
        }
        out
    }
}
