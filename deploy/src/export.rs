//! From trained objects to a [`DeployPolicy`]: the tracker's policy, a
//! boxer's (raw or latent) with its Stage II model, and the metadata that
//! describes them.

use crate::meta::{DeployMeta, FORMAT_VERSION, Field, PolicyKind, Provenance};
use crate::policy::{Affine, DeployPolicy, LatentHead, net_meta};
use striker_nn::Activation;
use striker_sim::arena::{ArenaConfig, ArenaError, Gains, spawn_pose};
use striker_sim::obs::ObsLayout;
use striker_sim::robot::RobotModel;
use striker_tasks::boxing::{BoxingConfig, Corner, boxing_obs_layout};
use striker_tasks::policy::{Actor, Policy};
use striker_tasks::tracker::{ActionOffset, TrackerConfig};

/// Why a policy cannot be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("the arena: {0}")]
    Arena(#[from] ArenaError),
    #[error("a categorical (discrete-action) policy has no joint targets to deploy")]
    Discrete,
    #[error("network `{0}` has a non-linear output layer; the exporter writes linear ones")]
    OutputActivation(String),
    #[error("the policy's actor reads {got} observations, the task's layout has {want}")]
    ObsWidth { got: usize, want: usize },
    #[error("a {0} corner is not a trained policy")]
    Corner(&'static str),
}

/// The fields every kind shares, from the robot and its arena.
fn base_meta(
    model: &RobotModel,
    arena: &ArenaConfig,
    kind: PolicyKind,
    layout: &ObsLayout,
    action_scale: f64,
    provenance: Provenance,
) -> Result<DeployMeta, ExportError> {
    let (_, default_q) = spawn_pose(model, arena)?;
    let pd = &arena.pd;
    let gains = Gains::from_armature(model, pd.natural_frequency_hz, pd.damping_ratio, 1.0);
    Ok(DeployMeta {
        format: FORMAT_VERSION,
        kind,
        robot: model.name.clone(),
        joint_names: model.joints().map(|j| j.name.clone()).collect(),
        control_dt: arena.physics_dt * arena.decimation as f64,
        kp: gains.kp,
        kd: gains.kd,
        default_joint_pos: default_q,
        action_scale,
        action_offset: "default".into(),
        action_clip: None,
        latent_dim: None,
        latent_clip: None,
        reference_frames: None,
        reference_spacing: None,
        obs_layout: layout
            .fields
            .iter()
            .map(|f| Field {
                name: f.name.clone(),
                offset: f.offset,
                len: f.len,
                unit: f.unit.to_string(),
            })
            .collect(),
        nets: Vec::new(),
        provenance,
    })
}

/// The policy's actor (a Gaussian's mean network, linear output) reading
/// `width` observations, and its normaliser's leading part.
fn actor_of(
    policy: &Policy,
    width: usize,
) -> Result<(striker_nn::Mlp, Option<Affine>), ExportError> {
    let mlp = match &policy.actor {
        Actor::Gaussian(g) => g.mlp(),
        Actor::Categorical(_) => return Err(ExportError::Discrete),
    };
    check_linear_output(mlp)?;
    if mlp.in_dim() != width {
        return Err(ExportError::ObsWidth {
            got: mlp.in_dim(),
            want: width,
        });
    }
    let norm = policy.obs_norm.as_ref().map(|n| Affine::leading(n, width));
    Ok((mlp.clone(), norm))
}

fn check_linear_output(mlp: &striker_nn::Mlp) -> Result<(), ExportError> {
    if mlp.arch().output_activation != Activation::Identity {
        return Err(ExportError::OutputActivation(mlp.params().name().into()));
    }
    Ok(())
}

/// A Stage I tracker: `policy` as trained on `tracker`'s task, its actor
/// reading the leading `layout` (the policy part of the observation).
pub fn tracker(
    model: &RobotModel,
    tracker: &TrackerConfig,
    policy: &Policy,
    layout: &ObsLayout,
    provenance: Provenance,
) -> Result<DeployPolicy, ExportError> {
    let (actor, norm) = actor_of(policy, layout.size())?;
    let mut meta = base_meta(
        model,
        &tracker.arena,
        PolicyKind::Tracker,
        layout,
        tracker.action_scale,
        provenance,
    )?;
    meta.action_offset = match tracker.action_offset {
        ActionOffset::Default => "default",
        ActionOffset::Reference => "reference",
    }
    .into();
    meta.action_clip = Some(f64::from(tracker.action_clip));
    meta.reference_frames = Some(tracker.reference_frames);
    meta.reference_spacing = Some(tracker.reference_spacing);
    meta.nets = vec![net_meta(&actor)];
    Ok(DeployPolicy {
        norm,
        actor,
        latent: None,
        meta,
    })
}

/// A boxer: `policy` in a `corner` (`Raw`, or `Latent` with its Stage II
/// model) of `boxing`'s bout.
pub fn boxer(
    model: &RobotModel,
    boxing: &BoxingConfig,
    policy: &Policy,
    corner: &Corner,
    provenance: Provenance,
) -> Result<DeployPolicy, ExportError> {
    let fists = boxing.arena.bout.fist_links.len();
    let layout = boxing_obs_layout(model.num_joints(), fists);
    let (actor, norm) = actor_of(policy, layout.size())?;
    let kind = match corner {
        Corner::Raw => PolicyKind::RawBoxer,
        Corner::Latent(_) => PolicyKind::LatentBoxer,
        other => return Err(ExportError::Corner(other.name())),
    };
    let mut meta = base_meta(
        model,
        &boxing.arena,
        kind,
        &layout,
        boxing.action_scale,
        provenance,
    )?;
    let latent = match corner {
        Corner::Latent(m) => {
            check_linear_output(&m.prior)?;
            check_linear_output(&m.decoder)?;
            meta.latent_dim = Some(m.latent_dim());
            meta.latent_clip = Some(boxing.latent_clip);
            Some(LatentHead {
                norm: Affine::leading(&m.obs_norm, m.manifest.prop_dim),
                prior: m.prior.clone(),
                decoder: m.decoder.clone(),
                latent_dim: m.latent_dim(),
                residual_clip: boxing.latent_clip as f32,
            })
        }
        _ => {
            meta.action_clip = Some(boxing.action_clip);
            None
        }
    };
    meta.nets = std::iter::once(&actor)
        .chain(latent.iter().flat_map(|l| [&l.prior, &l.decoder]))
        .map(net_meta)
        .collect();
    Ok(DeployPolicy {
        norm,
        actor,
        latent,
        meta,
    })
}
