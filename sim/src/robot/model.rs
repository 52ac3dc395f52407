//! The robot description format: a tree of links, each with its inertial,
//! the hinge joint that connects it to its parent, and primitive colliders.
//!
//! Conventions: metres, kilograms, radians, z up. Quaternions are written
//! `[w, x, y, z]` (as in MJCF). Link `i`'s pose in its parent's frame is
//! `pos`/`quat`; its joint (if any) rotates about `axis`, given in the link's
//! own frame, through the link origin. Links are stored parent-before-child;
//! the actuated joints are numbered in link order, which for the G1 is the
//! Unitree order used by the motion files.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A whole robot: links in parent-before-child order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotModel {
    /// Model name, e.g. `unitree_g1_29dof`.
    pub name: String,
    /// Links, root first; every parent precedes its children.
    pub links: Vec<Link>,
    /// Pairs of link names whose colliders never touch each other (beyond
    /// the parent/child pairs, which are always excluded).
    #[serde(default)]
    pub contact_excludes: Vec<[String; 2]>,
    /// Named standing poses.
    #[serde(default)]
    pub keyframes: Vec<Keyframe>,
}

/// One rigid link.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Link {
    pub name: String,
    /// Parent link name; `None` for the floating root.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parent: Option<String>,
    /// Origin in the parent frame (the root's is its default spawn pose).
    pub pos: [f64; 3],
    /// Orientation in the parent frame, `[w, x, y, z]`.
    #[serde(default = "identity_quat")]
    pub quat: [f64; 4],
    pub inertial: Inertial,
    /// The hinge to the parent; `None` for the root (free base).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<Joint>,
    #[serde(default)]
    pub geoms: Vec<Geom>,
}

/// Mass properties of a link, in its own frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Inertial {
    /// kg.
    pub mass: f64,
    /// Centre of mass, m.
    pub com: [f64; 3],
    /// Principal axes frame, `[w, x, y, z]`.
    #[serde(default = "identity_quat")]
    pub quat: [f64; 4],
    /// Principal moments, kg·m².
    pub diag_inertia: [f64; 3],
}

/// A hinge joint with its actuator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    pub name: String,
    /// Unit rotation axis in the child link frame.
    pub axis: [f64; 3],
    /// Position limits `[lower, upper]`, rad.
    pub range: [f64; 2],
    /// Reflected rotor inertia, kg·m².
    #[serde(default)]
    pub armature: f64,
    /// Peak actuator torque, N·m.
    #[serde(default)]
    pub torque_limit: f64,
}

/// A primitive collider, in its link's frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    Sphere {
        center: [f64; 3],
        radius: f64,
    },
    /// A capsule around the segment `from`–`to`.
    Capsule {
        from: [f64; 3],
        to: [f64; 3],
        radius: f64,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Geom {
    pub name: String,
    pub shape: Shape,
    /// Sliding friction coefficient.
    #[serde(default = "default_friction")]
    pub friction: f64,
}

/// A named pose: root height and the joints it sets (others are 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Keyframe {
    pub name: String,
    pub root_z: f64,
    pub joints: Vec<(String, f64)>,
}

fn identity_quat() -> [f64; 4] {
    [1.0, 0.0, 0.0, 0.0]
}
fn default_friction() -> f64 {
    1.0
}

/// Errors from reading or checking a robot description.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{path}: cannot read robot description: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: invalid robot description: {message}")]
    Parse { path: String, message: String },
    #[error("robot `{robot}`: link `{link}`: {message}")]
    Invalid {
        robot: String,
        link: String,
        message: String,
    },
    #[error("robot `{robot}`: {message}")]
    Unsupported { robot: String, message: String },
}

/// Converts `[w, x, y, z]` into a unit quaternion.
pub fn quat_wxyz(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// Writes a unit quaternion as `[w, x, y, z]`.
pub fn wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

impl Link {
    /// Pose of this link's origin in its parent frame at joint angle 0.
    pub fn parent_offset(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.pos)),
            quat_wxyz(self.quat),
        )
    }
}

impl RobotModel {
    /// Parses a TOML robot description and validates it.
    pub fn from_toml_str(text: &str, path: &str) -> Result<Self, ModelError> {
        let model: RobotModel = toml::from_str(text).map_err(|e| ModelError::Parse {
            path: path.to_string(),
            message: e.to_string(),
        })?;
        model.validate()?;
        Ok(model)
    }

    /// Reads a TOML robot description from a file.
    pub fn from_toml_file(path: &std::path::Path) -> Result<Self, ModelError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: p.clone(),
            source,
        })?;
        Self::from_toml_str(&text, &p)
    }

    /// Serialises to the TOML description format.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("robot model is always serialisable")
    }

    /// Checks the tree: one root, parents before children, unit axes,
    /// ordered limits, positive masses, finite numbers, known exclude names.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |link: &str, message: String| ModelError::Invalid {
            robot: self.name.clone(),
            link: link.to_string(),
            message,
        };
        if self.links.is_empty() {
            return Err(ModelError::Unsupported {
                robot: self.name.clone(),
                message: "no links".into(),
            });
        }
        for (i, link) in self.links.iter().enumerate() {
            match (&link.parent, i) {
                (None, 0) => {}
                (None, _) => {
                    return Err(bad(
                        &link.name,
                        "only the first link may have no parent".into(),
                    ));
                }
                (Some(_), 0) => {
                    return Err(bad(&link.name, "the first link must be the root".into()));
                }
                (Some(p), _) => {
                    if !self.links[..i].iter().any(|l| &l.name == p) {
                        return Err(bad(
                            &link.name,
                            format!("parent `{p}` does not come before it"),
                        ));
                    }
                }
            }
            if self.links[..i].iter().any(|l| l.name == link.name) {
                return Err(bad(&link.name, "duplicate link name".into()));
            }
            let nums = link
                .pos
                .iter()
                .chain(&link.quat)
                .chain(&link.inertial.com)
                .chain(&link.inertial.quat)
                .chain(&link.inertial.diag_inertia)
                .chain(std::iter::once(&link.inertial.mass));
            if nums.clone().any(|v| !v.is_finite()) {
                return Err(bad(&link.name, "non-finite number".into()));
            }
            if !(link.inertial.mass > 0.0) || link.inertial.diag_inertia.iter().any(|v| *v <= 0.0) {
                return Err(bad(
                    &link.name,
                    "mass and principal inertia must be positive".into(),
                ));
            }
            match (&link.joint, i) {
                (Some(_), 0) => {
                    return Err(bad(
                        &link.name,
                        "the root has a free base, not a hinge".into(),
                    ));
                }
                (None, i) if i > 0 => {
                    return Err(bad(&link.name, "non-root link without a hinge".into()));
                }
                (Some(j), _) => {
                    let n = Vector3::from(j.axis).norm();
                    if (n - 1.0).abs() > 1e-6 {
                        return Err(bad(
                            &link.name,
                            format!("joint `{}` axis has norm {n}", j.name),
                        ));
                    }
                    if !(j.range[0] < j.range[1]) {
                        return Err(bad(
                            &link.name,
                            format!("joint `{}` range {:?} is empty", j.name, j.range),
                        ));
                    }
                    if j.armature < 0.0 || j.torque_limit < 0.0 {
                        return Err(bad(
                            &link.name,
                            format!("joint `{}` armature/torque negative", j.name),
                        ));
                    }
                }
                _ => {}
            }
            for g in &link.geoms {
                let r = match g.shape {
                    Shape::Sphere { radius, .. } | Shape::Capsule { radius, .. } => radius,
                };
                if !(r > 0.0) {
                    return Err(bad(&link.name, format!("geom `{}` radius {r}", g.name)));
                }
            }
        }
        for pair in &self.contact_excludes {
            for n in pair {
                if self.link_index(n).is_none() {
                    return Err(bad(n, "contact exclude names an unknown link".into()));
                }
            }
        }
        for k in &self.keyframes {
            for (j, _) in &k.joints {
                if self.joint_index(j).is_none() {
                    return Err(bad(&k.name, format!("keyframe names unknown joint `{j}`")));
                }
            }
        }
        Ok(())
    }

    /// Index of a link by name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Parent link index of every link (`None` for the root).
    pub fn parents(&self) -> Vec<Option<usize>> {
        self.links
            .iter()
            .map(|l| l.parent.as_ref().and_then(|p| self.link_index(p)))
            .collect()
    }

    /// The actuated joints, in order.
    pub fn joints(&self) -> impl Iterator<Item = &Joint> {
        self.links.iter().filter_map(|l| l.joint.as_ref())
    }

    /// Number of actuated joints.
    pub fn num_joints(&self) -> usize {
        self.joints().count()
    }

    /// Index of an actuated joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints().position(|j| j.name == name)
    }

    /// For each link, the index of its actuated joint (`None` for the root).
    pub fn link_joint_indices(&self) -> Vec<Option<usize>> {
        let mut next = 0;
        self.links
            .iter()
            .map(|l| {
                l.joint.as_ref().map(|_| {
                    next += 1;
                    next - 1
                })
            })
            .collect()
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.links.iter().map(|l| l.inertial.mass).sum()
    }

    /// A keyframe by name: root height and the 29 joint angles.
    pub fn keyframe(&self, name: &str) -> Option<(f64, Vec<f64>)> {
        let k = self.keyframes.iter().find(|k| k.name == name)?;
        let mut q = vec![0.0; self.num_joints()];
        for (j, v) in &k.joints {
            q[self.joint_index(j)?] = *v;
        }
        Some((k.root_z, q))
    }
}
