//! The rapier implementation of [`PhysicsEngine`].
//!
//! Each robot is one reduced-coordinate multibody: a free base and one
//! revolute joint per link, built as a `GenericJoint` with both local frames
//! set (`frame1 = parent offset · R(x→axis)`, `frame2 = R(x→axis)`), so that
//! the joint's X axis is the hinge axis. Armature is added as rotor inertia
//! on the joint DoF; rapier's default 0.1 DoF damping is zeroed. Actuators
//! are rapier `ForceBased` joint motors: an implicit PD
//! `τ = kp (q* − q) − kd q̇`, clamped to the torque limit.
//!
//! Applied torques ([`PhysicsEngine::torques`]). Rapier keeps no motor
//! impulse of a multibody joint (its internal constraints have no
//! writeback), so the engine evaluates the motor row the solver built. With
//! one substep (`solver_iterations = 1`, the default) that row is, for the
//! joint velocity `v` in the solver, `v + rhs + cfm·λ = 0` with
//! `rhs = (q₀ − q*)·kp/(dt·kp + kd) − v_t`, `cfm = 1/(dt²·kp + dt·kd)` and
//! the accumulated impulse `λ` bounded by `±dt·τ_max`; `q₀` is the joint
//! angle at the start of the step and `v_t` the motor's target velocity (0,
//! or the velocity that brings a joint beyond a limit back to it, while its
//! limit row is armed). Solved, its impulse over `dt` is
//!
//! `τ = clamp(kp (q* − q₀) − (kd + dt·kp)(v₁ − v_t), ±τ_max)`,
//!
//! with `v₁` the joint velocity at the end of the step. The solver's
//! impulse equals it where PGS has converged on the row (a row is exactly
//! satisfied right after its own update; the rows and contacts solved after
//! it move `v₁` on). Measured against the solver's impulse on a floating
//! robot (`rapier_torque_tests.rs`, one step from rest, no contacts): within
//! 0.038 N·m of torques up to 9.1 N·m below the limits (0.4 %), 6e-4 N·m
//! with 25 motors saturated at up to 139 N·m. It is not the PD of
//! the post-step state, `kp (q* − q₁) − kd v₁`: rapier integrates positions
//! with the velocity of the biased pass and then runs a stabilisation pass
//! that changes the velocity again, so `q₁ ≠ q₀ + dt·v₁` and the post-step
//! PD misses `kp·dt` times that last change. With more substeps the same
//! formula over the whole step is an approximation (each substep solves its
//! own row from its own start angle).
//!
//! Settings that matter (see `shared/notes/rapier-g1.md`): one solver
//! iteration (substep) with several internal PGS iterations is the fastest
//! stable setting for the G1 at 5 ms. Colliders carry no mass (the link
//! inertials are given explicitly). Most of a step is rapier's dense
//! multibody mass matrix and one dense solve per constraint row, so the
//! engine hands rapier fewer rows: one compound collider per link (contact
//! clustering) and limit rows only for joints beyond a limit (see
//! [`RapierConfig`] and `bench/README.md`). Self-contacts follow MJCF semantics:
//! parent/child pairs and the model's listed pairs are excluded.

use super::engine::{
    Body, ContactFilter, ContactForce, PhysicsEngine, RobotState, WorldVariation, add_contact,
};
use crate::robot::{Kinematics, RobotModel, RobotPose, Shape};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// Rapier solver settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RapierConfig {
    /// Solver substeps per physics step (rapier `num_solver_iterations`). Default 1.
    pub solver_iterations: usize,
    /// PGS iterations inside each substep. Default 4.
    pub internal_pgs_iterations: usize,
    /// Contacts between links of the same robot (MJCF semantics). Default true.
    pub self_collisions: bool,
    /// One collider per link: a link's geoms (of equal friction) become one
    /// compound shape, so rapier's contact clustering merges their
    /// same-normal manifolds into one contact patch of at most 4 solver
    /// points (a G1 sole of 7 capsules on the floor: 4 points instead of
    /// 21). The geometry is unchanged; the solver sees fewer contact rows
    /// spanning the same support. `false` gives one collider per geom.
    /// Default true.
    pub merge_link_colliders: bool,
    /// Joint-limit constraint rows only for joints beyond their limits at
    /// the start of the step. Rapier builds a limit row for every limited
    /// joint each step, but a row for a joint within its limits has zero
    /// impulse bounds and changes nothing, while still costing a dense
    /// solve against the multibody mass matrix; leaving it out gives the
    /// same trajectory, bit for bit (tested). Applies with one substep
    /// (`solver_iterations = 1`); with more, limits are always on.
    /// Default true.
    pub lazy_joint_limits: bool,
}

impl Default for RapierConfig {
    fn default() -> Self {
        RapierConfig {
            solver_iterations: 1,
            internal_pgs_iterations: 4,
            self_collisions: true,
            merge_link_colliders: true,
            lazy_joint_limits: true,
        }
    }
}

/// Solver contact points of one step, see [`RapierEngine::solver_contact_points`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SolverPoints {
    /// Between a link and the ground.
    pub ground: usize,
    /// Between two links (of one robot or of both).
    pub links: usize,
}

struct RobotHandles {
    multibody: MultibodyIndex,
    /// Rigid body of each model link.
    bodies: Vec<RigidBodyHandle>,
    /// Multibody link id of each model link.
    mb_links: Vec<usize>,
    /// Packed DoF index of each actuated joint.
    dofs: Vec<usize>,
    /// Root centre of mass in the root frame (randomised offset included).
    root_com: Vector3<f64>,
}

/// Contact-pair filter for the model's excluded link pairs.
struct Excludes(HashSet<(u128, u128)>);

impl PhysicsHooks for Excludes {
    fn filter_contact_pair(&self, ctx: &PairFilterContext) -> Option<SolverFlags> {
        let a = ctx.colliders[ctx.collider1].user_data;
        let b = ctx.colliders[ctx.collider2].user_data;
        if self.0.contains(&(a.min(b), a.max(b))) {
            None
        } else {
            Some(SolverFlags::COMPUTE_RIGID_IMPULSES)
        }
    }
}

/// Collider user data: 0 for the ground, `(robot + 1) << 32 | link` for links.
fn tag(robot: usize, link: usize) -> u128 {
    (((robot + 1) as u128) << 32) | link as u128
}
fn untag(data: u128) -> Body {
    if data == 0 {
        Body::Ground
    } else {
        Body::Link {
            robot: (data >> 32) as usize - 1,
            link: (data & 0xffff_ffff) as usize,
        }
    }
}

fn v3(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}
fn quat(q: &UnitQuaternion<f64>) -> Rotation {
    Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32)
}
fn pose(iso: &Isometry3<f64>) -> Pose {
    Pose::from_parts(v3(&iso.translation.vector), quat(&iso.rotation))
}
fn na_v(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}
fn na_iso(p: &Pose) -> Isometry3<f64> {
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::from(na_v(p.translation)),
        UnitQuaternion::new_unchecked(Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

/// Rapier world with N copies of a robot.
pub struct RapierEngine {
    model: RobotModel,
    kin: Kinematics,
    config: RapierConfig,
    dt: f64,
    world: PhysicsWorld,
    hooks: Excludes,
    robots: Vec<RobotHandles>,
    targets: Vec<Vec<f64>>,
    kp: Vec<Vec<f64>>,
    kd: Vec<Vec<f64>>,
    torques: Vec<Vec<f64>>,
    /// Per robot and joint, at the start of the step: the angle and the
    /// motor's target velocity (see the module docs), rad and rad/s.
    step_start: Vec<Vec<(f64, f64)>>,
    filter: ContactFilter,
    contacts: Vec<ContactForce>,
}

impl RapierEngine {
    /// Builds a world holding one robot per state in `states`.
    pub fn new(
        model: &RobotModel,
        config: RapierConfig,
        dt: f64,
        states: &[RobotState],
        variation: &WorldVariation,
    ) -> Self {
        let n = model.num_joints();
        let mut engine = RapierEngine {
            kin: Kinematics::new(model),
            model: model.clone(),
            config,
            dt,
            world: PhysicsWorld::new(),
            hooks: Excludes(HashSet::new()),
            robots: Vec::new(),
            targets: vec![vec![0.0; n]; states.len()],
            kp: vec![vec![0.0; n]; states.len()],
            kd: vec![vec![0.0; n]; states.len()],
            torques: vec![vec![0.0; n]; states.len()],
            step_start: vec![vec![(0.0, 0.0); n]; states.len()],
            filter: ContactFilter::all(model.links.len()),
            contacts: Vec::new(),
        };
        engine.build(states, variation);
        engine
    }

    fn build(&mut self, states: &[RobotState], variation: &WorldVariation) {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        let ip = &mut world.integration_parameters;
        ip.dt = self.dt as f32;
        ip.num_solver_iterations = self.config.solver_iterations;
        ip.num_internal_pgs_iterations = self.config.internal_pgs_iterations;
        // Rapier's default, set here because `merge_link_colliders` relies
        // on it: same-normal manifolds of a pair become one patch.
        ip.contact_clustering = true;

        let ground = world
            .bodies
            .insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.5)));
        let ground_collider = ColliderBuilder::cuboid(50.0, 50.0, 0.5)
            .friction(variation.ground_friction as f32)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .user_data(0);
        world
            .colliders
            .insert_with_parent(ground_collider, ground, &mut world.bodies);

        let parents = self.model.parents();
        let excluded: Vec<(usize, usize)> = self
            .model
            .contact_excludes
            .iter()
            .filter_map(|[a, b]| Some((self.model.link_index(a)?, self.model.link_index(b)?)))
            .collect();
        let hooked: HashSet<usize> = excluded.iter().flat_map(|&(a, b)| [a, b]).collect();
        let mut exclude_tags = HashSet::new();
        self.robots.clear();
        for (r, state) in states.iter().enumerate() {
            let offsets = variation
                .com_offsets
                .get(r)
                .map(Vec::as_slice)
                .unwrap_or(&[]);
            let rp = RobotPose {
                root_pos: state.root_pos,
                root_quat: state.root_quat,
                joints: state.joint_pos.clone(),
            };
            let link_world = self.kin.forward(&rp);
            let mut bodies = Vec::with_capacity(self.model.links.len());
            for (i, link) in self.model.links.iter().enumerate() {
                let inr = &link.inertial;
                let com = com_of(&self.model, i, offsets);
                let mprops = MassProperties::with_principal_inertia_frame(
                    v3(&com),
                    inr.mass as f32,
                    Vector::new(
                        inr.diag_inertia[0] as f32,
                        inr.diag_inertia[1] as f32,
                        inr.diag_inertia[2] as f32,
                    ),
                    quat(&crate::robot::quat_wxyz(inr.quat)),
                );
                let rb = RigidBodyBuilder::dynamic()
                    .pose(pose(&link_world[i]))
                    .additional_mass_properties(mprops)
                    .can_sleep(false);
                let h = world.bodies.insert(rb);
                for (pose, shape, friction) in
                    link_shapes(&link.geoms, self.config.merge_link_colliders)
                {
                    let mut builder = ColliderBuilder::new(shape)
                        .position(pose)
                        .density(0.0)
                        .friction(friction as f32)
                        .user_data(tag(r, i));
                    if hooked.contains(&i) {
                        builder = builder.active_hooks(ActiveHooks::FILTER_CONTACT_PAIRS);
                    }
                    world
                        .colliders
                        .insert_with_parent(builder, h, &mut world.bodies);
                }
                bodies.push(h);
            }
            for (i, link) in self.model.links.iter().enumerate().skip(1) {
                let j = link
                    .joint
                    .as_ref()
                    .expect("validated: non-root links have joints");
                let axis = Vector3::from(j.axis).normalize();
                let to_axis = Rotation::from_rotation_arc(Vector::X, v3(&axis));
                let frame1 = pose(&link.parent_offset()) * Pose::from_rotation(to_axis);
                let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                    .local_frame1(frame1)
                    .local_frame2(Pose::from_rotation(to_axis))
                    .limits(JointAxis::AngX, [j.range[0] as f32, j.range[1] as f32])
                    .motor_model(JointAxis::AngX, MotorModel::ForceBased)
                    .set_motor(JointAxis::AngX, 0.0, 0.0, 0.0, 0.0)
                    .motor_max_force(JointAxis::AngX, j.torque_limit as f32)
                    .contacts_enabled(false)
                    .build();
                let parent = parents[i].expect("validated tree");
                world
                    .multibody_joints
                    .insert(bodies[parent], bodies[i], joint, true);
            }
            let id = *world
                .multibody_joints
                .rigid_body_link(bodies[0])
                .expect("root is in a multibody");
            let mb = world
                .multibody_joints
                .get_multibody_mut(id.multibody)
                .expect("multibody exists");
            mb.set_self_contacts_enabled(self.config.self_collisions);
            mb.forward_kinematics(&world.bodies, true);
            let mut mb_links = Vec::with_capacity(bodies.len());
            for h in &bodies {
                mb_links.push(
                    world
                        .multibody_joints
                        .rigid_body_link(*h)
                        .expect("link in multibody")
                        .id,
                );
            }
            let mb = world
                .multibody_joints
                .get_multibody_mut(id.multibody)
                .expect("multibody exists");
            let dofs: Vec<usize> = mb_links
                .iter()
                .skip(1)
                .map(|&l| mb.link(l).expect("link").assembly_id())
                .collect();
            mb.damping_mut().fill(0.0);
            for (k, j) in self.model.joints().enumerate() {
                mb.armature_mut()[dofs[k]] = j.armature as f32;
            }
            let mut disp = vec![0.0f32; mb.ndofs()];
            for (k, &d) in dofs.iter().enumerate() {
                disp[d] = state.joint_pos[k] as f32;
            }
            mb.apply_displacements(&disp);
            mb.forward_kinematics(&world.bodies, true);
            // Root DoFs are the root body's COM velocity and angular velocity.
            let root_com_local = com_of(&self.model, 0, offsets);
            let root_com = link_world[0] * nalgebra::Point3::from(root_com_local);
            let v_com = state.root_lin_vel
                + state
                    .root_ang_vel
                    .cross(&(root_com.coords - state.root_pos));
            let mut vel = mb.generalized_velocity_mut();
            for a in 0..3 {
                vel[a] = v_com[a] as f32;
                vel[3 + a] = state.root_ang_vel[a] as f32;
            }
            for (k, &d) in dofs.iter().enumerate() {
                vel[d] = state.joint_vel[k] as f32;
            }
            mb.update_rigid_bodies(&mut world.bodies, true);
            for &(a, b) in &excluded {
                let (ta, tb) = (tag(r, a), tag(r, b));
                exclude_tags.insert((ta.min(tb), ta.max(tb)));
            }
            self.robots.push(RobotHandles {
                multibody: id.multibody,
                bodies,
                mb_links,
                dofs,
                root_com: root_com_local,
            });
        }
        self.world = world;
        self.hooks = Excludes(exclude_tags);
        self.contacts.clear();
        for t in &mut self.torques {
            t.fill(0.0);
        }
        for r in 0..states.len() {
            self.apply_pd(r);
        }
    }

    /// Contact points the solver saw in the last step (after clustering),
    /// with the ground and between links; each is one normal and two
    /// friction rows.
    pub fn solver_contact_points(&self) -> SolverPoints {
        let mut points = SolverPoints::default();
        for pair in self.world.narrow_phase.contact_pairs() {
            let n: usize = pair
                .solver_manifolds()
                .iter()
                .map(|m| m.data.solver_contacts.len())
                .sum();
            let ground = [pair.collider1, pair.collider2]
                .iter()
                .any(|c| self.world.colliders[*c].user_data == 0);
            if ground {
                points.ground += n;
            } else {
                points.links += n;
            }
        }
        points
    }

    /// Writes robot `robot`'s stored PD targets and gains into its motors.
    fn apply_pd(&mut self, robot: usize) {
        let h = &self.robots[robot];
        let mb = multibody_mut(&mut self.world.multibody_joints, h);
        for ((k, &l), j) in h
            .mb_links
            .iter()
            .skip(1)
            .enumerate()
            .zip(self.model.joints())
        {
            let link = mb.link_mut(l).expect("link");
            let (t, kp, kd) = (self.targets[robot][k], self.kp[robot][k], self.kd[robot][k]);
            // Rapier turns a motor with zero stiffness and damping into a
            // rigid velocity lock (its constraint softness is 1/(dt²kp + dt·kd),
            // taken as 0 when that is infinite); zero gains must mean zero
            // torque, so such a motor gets no force budget.
            let max_torque = if kp == 0.0 && kd == 0.0 {
                0.0
            } else {
                j.torque_limit
            };
            let data = &mut link.joint.data;
            data.set_motor(JointAxis::AngX, t as f32, 0.0, kp as f32, kd as f32);
            data.set_motor_max_force(JointAxis::AngX, max_torque as f32);
        }
    }

    /// With `lazy_joint_limits`, arms each joint's limit row only while the
    /// joint is beyond a limit: rapier's limit row for a joint within its
    /// limits has impulse bounds [0, 0] (it acts only past a limit, with no
    /// speculative margin), so dropping it leaves the step unchanged.
    fn arm_limits(&mut self) {
        if !self.config.lazy_joint_limits || self.config.solver_iterations != 1 {
            return;
        }
        for h in &self.robots {
            let mb = multibody_mut(&mut self.world.multibody_joints, h);
            for &l in h.mb_links.iter().skip(1) {
                let joint = &mut mb.link_mut(l).expect("link").joint;
                let q = joint.coords()[3];
                let limits = joint.data.limits[JointAxis::AngX as usize];
                let beyond = q < limits.min || q > limits.max;
                joint.data.limit_axes.set(JointAxesMask::ANG_X, beyond);
            }
        }
    }

    /// Records each joint's angle and motor target velocity as the solver
    /// will see them (after [`Self::arm_limits`], before the step).
    fn record_step_start(&mut self) {
        let dt = self.dt;
        for (h, start) in self.robots.iter().zip(&mut self.step_start) {
            let mb = multibody(&self.world.multibody_joints, h);
            for (&l, out) in h.mb_links.iter().skip(1).zip(start.iter_mut()) {
                let joint = mb.link(l).expect("link").joint();
                let q = joint.coords()[3] as f64;
                let data = &joint.data;
                let motor = &data.motors[JointAxis::AngX as usize];
                let mut v_target = motor.target_vel as f64;
                if data.limit_axes.contains(JointAxesMask::ANG_X) {
                    let limits = data.limits[JointAxis::AngX as usize];
                    v_target =
                        v_target.clamp((limits.min as f64 - q) / dt, (limits.max as f64 - q) / dt);
                }
                *out = (q, v_target);
            }
        }
    }

    /// The torque of each motor's solved row (module docs): the implicit PD
    /// at the step's start angle and end velocity, clamped to the motor's
    /// torque budget (0 for a motor with zero gains, see [`Self::apply_pd`]).
    fn update_torques(&mut self) {
        let dt = self.dt;
        for r in 0..self.robots.len() {
            let h = &self.robots[r];
            let mb = multibody(&self.world.multibody_joints, h);
            let vel = mb.generalized_velocity();
            let out = &mut self.torques[r];
            for (k, &l) in h.mb_links.iter().skip(1).enumerate() {
                // The motor's own (f32) parameters: those the row was built from.
                let motor =
                    &mb.link(l).expect("link").joint().data.motors[JointAxis::AngX as usize];
                let (target, kp, kd) = (
                    motor.target_pos as f64,
                    motor.stiffness as f64,
                    motor.damping as f64,
                );
                let max = motor.max_force as f64;
                let (q0, v_target) = self.step_start[r][k];
                let v1 = vel[h.dofs[k]] as f64;
                let tau = kp * (target - q0) - (kd + dt * kp) * (v1 - v_target);
                out[k] = tau.clamp(-max, max);
            }
        }
    }

    fn update_contacts(&mut self) {
        self.contacts.clear();
        let inv_dt = 1.0 / self.dt;
        for pair in self.world.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            let a = untag(self.world.colliders[pair.collider1].user_data);
            let b = untag(self.world.colliders[pair.collider2].user_data);
            if !self.filter.wants(a, b) {
                continue;
            }
            let force = solver_normal_impulse(pair) as f64 * inv_dt;
            add_contact(&mut self.contacts, a, b, force);
        }
    }
}

/// The pair's normal impulse summed (as scalars, N·s) over the contact
/// points the solver used: with [`ContactForce`]'s `/ dt`, the summed
/// normal force. Not `ContactPair::total_impulse`: with contact clustering
/// that sums every point of a cluster, and points the solver did not select
/// keep the warm-start impulses carried over from the previous step (a
/// merged G1 sole then reports ~5x its weight). Nor the length of the
/// summed normal-impulse vectors, which shrinks where manifolds of one pair
/// have different normals (a fist against the edge of a torso capsule).
fn solver_normal_impulse(pair: &ContactPair) -> Real {
    pair.solver_manifolds()
        .iter()
        .flat_map(|m| {
            m.data
                .solver_contacts
                .iter()
                .map(|c| m.points[c.contact_indices()[0] as usize].data.impulse)
        })
        .sum()
}

fn multibody<'a>(set: &'a MultibodyJointSet, h: &RobotHandles) -> &'a Multibody {
    set.get_multibody(h.multibody)
        .expect("every robot's multibody is in the set")
}

fn multibody_mut<'a>(set: &'a mut MultibodyJointSet, h: &RobotHandles) -> &'a mut Multibody {
    set.get_multibody_mut(h.multibody)
        .expect("every robot's multibody is in the set")
}

/// A link's collision shapes, each with its pose in the link frame and its
/// friction: one shape per geom, or with `merge` one compound per friction
/// value (a lone geom stays a plain shape).
fn link_shapes(geoms: &[crate::robot::Geom], merge: bool) -> Vec<(Pose, SharedShape, f64)> {
    let part = |g: &crate::robot::Geom| match g.shape {
        Shape::Sphere { center, radius } => (
            Pose::from_translation(v3(&Vector3::from(center))),
            SharedShape::ball(radius as f32),
        ),
        Shape::Capsule { from, to, radius } => (
            Pose::IDENTITY,
            SharedShape::capsule(
                v3(&Vector3::from(from)),
                v3(&Vector3::from(to)),
                radius as f32,
            ),
        ),
    };
    let mut groups: Vec<(f64, Vec<(Pose, SharedShape)>)> = Vec::new();
    for g in geoms {
        match groups.iter_mut().find(|(f, _)| merge && *f == g.friction) {
            Some((_, parts)) => parts.push(part(g)),
            None => groups.push((g.friction, vec![part(g)])),
        }
    }
    groups
        .into_iter()
        .map(|(friction, mut parts)| {
            if parts.len() == 1 {
                let (pose, shape) = parts.pop().expect("one part");
                (pose, shape, friction)
            } else {
                (Pose::IDENTITY, SharedShape::compound(parts), friction)
            }
        })
        .collect()
}

fn com_of(model: &RobotModel, link: usize, offsets: &[(usize, Vector3<f64>)]) -> Vector3<f64> {
    let mut com = Vector3::from(model.links[link].inertial.com);
    for (l, off) in offsets {
        if *l == link {
            com += off;
        }
    }
    com
}

impl PhysicsEngine for RapierEngine {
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
        self.build(states, variation);
    }

    fn set_pd(&mut self, robot: usize, targets: &[f64], kp: &[f64], kd: &[f64]) {
        self.targets[robot].copy_from_slice(targets);
        self.kp[robot].copy_from_slice(kp);
        self.kd[robot].copy_from_slice(kd);
        self.apply_pd(robot);
    }

    fn step(&mut self) {
        self.arm_limits();
        self.record_step_start();
        self.world.step_with_events(&self.hooks, &());
        self.update_torques();
        self.update_contacts();
    }

    fn state(&self, robot: usize, out: &mut RobotState) {
        let h = &self.robots[robot];
        let mb = multibody(&self.world.multibody_joints, h);
        let root = &self.world.bodies[h.bodies[0]];
        let iso = na_iso(root.position());
        // The root DoFs are the root body's COM velocity and angular
        // velocity. They and the COM are taken from the multibody and the
        // model: rapier computes body velocities and mass properties only
        // inside a step, so right after a reset the body's own are zero.
        let vel = mb.generalized_velocity();
        let v_com = Vector3::new(vel[0] as f64, vel[1] as f64, vel[2] as f64);
        let w = Vector3::new(vel[3] as f64, vel[4] as f64, vel[5] as f64);
        let com = (iso * nalgebra::Point3::from(h.root_com)).coords;
        out.root_pos = iso.translation.vector;
        out.root_quat = iso.rotation;
        out.root_ang_vel = w;
        out.root_lin_vel = v_com + w.cross(&(out.root_pos - com));
        out.joint_pos.clear();
        out.joint_vel.clear();
        for (k, &l) in h.mb_links.iter().skip(1).enumerate() {
            out.joint_pos
                .push(mb.link(l).expect("link").joint().coords()[3] as f64);
            out.joint_vel.push(vel[h.dofs[k]] as f64);
        }
    }

    fn link_poses(&self, robot: usize, out: &mut Vec<Isometry3<f64>>) {
        out.clear();
        for h in &self.robots[robot].bodies {
            out.push(na_iso(self.world.bodies[*h].position()));
        }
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
        let h = &self.robots[robot];
        let mb = multibody_mut(&mut self.world.multibody_joints, h);
        let mut vel = mb.generalized_velocity_mut();
        for a in 0..3 {
            vel[a] += delta_v[a] as f32;
        }
    }
}

#[cfg(test)]
#[path = "rapier_torque_tests.rs"]
mod torque_tests;
