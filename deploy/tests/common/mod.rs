//! Policies of the trained shapes with seeded random weights and
//! normaliser statistics, for the export and runtime tests.
#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use striker_deploy::DeployPolicy;
use striker_deploy::export;
use striker_deploy::meta::Provenance;
use striker_nn::RunningNorm;
use striker_sim::motion::MotionLibrary;
use striker_sim::robot::{RobotModel, g1};
use striker_tasks::boxing::{BoxingConfig, Corner, boxing_obs_dim};
use striker_tasks::latent::{LatentManifest, LatentModel};
use striker_tasks::policy::{NetSpec, Policy};
use striker_tasks::tracker::{TrackerConfig, TrackerEnv};
use striker_tasks::{ActionSpace, Env, Seat};

pub fn provenance() -> Provenance {
    Provenance {
        run: "test".into(),
        checkpoint: "none".into(),
        checkpoint_sha256: "0".repeat(64),
        latent_checkpoint: None,
        latent_sha256: None,
        trained_engine: "rapier".into(),
    }
}

fn net(hidden: &[usize]) -> NetSpec {
    NetSpec {
        actor_hidden: hidden.to_vec(),
        critic_hidden: vec![32],
        activation: "elu".into(),
        normalize_observations: true,
        init_noise_std: 1.0,
    }
}

/// Random statistics, as a trained normaliser has.
pub fn randomize_norm(norm: &mut RunningNorm, rng: &mut ChaCha8Rng) {
    let d = norm.dim();
    let mean: Vec<f32> = (0..d).map(|_| rng.random_range(-1.0..1.0)).collect();
    let var: Vec<f32> = (0..d).map(|_| rng.random_range(0.01..4.0)).collect();
    norm.set_statistics(&mean, &var, 1000);
}

/// A tracker env (randomisation off) and a random policy of its seat.
pub fn tracker_policy(seed: u64) -> (RobotModel, TrackerConfig, TrackerEnv, Policy) {
    let model = g1();
    let cfg = TrackerConfig {
        randomize: false,
        ..TrackerConfig::default()
    };
    let env = TrackerEnv::new(&model, MotionLibrary::builtin(&model), cfg.clone(), seed).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut policy = Policy::new(&net(&[128, 64]), &env.seats()[0], &mut rng);
    randomize_norm(policy.obs_norm.as_mut().unwrap(), &mut rng);
    (model, cfg, env, policy)
}

/// The tracker as a deployable policy.
pub fn tracker_deploy(seed: u64) -> (DeployPolicy, Policy, TrackerEnv) {
    let (model, cfg, env, policy) = tracker_policy(seed);
    let mut layout = env.obs_layout().clone();
    layout.fields.retain(|f| f.offset < env.actor_obs_dim());
    let d = export::tracker(&model, &cfg, &policy, &layout, provenance()).unwrap();
    (d, policy, env)
}

/// A random Stage II model of the tracker's shapes (d = 32).
pub fn latent_model(seed: u64) -> LatentModel {
    let manifest = LatentManifest {
        latent_dim: 32,
        obs_dim: 207,
        prop_dim: 93,
        action_dim: 29,
        encoder_hidden: vec![64],
        decoder_hidden: vec![128, 64],
        prior_hidden: vec![64],
        activation: "elu".into(),
        action_scale: 0.25,
        teacher: "test".into(),
        teacher_digest: "0".into(),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut m = LatentModel::new(manifest, &mut rng);
    randomize_norm(&mut m.obs_norm, &mut rng);
    m
}

/// A boxer's random policy for a seat acting `action_dim` values.
pub fn boxer_policy(action_dim: usize, seed: u64) -> Policy {
    let obs = boxing_obs_dim(29, 2);
    let seat = Seat::new(
        "red",
        obs,
        ActionSpace::Box {
            low: vec![-1.0; action_dim],
            high: vec![1.0; action_dim],
        },
    );
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p = Policy::new(&net(&[64, 64]), &seat, &mut rng);
    randomize_norm(p.obs_norm.as_mut().unwrap(), &mut rng);
    p
}

/// A latent boxer (policy, its Stage II model) and its deployable form.
pub fn latent_boxer(seed: u64) -> (DeployPolicy, Policy, Arc<LatentModel>) {
    let m = Arc::new(latent_model(seed));
    let p = boxer_policy(32, seed + 1);
    let d = export::boxer(
        &g1(),
        &BoxingConfig::default(),
        &p,
        &Corner::Latent(m.clone()),
        provenance(),
    )
    .unwrap();
    (d, p, m)
}

/// A raw (29-DoF) boxer's deployable form.
pub fn raw_boxer(seed: u64) -> (DeployPolicy, Policy) {
    let p = boxer_policy(29, seed);
    let d = export::boxer(
        &g1(),
        &BoxingConfig::default(),
        &p,
        &Corner::Raw,
        provenance(),
    )
    .unwrap();
    (d, p)
}

/// `n` rows of observations of width `w`, uniform in ±3.
pub fn random_rows(n: usize, w: usize, seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n * w).map(|_| rng.random_range(-3.0..3.0)).collect()
}

pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}
