//! Import of MJCF robots (MuJoCo XML) into the project's [`RobotModel`].
//!
//! Parsing, `<default>` classes and include resolution come from `mjcf-rs`
//! (the parser under `rapier3d-mjcf`); `rapier3d-mjcf` itself builds rapier
//! bodies directly and so cannot give the engine-independent model we need.
//! Supported: one floating-base tree of hinge joints, sphere and capsule
//! colliders (`fromto` or pose + half-length), `<contact><exclude>`.
//! Visual-only geoms (`contype = conaffinity = 0`) are skipped. Anything else
//! (slide/ball joints, boxes, meshes as colliders) is an error naming the
//! element. MJCF carries no torque limits for unactuated joints: they are 0
//! unless [`RobotModel::copy_actuators_from`] fills them in.

use super::model::{Geom, Inertial, Joint, Link, ModelError, RobotModel, Shape, wxyz};
use mjcf_rs::body::{GeomType, InertiaSpec, JointType};
use nalgebra::{Matrix3, SymmetricEigen, UnitQuaternion, Vector3};
use std::path::Path;

fn to_na_quat(q: mjcf_rs::glam::DQuat) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z))
}

/// Reads an MJCF file into a robot model.
pub fn import_mjcf(path: &Path) -> Result<RobotModel, ModelError> {
    let parsed = mjcf_rs::Model::from_file(path).map_err(|e| ModelError::Parse {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    convert(&parsed, &path.display().to_string())
}

/// Parses MJCF text (includes resolved against `base_dir`).
pub fn import_mjcf_str(xml: &str, base_dir: &Path, label: &str) -> Result<RobotModel, ModelError> {
    let parsed = mjcf_rs::Model::from_str(xml, base_dir).map_err(|e| ModelError::Parse {
        path: label.to_string(),
        message: e.to_string(),
    })?;
    convert(&parsed, label)
}

fn convert(m: &mjcf_rs::Model, label: &str) -> Result<RobotModel, ModelError> {
    let robot = m.name.clone().unwrap_or_else(|| label.to_string());
    let unsupported = |message: String| ModelError::Unsupported {
        robot: robot.clone(),
        message,
    };
    let mut links = Vec::new();
    let mut names: Vec<Option<String>> = vec![None; m.bodies.len()];
    for (id, entry) in m.bodies_iter() {
        let b = &entry.body;
        let name = b.name.clone().unwrap_or_else(|| format!("body{id}"));
        names[id] = Some(name.clone());
        let parent = entry.parent.and_then(|p| names[p].clone());
        if parent.is_none() && !links.is_empty() {
            return Err(unsupported(format!(
                "body `{name}` is a second root; one tree only"
            )));
        }
        let joint = match b.joints.as_slice() {
            [] if parent.is_none() => {
                return Err(unsupported(format!(
                    "root body `{name}` needs a <freejoint>"
                )));
            }
            [j] if j.type_ == JointType::Free && parent.is_none() => None,
            [j] if j.type_ == JointType::Hinge && parent.is_some() => {
                if j.pos.iter().any(|v| v.abs() > 1e-12) {
                    return Err(unsupported(format!(
                        "joint in `{name}`: hinge pos must be the body origin"
                    )));
                }
                let range = match j.range {
                    Some(r) => r,
                    None => [-std::f64::consts::PI, std::f64::consts::PI],
                };
                let axis = Vector3::from(j.axis).normalize();
                Some(Joint {
                    name: j.name.clone().unwrap_or_else(|| format!("{name}_joint")),
                    axis: axis.into(),
                    range,
                    armature: j.armature,
                    torque_limit: 0.0,
                })
            }
            _ => {
                return Err(unsupported(format!(
                    "body `{name}`: only a free root and one hinge per child body"
                )));
            }
        };
        let inertial = match &b.inertial {
            Some(i) => {
                let (q, diag) = match i.inertia {
                    InertiaSpec::Diagonal(d) => (to_na_quat(i.pose.rotation), d),
                    InertiaSpec::Full([xx, yy, zz, xy, xz, yz]) => {
                        let t = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
                        let eig = SymmetricEigen::new(t);
                        let mut r = eig.eigenvectors;
                        if r.determinant() < 0.0 {
                            r.column_mut(2).neg_mut();
                        }
                        let rot = nalgebra::Rotation3::from_matrix_unchecked(r);
                        (
                            to_na_quat(i.pose.rotation)
                                * UnitQuaternion::from_rotation_matrix(&rot),
                            eig.eigenvalues.into(),
                        )
                    }
                };
                let t = i.pose.translation;
                Inertial {
                    mass: i.mass,
                    com: [t.x, t.y, t.z],
                    quat: wxyz(&q),
                    diag_inertia: diag,
                }
            }
            None => return Err(unsupported(format!("body `{name}` has no <inertial>"))),
        };
        let mut geoms = Vec::new();
        for (gi, g) in b.geoms.iter().enumerate() {
            if g.contype == 0 && g.conaffinity == 0 {
                continue;
            }
            let gname = g.name.clone().unwrap_or_else(|| format!("{name}_geom{gi}"));
            let p = g.pose.translation;
            let shape = match (g.type_, g.fromto) {
                (GeomType::Sphere, _) => Shape::Sphere {
                    center: [p.x, p.y, p.z],
                    radius: g.size[0],
                },
                (GeomType::Capsule, Some(ft)) => Shape::Capsule {
                    from: [ft[0], ft[1], ft[2]],
                    to: [ft[3], ft[4], ft[5]],
                    radius: g.size[0],
                },
                (GeomType::Capsule, None) => {
                    let pose = to_na_quat(g.pose.rotation);
                    let c = Vector3::new(p.x, p.y, p.z);
                    let half = pose * Vector3::new(0.0, 0.0, g.size[1]);
                    Shape::Capsule {
                        from: (c - half).into(),
                        to: (c + half).into(),
                        radius: g.size[0],
                    }
                }
                (t, _) => {
                    return Err(unsupported(format!(
                        "geom `{gname}` in `{name}`: collider type {t:?}"
                    )));
                }
            };
            geoms.push(Geom {
                name: gname,
                shape,
                friction: g.friction[0],
            });
        }
        let t = b.pose.translation;
        links.push(Link {
            name,
            parent,
            pos: [t.x, t.y, t.z],
            quat: wxyz(&to_na_quat(b.pose.rotation)),
            inertial,
            joint,
            geoms,
        });
    }
    let model = RobotModel {
        name: robot,
        links,
        contact_excludes: m
            .contact
            .excludes
            .iter()
            .map(|e| [e.body1.clone(), e.body2.clone()])
            .collect(),
        keyframes: Vec::new(),
    };
    model.validate()?;
    Ok(model)
}

impl RobotModel {
    /// Copies armature and torque limits from `other` for every joint of the
    /// same name (MJCF files often lack them).
    pub fn copy_actuators_from(&mut self, other: &RobotModel) {
        for link in &mut self.links {
            if let Some(j) = &mut link.joint {
                if let Some(o) = other.joints().find(|o| o.name == j.name) {
                    j.armature = o.armature;
                    j.torque_limit = o.torque_limit;
                }
            }
        }
    }
}
