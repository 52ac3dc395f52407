//! [`DeployMeta`]: what an exported file says about itself, stored as JSON
//! under the metadata key [`META_KEY`] (with the most asked-for entries
//! also as keys of their own, [`DeployMeta::entries`], for tools that show
//! metadata, such as Netron or onnxruntime's `custom_metadata_map`).

use serde::{Deserialize, Serialize};

/// The metadata key of the JSON document.
pub const META_KEY: &str = "striker.deploy";
/// Version of the file layout this crate writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// Which task the policy was trained on (and so which observation the
/// runtime builds).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyKind {
    /// Stage I motion tracking: input `obs` and `ref_joint_pos`.
    Tracker,
    /// A boxer with 29-DoF joint-target actions.
    RawBoxer,
    /// A boxer acting through the Stage II latent space (residual policy,
    /// prior, decoder).
    LatentBoxer,
}

impl PolicyKind {
    pub fn name(self) -> &'static str {
        match self {
            PolicyKind::Tracker => "tracker",
            PolicyKind::RawBoxer => "raw_boxer",
            PolicyKind::LatentBoxer => "latent_boxer",
        }
    }
}

/// One named slice of a flat vector.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Field {
    pub name: String,
    pub offset: usize,
    pub len: usize,
    pub unit: String,
}

/// An MLP in the graph: its tensor prefix, `[in, hidden..., out]` and
/// hidden activation (the output layer is linear).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct NetMeta {
    pub name: String,
    pub dims: Vec<usize>,
    pub activation: String,
}

/// Where the policy came from.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Provenance {
    /// The run folder or model the export read.
    pub run: String,
    /// Its checkpoint file and that file's sha256 (hex).
    pub checkpoint: String,
    pub checkpoint_sha256: String,
    /// For a latent boxer: the Stage II model's checkpoint and sha256.
    pub latent_checkpoint: Option<String>,
    pub latent_sha256: Option<String>,
    /// The physics engine the run trained on (`rapier`, `mujoco`).
    pub trained_engine: String,
}

/// Everything the runtime needs to know about a file, and checks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeployMeta {
    /// [`FORMAT_VERSION`].
    pub format: u32,
    pub kind: PolicyKind,
    /// The robot model's name and its actuated joints in action order.
    pub robot: String,
    pub joint_names: Vec<String>,
    /// Control period, s (50 Hz: 0.02).
    pub control_dt: f64,
    /// The PD gains the policy was trained with, per joint (N·m/rad,
    /// N·m·s/rad): `kp = I ω²`, `kd = 2 I ζ ω`, I the armature.
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
    /// The spawn keyframe the observation's joint angles are relative to, rad.
    pub default_joint_pos: Vec<f64>,
    /// `joint_targets = offset + action_scale · action`, rad per unit.
    pub action_scale: f64,
    /// `default` (the keyframe above, in the graph) or `reference` (the
    /// graph input `ref_joint_pos`, the clip's joint angles this step).
    pub action_offset: String,
    /// Raw actions are clipped to ± this (tracker and raw boxer).
    pub action_clip: Option<f64>,
    /// The latent boxer's `d` and its residual's clip.
    pub latent_dim: Option<usize>,
    pub latent_clip: Option<f64>,
    /// The tracker's future reference frames K and their spacing in steps.
    pub reference_frames: Option<usize>,
    pub reference_spacing: Option<usize>,
    /// The `obs` input's layout (width = the last field's end).
    pub obs_layout: Vec<Field>,
    /// The networks, in graph order.
    pub nets: Vec<NetMeta>,
    pub provenance: Provenance,
}

impl DeployMeta {
    /// The `obs` input's width.
    pub fn obs_dim(&self) -> usize {
        self.obs_layout.last().map_or(0, |f| f.offset + f.len)
    }
    pub fn action_dim(&self) -> usize {
        self.joint_names.len()
    }

    /// The metadata entries of the file: the JSON document first, then
    /// the readable copies of its main fields.
    pub fn entries(&self) -> Vec<(String, String)> {
        let json = serde_json::to_string(self).expect("metadata serialises");
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x}"))
                .collect::<Vec<_>>()
                .join(",")
        };
        let layout = self
            .obs_layout
            .iter()
            .map(|f| format!("{}:{}", f.name, f.len))
            .collect::<Vec<_>>()
            .join(",");
        let mut e = vec![
            (META_KEY.to_string(), json),
            ("kind".into(), self.kind.name().into()),
            ("robot".into(), self.robot.clone()),
            ("joint_order".into(), self.joint_names.join(",")),
            ("control_dt".into(), format!("{}", self.control_dt)),
            ("kp".into(), list(&self.kp)),
            ("kd".into(), list(&self.kd)),
            ("obs_layout".into(), layout),
            ("run".into(), self.provenance.run.clone()),
            (
                "checkpoint_sha256".into(),
                self.provenance.checkpoint_sha256.clone(),
            ),
        ];
        if let Some(d) = self.latent_dim {
            e.push(("latent_dim".into(), d.to_string()));
        }
        e
    }
}
