//! `striker robot info|fk`.

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use striker_sim::robot::{Kinematics, RobotModel, RobotPose, g1, import_mjcf, quat_wxyz, wxyz};

#[derive(Subcommand, Debug)]
pub enum RobotCmd {
    /// Name, total mass, joints in order with limits, links.
    Info {
        /// A robot description (.toml) or MJCF (.xml); default the built-in G1.
        #[arg(long)]
        robot: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// World pose of every link for a root pose and joint angles.
    Fk {
        /// JSON `{"root_pos": [x,y,z], "root_quat": [w,x,y,z], "joints": [29 angles]}`.
        #[arg(long)]
        qpos: PathBuf,
        #[arg(long)]
        robot: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
}

/// Loads a robot: the built-in G1, a TOML description or an MJCF file.
pub fn load_robot(path: Option<&Path>) -> Result<RobotModel> {
    Ok(match path {
        None => g1(),
        Some(p) if p.extension().is_some_and(|e| e == "xml") => import_mjcf(p)?,
        Some(p) => RobotModel::from_toml_file(p)?,
    })
}

#[derive(Serialize)]
struct JointInfo<'a> {
    index: usize,
    name: &'a str,
    link: &'a str,
    axis: [f64; 3],
    range: [f64; 2],
    armature: f64,
    torque_limit: f64,
}

#[derive(Serialize)]
struct LinkInfo<'a> {
    name: &'a str,
    parent: Option<&'a str>,
    mass: f64,
    colliders: usize,
}

#[derive(Serialize)]
struct Info<'a> {
    name: &'a str,
    total_mass: f64,
    num_joints: usize,
    joints: Vec<JointInfo<'a>>,
    links: Vec<LinkInfo<'a>>,
}

#[derive(Deserialize)]
struct Qpos {
    root_pos: [f64; 3],
    #[serde(default = "identity")]
    root_quat: [f64; 4],
    joints: Vec<f64>,
}
fn identity() -> [f64; 4] {
    [1.0, 0.0, 0.0, 0.0]
}

#[derive(Serialize)]
struct LinkPose<'a> {
    name: &'a str,
    pos: [f64; 3],
    quat: [f64; 4],
}

pub fn run(cmd: RobotCmd) -> Result<()> {
    match cmd {
        RobotCmd::Info { robot, json } => {
            let m = load_robot(robot.as_deref())?;
            let joints = m
                .links
                .iter()
                .filter_map(|l| l.joint.as_ref().map(|j| (l, j)))
                .enumerate()
                .map(|(index, (l, j))| JointInfo {
                    index,
                    name: &j.name,
                    link: &l.name,
                    axis: j.axis,
                    range: j.range,
                    armature: j.armature,
                    torque_limit: j.torque_limit,
                })
                .collect();
            let links = m
                .links
                .iter()
                .map(|l| LinkInfo {
                    name: &l.name,
                    parent: l.parent.as_deref(),
                    mass: l.inertial.mass,
                    colliders: l.geoms.len(),
                })
                .collect();
            let info = Info {
                name: &m.name,
                total_mass: m.total_mass(),
                num_joints: m.num_joints(),
                joints,
                links,
            };
            if json {
                return super::print_json(&info);
            }
            println!(
                "{}: {:.3} kg, {} joints, {} links",
                info.name,
                info.total_mass,
                info.num_joints,
                info.links.len()
            );
            for j in &info.joints {
                println!(
                    "{:>2} {:<28} [{:+.3}, {:+.3}] rad  {:>5.1} N·m  armature {:.6}",
                    j.index, j.name, j.range[0], j.range[1], j.torque_limit, j.armature
                );
            }
            Ok(())
        }
        RobotCmd::Fk { qpos, robot, json } => {
            let m = load_robot(robot.as_deref())?;
            let text = std::fs::read_to_string(&qpos)
                .with_context(|| format!("reading {}", qpos.display()))?;
            let q: Qpos = serde_json::from_str(&text).with_context(|| {
                format!(
                    "{}: expected {{root_pos, root_quat, joints}}",
                    qpos.display()
                )
            })?;
            if q.joints.len() != m.num_joints() {
                bail!(
                    "{}: {} joint angles, the model has {}",
                    qpos.display(),
                    q.joints.len(),
                    m.num_joints()
                );
            }
            let norm = q.root_quat.iter().map(|v| v * v).sum::<f64>().sqrt();
            if q.root_pos
                .iter()
                .chain(&q.root_quat)
                .chain(&q.joints)
                .any(|v| !v.is_finite())
                || (norm - 1.0).abs() > 1e-3
            {
                bail!(
                    "{}: non-finite values or a non-unit root_quat (norm {norm})",
                    qpos.display()
                );
            }
            let pose = RobotPose {
                root_pos: Vector3::from(q.root_pos),
                root_quat: quat_wxyz(q.root_quat),
                joints: q.joints,
            };
            let world = Kinematics::new(&m).forward(&pose);
            let out: Vec<LinkPose> = m
                .links
                .iter()
                .zip(&world)
                .map(|(l, w)| LinkPose {
                    name: &l.name,
                    pos: w.translation.vector.into(),
                    quat: wxyz(&w.rotation),
                })
                .collect();
            if json {
                return super::print_json(&out);
            }
            for p in &out {
                println!(
                    "{:<28} {:+.4} {:+.4} {:+.4}",
                    p.name, p.pos[0], p.pos[1], p.pos[2]
                );
            }
            Ok(())
        }
    }
}
