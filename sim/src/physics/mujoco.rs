//! The MuJoCo implementation of [`PhysicsEngine`] (cargo feature `mujoco`).
//!
//! The scene is the MJCF that [`arena_mjcf`] writes from the project's own
//! robot model, compiled by MuJoCo 3.17 through `mujoco-rs`. Conventions
//! that differ from the engine interface and are converted here:
//! - a free joint's `qpos` is `[x y z qw qx qy qz]` of the root body frame;
//!   its `qvel` is the world-frame linear velocity of that origin followed
//!   by the angular velocity **in the body frame**;
//! - body ids follow the depth-first order of the XML ([`MjcfScene::body_ids`]);
//! - actuator gains are model parameters: [`PhysicsEngine::set_pd`] writes
//!   `gainprm[0] = kp`, `biasprm = [0, −kp, −kd]` and `ctrl = q*`;
//! - `mj_step` integrates after computing body poses, so MuJoCo's `xpos`
//!   lags `qpos` by a step: link poses come from the model's forward
//!   kinematics on the current state instead (computed only when read);
//! - torques are MuJoCo's `actuator_force` (clamped to the torque limit by
//!   `forcerange`), computed from the state at the start of the step;
//! - contact force per body pair = Σ of the normal component of
//!   `mj_contactForce` over the pair's contacts (the solver's normal force,
//!   recovered from the pyramid edges for pyramidal cones; friction is left
//!   out, as on rapier, whose force is the solver's normal impulse / dt);
//! - only the contacts the [`ContactFilter`] selects are read back: each
//!   contact's geoms are mapped to their robot links through a table built
//!   at compile time, and `mj_contactForce` runs only for selected pairs
//!   (the arena selects the pairs its rules use: fists against the
//!   opponent's targets, non-foot links against the ground).
//!
//! Domain-randomised ground friction and COM offsets are written into the
//! compiled model at each reset, from the values it was compiled with.

use super::engine::{
    Body, ContactFilter, ContactForce, PhysicsEngine, RobotState, WorldVariation, add_contact,
};
use super::mjcf_scene::{MujocoConfig, arena_mjcf};
use crate::robot::{Kinematics, RobotModel, RobotPose};
use mujoco_rs::prelude::*;
use nalgebra::{Isometry3, Quaternion, UnitQuaternion, Vector3};

/// Errors from building the MuJoCo scene.
#[derive(Debug, thiserror::Error)]
pub enum MujocoError {
    #[error("MuJoCo rejected the generated arena MJCF: {0}")]
    Compile(String),
    #[error("`{0}` = {1}: {2}")]
    Config(&'static str, String, &'static str),
}

/// Addresses of one robot in the compiled model.
struct RobotAddr {
    /// Body id of each link (model order).
    bodies: Vec<usize>,
    /// `qpos` address of the free joint, then of each hinge.
    root_q: usize,
    joint_q: Vec<usize>,
    /// `qvel` address of the free joint, then of each hinge.
    root_v: usize,
    joint_v: Vec<usize>,
    /// First actuator id (hinges are consecutive).
    actuator0: usize,
}

/// A MuJoCo world with N copies of a robot.
pub struct MujocoEngine {
    data: MjData<Box<MjModel>>,
    model: RobotModel,
    kin: Kinematics,
    dt: f64,
    robots: Vec<RobotAddr>,
    /// What each geom id belongs to: the ground (world) or a robot's link.
    geom_owner: Vec<Body>,
    filter: ContactFilter,
    ground_geom: usize,
    base_ipos: Vec<[f64; 3]>,
    torques: Vec<Vec<f64>>,
    contacts: Vec<ContactForce>,
}

impl MujocoEngine {
    /// Compiles the arena scene for one robot per state and resets to them.
    pub fn new(
        model: &RobotModel,
        config: &MujocoConfig,
        dt: f64,
        states: &[RobotState],
        variation: &WorldVariation,
    ) -> Result<Self, MujocoError> {
        config
            .validate()
            .map_err(|(k, v, why)| MujocoError::Config(k, v, why))?;
        let n = model.num_joints();
        let zero = vec![0.0; n];
        let scene = arena_mjcf(
            model,
            config,
            dt,
            variation.ground_friction,
            states,
            &zero,
            &zero,
        );
        let mj = MjModel::from_xml_string(&scene.xml)
            .map_err(|e| MujocoError::Compile(e.to_string()))?;
        let jnt_qposadr = mj.ffi().jnt_qposadr;
        let jnt_dofadr = mj.ffi().jnt_dofadr;
        let body_jntadr = mj.ffi().body_jntadr;
        let link_joint = model.link_joint_indices();
        let mut robots = Vec::with_capacity(states.len());
        let mut body_owner = vec![None; mj.ffi().nbody as usize];
        // SAFETY: the address tables have `nbody` / `njnt` entries and the
        // ids come from the scene writer, which emitted those bodies.
        let (q_of, v_of) = unsafe {
            (
                |b: usize| *jnt_qposadr.add(*body_jntadr.add(b) as usize) as usize,
                |b: usize| *jnt_dofadr.add(*body_jntadr.add(b) as usize) as usize,
            )
        };
        for (r, ids) in scene.body_ids.iter().enumerate() {
            let mut joint_q = vec![0; n];
            let mut joint_v = vec![0; n];
            for (link, &b) in ids.iter().enumerate() {
                body_owner[b] = Some((r, link));
                if let Some(k) = link_joint[link] {
                    joint_q[k] = q_of(b);
                    joint_v[k] = v_of(b);
                }
            }
            robots.push(RobotAddr {
                root_q: q_of(ids[0]),
                root_v: v_of(ids[0]),
                bodies: ids.clone(),
                joint_q,
                joint_v,
                actuator0: r * n,
            });
        }
        let geom_body = mj.ffi().geom_bodyid;
        // SAFETY: `geom_bodyid` has `ngeom` entries, each a valid body id.
        let geom_owner = (0..mj.ffi().ngeom as usize)
            .map(
                |g| match body_owner[unsafe { *geom_body.add(g) } as usize] {
                    None => Body::Ground,
                    Some((robot, link)) => Body::Link { robot, link },
                },
            )
            .collect();
        let base_ipos = mj.body_ipos().to_vec();
        let ground_geom = mj
            .name_to_id(MjtObjBase::mjOBJ_GEOM, "ground")
            .ok_or_else(|| MujocoError::Compile("no `ground` geom".into()))?;
        let mut engine = MujocoEngine {
            data: MjData::new(Box::new(mj)),
            model: model.clone(),
            kin: Kinematics::new(model),
            dt,
            robots,
            geom_owner,
            filter: ContactFilter::all(model.links.len()),
            ground_geom,
            base_ipos,
            torques: vec![vec![0.0; n]; states.len()],
            contacts: Vec::new(),
        };
        engine.reset(states, variation);
        Ok(engine)
    }

    fn update_contacts(&mut self) {
        self.contacts.clear();
        for (i, c) in self.data.contact().iter().enumerate() {
            if c.exclude != 0 {
                continue;
            }
            let (a, b) = (
                self.geom_owner[c.geom[0] as usize],
                self.geom_owner[c.geom[1] as usize],
            );
            if !self.filter.wants(a, b) {
                continue;
            }
            // The contact frame's first axis is the normal.
            let normal = self.data.contact_force(i)[0];
            add_contact(&mut self.contacts, a, b, normal);
        }
    }

    fn update_torques(&mut self) {
        let f = self.data.actuator_force();
        for (r, h) in self.robots.iter().enumerate() {
            let n = self.torques[r].len();
            self.torques[r].copy_from_slice(&f[h.actuator0..h.actuator0 + n]);
        }
    }
}

impl PhysicsEngine for MujocoEngine {
    fn dt(&self) -> f64 {
        self.dt
    }

    fn num_robots(&self) -> usize {
        self.robots.len()
    }

    fn reset(&mut self, states: &[RobotState], variation: &WorldVariation) {
        assert_eq!(
            states.len(),
            self.robots.len(),
            "reset with a different robot count"
        );
        {
            // SAFETY: only parameter values change; sizes and ids stay.
            let m = unsafe { self.data.model_mut() };
            m.geom_friction_mut()[self.ground_geom][0] = variation.ground_friction;
            let ipos = m.body_ipos_mut();
            ipos.copy_from_slice(&self.base_ipos);
            for (r, offsets) in variation.com_offsets.iter().enumerate() {
                for &(link, off) in offsets {
                    let b = self.robots[r].bodies[link];
                    for a in 0..3 {
                        ipos[b][a] += off[a];
                    }
                }
            }
        }
        // `mj_resetData` zeroes the controls; the PD targets hold across resets.
        let ctrl = self.data.ctrl().to_vec();
        self.data.reset();
        self.data.ctrl_mut().copy_from_slice(&ctrl);
        for (r, s) in states.iter().enumerate() {
            let h = &self.robots[r];
            let q = &s.root_quat;
            let qpos = self.data.qpos_mut();
            qpos[h.root_q..h.root_q + 3].copy_from_slice(s.root_pos.as_slice());
            qpos[h.root_q + 3..h.root_q + 7].copy_from_slice(&[q.w, q.i, q.j, q.k]);
            for (k, &a) in h.joint_q.iter().enumerate() {
                qpos[a] = s.joint_pos[k];
            }
            let w_local = q.inverse_transform_vector(&s.root_ang_vel);
            let qvel = self.data.qvel_mut();
            qvel[h.root_v..h.root_v + 3].copy_from_slice(s.root_lin_vel.as_slice());
            qvel[h.root_v + 3..h.root_v + 6].copy_from_slice(w_local.as_slice());
            for (k, &a) in h.joint_v.iter().enumerate() {
                qvel[a] = s.joint_vel[k];
            }
        }
        self.data.forward();
        self.contacts.clear();
        for t in &mut self.torques {
            t.fill(0.0);
        }
    }

    fn set_pd(&mut self, robot: usize, targets: &[f64], kp: &[f64], kd: &[f64]) {
        let a0 = self.robots[robot].actuator0;
        {
            // SAFETY: position actuators (gaintype fixed, biastype affine);
            // only their parameter values change.
            let m = unsafe { self.data.model_mut() };
            let gain = unsafe { m.actuator_gainprm_mut() };
            for (k, &p) in kp.iter().enumerate() {
                gain[a0 + k][0] = p;
            }
            let bias = m.actuator_biasprm_mut();
            for (k, (&p, &d)) in kp.iter().zip(kd).enumerate() {
                bias[a0 + k][1] = -p;
                bias[a0 + k][2] = -d;
            }
        }
        self.data.ctrl_mut()[a0..a0 + targets.len()].copy_from_slice(targets);
    }

    fn step(&mut self) {
        self.data.step();
        self.update_torques();
        self.update_contacts();
    }

    fn state(&self, robot: usize, out: &mut RobotState) {
        let h = &self.robots[robot];
        let qpos = self.data.qpos();
        let qvel = self.data.qvel();
        (out.root_pos, out.root_quat) = root_pose(qpos, h.root_q);
        let v = &qvel[h.root_v..h.root_v + 6];
        out.root_lin_vel = Vector3::new(v[0], v[1], v[2]);
        out.root_ang_vel = out.root_quat * Vector3::new(v[3], v[4], v[5]);
        out.joint_pos.clear();
        out.joint_pos.extend(h.joint_q.iter().map(|&a| qpos[a]));
        out.joint_vel.clear();
        out.joint_vel.extend(h.joint_v.iter().map(|&a| qvel[a]));
    }

    fn link_poses(&self, robot: usize, out: &mut Vec<Isometry3<f64>>) {
        let h = &self.robots[robot];
        let qpos = self.data.qpos();
        let (root_pos, root_quat) = root_pose(qpos, h.root_q);
        let pose = RobotPose {
            root_pos,
            root_quat,
            joints: h.joint_q.iter().map(|&a| qpos[a]).collect(),
        };
        self.kin.forward_into(&pose, out);
    }

    fn torques(&self, robot: usize) -> &[f64] {
        &self.torques[robot]
    }

    fn contacts(&self) -> &[ContactForce] {
        &self.contacts
    }

    fn set_contact_filter(&mut self, filter: &ContactFilter) {
        self.filter.clone_from(filter);
    }

    fn push(&mut self, robot: usize, delta_v: Vector3<f64>) {
        let a = self.robots[robot].root_v;
        let qvel = self.data.qvel_mut();
        for k in 0..3 {
            qvel[a + k] += delta_v[k];
        }
    }
}

/// A free joint's `qpos` at `adr`: `[x y z qw qx qy qz]`.
fn root_pose(qpos: &[f64], adr: usize) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let r = &qpos[adr..adr + 7];
    (
        Vector3::new(r[0], r[1], r[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(r[3], r[4], r[5], r[6])),
    )
}

impl std::fmt::Debug for MujocoEngine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MujocoEngine")
            .field("robot", &self.model.name)
            .field("robots", &self.robots.len())
            .field("dt", &self.dt)
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reported torques are the generalised forces MuJoCo's actuators
    /// put on each robot's hinge DoFs (`qfrc_actuator`), clamped ones too.
    #[test]
    fn torques_are_the_forces_the_actuators_applied() {
        let model = crate::robot::g1();
        let (z, q) = model.keyframe("home").expect("home keyframe");
        let states: Vec<RobotState> = [-0.6, 0.6]
            .iter()
            .map(|&x| {
                RobotState::at_rest(
                    Vector3::new(x, 0.0, z),
                    UnitQuaternion::identity(),
                    q.clone(),
                )
            })
            .collect();
        let variation = WorldVariation {
            ground_friction: 0.6,
            com_offsets: vec![],
        };
        let mut e = MujocoEngine::new(&model, &MujocoConfig::default(), 0.005, &states, &variation)
            .expect("scene compiles");
        let g = crate::arena::Gains::from_armature(&model, 10.0, 2.0, 3.0);
        let far: Vec<f64> = q
            .iter()
            .enumerate()
            .map(|(k, v)| v + if k % 2 == 0 { 0.6 } else { -0.6 })
            .collect();
        e.set_pd(0, &far, &g.kp, &g.kd);
        e.set_pd(1, &q, &g.kp, &g.kd);
        let mut saturated = 0;
        for _ in 0..20 {
            e.step();
            let qfrc = e.data.qfrc_actuator();
            for r in 0..2 {
                for (k, j) in model.joints().enumerate() {
                    let applied = qfrc[e.robots[r].joint_v[k]];
                    let t = e.torques(r)[k];
                    assert!(
                        (t - applied).abs() < 1e-9,
                        "robot {r} {}: {t} vs {applied}",
                        j.name
                    );
                    assert!(t.abs() <= j.torque_limit + 1e-9);
                    saturated += (t.abs() > j.torque_limit - 1e-9) as usize;
                }
            }
        }
        assert!(saturated > 0, "some actuators hit their limit");
    }

    /// Regression: the reported pair force was Σ ‖(normal, tangent₁,
    /// tangent₂)‖; it is the normal force, here checked against an
    /// independent decode of the pyramidal cone (the normal force of a
    /// contact is the sum of its pyramid-edge forces in `efc_force`), on a
    /// lying robot shoved sideways so that friction is large.
    #[test]
    fn contact_forces_are_the_normal_force_of_the_solver() {
        let model = crate::robot::g1();
        let (z, q) = model.keyframe("home").expect("home keyframe");
        let s = RobotState::at_rest(Vector3::new(0.0, 0.0, z), UnitQuaternion::identity(), q);
        let variation = WorldVariation {
            ground_friction: 0.6,
            com_offsets: vec![],
        };
        let mut e = MujocoEngine::new(
            &model,
            &MujocoConfig::default(),
            0.005,
            std::slice::from_ref(&s),
            &variation,
        )
        .expect("scene compiles");
        let zero = vec![0.0; s.joint_pos.len()];
        e.set_pd(0, &s.joint_pos, &zero, &zero);
        for _ in 0..600 {
            e.step();
        }
        e.push(0, Vector3::new(2.0, 0.0, 0.0));
        let (mut normal_total, mut full_total) = (0.0, 0.0);
        for _ in 0..30 {
            e.step();
            let reported: f64 = e
                .contacts()
                .iter()
                .filter(|c| c.a == Body::Ground)
                .map(|c| c.force)
                .sum();
            // SAFETY: read after a step, which filled `efc_force`.
            let efc = unsafe { e.data.efc_force() };
            let (mut normal, mut full) = (0.0, 0.0);
            for (i, c) in e.data.contact().iter().enumerate() {
                let owners = (
                    e.geom_owner[c.geom[0] as usize],
                    e.geom_owner[c.geom[1] as usize],
                );
                let on_ground = matches!(
                    owners,
                    (Body::Ground, Body::Link { .. }) | (Body::Link { .. }, Body::Ground)
                );
                if c.exclude != 0 || !on_ground {
                    continue;
                }
                assert_eq!(c.dim, 3, "condim 3: a pyramid of 4 edges");
                let adr = c.efc_address as usize;
                normal += efc[adr..adr + 4].iter().sum::<f64>();
                let f = e.data.contact_force(i);
                full += Vector3::new(f[0], f[1], f[2]).norm();
            }
            assert!(
                (reported - normal).abs() <= 1e-9 * normal.max(1.0),
                "reported {reported} N, normal {normal} N"
            );
            normal_total += normal;
            full_total += full;
        }
        assert!(
            full_total > 1.05 * normal_total,
            "friction is large here, so |normal + friction| ({full_total}) would differ from \
             the normal force ({normal_total})"
        );
    }
}
