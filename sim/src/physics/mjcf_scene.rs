//! MJCF for a whole arena, written from the project's own robot model.
//!
//! The MuJoCo backend compiles this XML; `striker sim mjcf` writes it so
//! that other tools (the Python MuJoCo benchmark peer among them) step the
//! very same model. One copy of the robot per initial state, named
//! `r{robot}/{link}`; every link becomes a body with its inertial, its hinge
//! (axis, range, armature, no damping or friction loss) and its sphere and
//! capsule geoms; the model's contact exclusions become `<exclude>` pairs
//! (parent/child pairs are filtered by MuJoCo itself, as in rapier); every
//! hinge gets a `position` actuator, an implicit PD
//! `τ = kp (q* − q) − kv q̇` clamped to the torque limit, whose gains the
//! engine rewrites at run time. The ground is a plane at z = 0 whose
//! friction wins over the robots' (`priority`), like rapier's `Min` rule
//! for soles of friction ≥ the ground's. All geoms use `condim` from the
//! config (3 = Coulomb friction only, as rapier).
//!
//! Bodies are written depth first, so MuJoCo's body ids follow that order,
//! not the model's link order: [`MjcfScene::body_ids`] gives the map.

use super::engine::RobotState;
use crate::robot::{RobotModel, Shape};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// MuJoCo solver settings (the backend's `arena.mujoco` config).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MujocoConfig {
    /// Constraint solver: "Newton", "CG" or "PGS". Default "Newton" (MuJoCo's).
    pub solver: String,
    /// Solver iterations. Default 100 (MuJoCo's; Newton usually exits after a few).
    pub iterations: u32,
    /// Line-search iterations. Default 50 (MuJoCo's).
    pub ls_iterations: u32,
    /// Solver tolerance for the early exit. Default 1e-8 (MuJoCo's).
    pub tolerance: f64,
    /// Integrator: "implicitfast", "implicit", "Euler" or "RK4". Default
    /// "implicitfast" (the actuators' damping is integrated implicitly).
    pub integrator: String,
    /// Contact dimensionality of every geom: 1 (frictionless), 3 (sliding
    /// friction, as rapier), 4 or 6 (torsional, rolling). Default 3.
    pub condim: u32,
}

impl Default for MujocoConfig {
    fn default() -> Self {
        MujocoConfig {
            solver: "Newton".into(),
            iterations: 100,
            ls_iterations: 50,
            tolerance: 1e-8,
            integrator: "implicitfast".into(),
            condim: 3,
        }
    }
}

impl MujocoConfig {
    /// Checks the enumerated settings: `Err((key, value, reason))`.
    pub fn validate(&self) -> Result<(), (&'static str, String, &'static str)> {
        let bad = |key, value: &dyn std::fmt::Display, why| Err((key, value.to_string(), why));
        if !["Newton", "CG", "PGS"].contains(&self.solver.as_str()) {
            return bad(
                "arena.mujoco.solver",
                &self.solver,
                "must be Newton, CG or PGS",
            );
        }
        if !["implicitfast", "implicit", "Euler", "RK4"].contains(&self.integrator.as_str()) {
            return bad(
                "arena.mujoco.integrator",
                &self.integrator,
                "must be implicitfast, implicit, Euler or RK4",
            );
        }
        if ![1, 3, 4, 6].contains(&self.condim) {
            return bad("arena.mujoco.condim", &self.condim, "must be 1, 3, 4 or 6");
        }
        if self.iterations == 0 {
            return bad("arena.mujoco.iterations", &0, "must be >= 1");
        }
        if !(self.tolerance >= 0.0) {
            return bad("arena.mujoco.tolerance", &self.tolerance, "must be >= 0");
        }
        Ok(())
    }
}

/// The scene XML and the id maps the engine needs.
#[derive(Clone, Debug)]
pub struct MjcfScene {
    pub xml: String,
    /// MuJoCo body id of each robot's links, model link order.
    pub body_ids: Vec<Vec<usize>>,
}

/// Name of robot `r`'s copy of a model element.
pub fn scoped(robot: usize, name: &str) -> String {
    format!("r{robot}/{name}")
}

/// Writes the arena scene: one robot per state (placed at it, and saved as
/// keyframe `spawn` with the joint angles as PD targets), ground friction
/// `ground_friction`, physics step `dt`, every actuator with gains
/// `kp`/`kd` (per model joint).
pub fn arena_mjcf(
    model: &RobotModel,
    config: &MujocoConfig,
    dt: f64,
    ground_friction: f64,
    states: &[RobotState],
    kp: &[f64],
    kd: &[f64],
) -> MjcfScene {
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, "<mujoco model=\"striker_arena_{}\">", model.name);
    let _ = writeln!(w, "  <compiler angle=\"radian\" autolimits=\"true\"/>");
    let _ = writeln!(
        w,
        "  <option timestep=\"{dt}\" gravity=\"0 0 -9.81\" integrator=\"{}\" solver=\"{}\" \
         iterations=\"{}\" ls_iterations=\"{}\" tolerance=\"{:e}\" cone=\"pyramidal\"/>",
        config.integrator, config.solver, config.iterations, config.ls_iterations, config.tolerance
    );
    let _ = writeln!(w, "  <size memory=\"16M\"/>");
    let _ = writeln!(w, "  <worldbody>");
    let _ = writeln!(
        w,
        "    <geom name=\"ground\" type=\"plane\" size=\"50 50 0.1\" condim=\"{}\" \
         friction=\"{ground_friction} 0.005 0.0001\" priority=\"1\"/>",
        config.condim
    );
    let children = children(model);
    let mut next_body = 1;
    let mut body_ids = Vec::with_capacity(states.len());
    let link_joint = model.link_joint_indices();
    let mut key_qpos = Vec::new();
    for (r, state) in states.iter().enumerate() {
        let mut ids = vec![0; model.links.len()];
        write_body(
            w,
            model,
            &children,
            config,
            r,
            0,
            state,
            2,
            &mut next_body,
            &mut ids,
        );
        // qpos follows the bodies' depth-first order: sort links by body id.
        let q = &state.root_quat;
        key_qpos.extend(state.root_pos.iter().copied());
        key_qpos.extend([q.w, q.i, q.j, q.k]);
        let mut order: Vec<usize> = (1..model.links.len()).collect();
        order.sort_by_key(|&l| ids[l]);
        key_qpos.extend(
            order
                .iter()
                .filter_map(|&l| link_joint[l].map(|k| state.joint_pos[k])),
        );
        body_ids.push(ids);
    }
    let _ = writeln!(w, "  </worldbody>");
    if !model.contact_excludes.is_empty() {
        let _ = writeln!(w, "  <contact>");
        for r in 0..states.len() {
            for [a, b] in &model.contact_excludes {
                let _ = writeln!(
                    w,
                    "    <exclude body1=\"{}\" body2=\"{}\"/>",
                    scoped(r, a),
                    scoped(r, b)
                );
            }
        }
        let _ = writeln!(w, "  </contact>");
    }
    let _ = writeln!(w, "  <actuator>");
    for r in 0..states.len() {
        for (k, j) in model.joints().enumerate() {
            let name = scoped(r, &j.name);
            let _ = writeln!(
                w,
                "    <position name=\"{name}\" joint=\"{name}\" kp=\"{}\" kv=\"{}\" \
                 forcerange=\"{} {}\"/>",
                kp[k], kd[k], -j.torque_limit, j.torque_limit
            );
        }
    }
    let _ = writeln!(w, "  </actuator>");
    let ctrl: Vec<f64> = states
        .iter()
        .flat_map(|s| s.joint_pos.iter().copied())
        .collect();
    let _ = writeln!(w, "  <keyframe>");
    let _ = writeln!(
        w,
        "    <key name=\"spawn\" qpos=\"{}\" ctrl=\"{}\"/>",
        nums(&key_qpos),
        nums(&ctrl)
    );
    let _ = writeln!(w, "  </keyframe>");
    let _ = writeln!(w, "</mujoco>");
    MjcfScene { xml: x, body_ids }
}

fn children(model: &RobotModel) -> Vec<Vec<usize>> {
    let mut c = vec![Vec::new(); model.links.len()];
    for (i, p) in model.parents().iter().enumerate() {
        if let Some(p) = p {
            c[*p].push(i);
        }
    }
    c
}

#[allow(clippy::too_many_arguments)]
fn write_body(
    w: &mut String,
    model: &RobotModel,
    children: &[Vec<usize>],
    config: &MujocoConfig,
    robot: usize,
    link: usize,
    state: &RobotState,
    indent: usize,
    next_body: &mut usize,
    ids: &mut [usize],
) {
    let pad = " ".repeat(indent * 2);
    let l = &model.links[link];
    let (pos, quat) = if link == 0 {
        let q = &state.root_quat;
        (state.root_pos.into(), [q.w, q.i, q.j, q.k])
    } else {
        (l.pos, l.quat)
    };
    ids[link] = *next_body;
    *next_body += 1;
    let _ = writeln!(
        w,
        "{pad}<body name=\"{}\" pos=\"{}\" quat=\"{}\">",
        scoped(robot, &l.name),
        nums(&pos),
        nums(&quat)
    );
    match &l.joint {
        None => {
            let _ = writeln!(w, "{pad}  <freejoint name=\"{}\"/>", scoped(robot, "root"));
        }
        Some(j) => {
            let _ = writeln!(
                w,
                "{pad}  <joint name=\"{}\" type=\"hinge\" axis=\"{}\" range=\"{} {}\" \
                 armature=\"{}\" damping=\"0\" frictionloss=\"0\"/>",
                scoped(robot, &j.name),
                nums(&j.axis),
                j.range[0],
                j.range[1],
                j.armature
            );
        }
    }
    let i = &l.inertial;
    let _ = writeln!(
        w,
        "{pad}  <inertial pos=\"{}\" quat=\"{}\" mass=\"{}\" diaginertia=\"{}\"/>",
        nums(&i.com),
        nums(&i.quat),
        i.mass,
        nums(&i.diag_inertia)
    );
    for g in &l.geoms {
        let shape = match &g.shape {
            Shape::Sphere { center, radius } => {
                format!("type=\"sphere\" size=\"{radius}\" pos=\"{}\"", nums(center))
            }
            Shape::Capsule { from, to, radius } => format!(
                "type=\"capsule\" size=\"{radius}\" fromto=\"{} {}\"",
                nums(from),
                nums(to)
            ),
        };
        let _ = writeln!(
            w,
            "{pad}  <geom name=\"{}\" {shape} condim=\"{}\" friction=\"{} 0.005 0.0001\"/>",
            scoped(robot, &g.name),
            config.condim,
            g.friction
        );
    }
    for &c in &children[link] {
        write_body(
            w,
            model,
            children,
            config,
            robot,
            c,
            state,
            indent + 1,
            next_body,
            ids,
        );
    }
    let _ = writeln!(w, "{pad}</body>");
}

/// Space-separated numbers in Rust's shortest round-trip form.
fn nums(v: &[f64]) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(" ")
}
