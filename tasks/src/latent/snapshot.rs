//! [`LatentModel`] ↔ [`PolicySnapshot`]: what a distillation learner
//! broadcasts to the actors that run its student.
//!
//! Metadata: `policy.kind = "latent"` ([`LATENT_KIND`]), the TOML
//! [`LatentManifest`] under `latent.manifest`, `steps_per_env` (the chunk
//! length `T` the learner takes), `task`, `obs_norm.count`, and
//! `latent.teacher_acting` (`true`: act with the observation's teacher
//! label instead, the teacher-forcing warm start of online DAgger). Tensors:
//! every encoder, decoder and prior parameter under its checkpoint name,
//! then `obs_norm.mean` and `obs_norm.var`. A snapshot without
//! `policy.kind` is an actor-critic's ([`crate::policy::snapshot`]).

use super::model::{LatentManifest, LatentModel};
use crate::policy::snapshot::{
    SnapshotError, Tensor, checked_tensors, meta, meta_count, net_tensors, pack, write_tensors,
};
use striker_proto::PolicySnapshot;

/// The metadata key that says which kind of policy a snapshot holds.
pub const POLICY_KIND_KEY: &str = "policy.kind";
/// Its value for a [`LatentModel`].
pub const LATENT_KIND: &str = "latent";
const MANIFEST_KEY: &str = "latent.manifest";
const TEACHER_ACTING_KEY: &str = "latent.teacher_acting";

/// Does the snapshot hold a latent model (rather than an actor-critic)?
pub fn is_latent(snap: &PolicySnapshot) -> bool {
    meta(snap, POLICY_KIND_KEY) == Some(LATENT_KIND)
}

fn tensors(m: &LatentModel) -> Vec<Tensor<'_>> {
    let nets = [m.encoder.params(), m.decoder.params(), m.prior.params()];
    net_tensors(&nets, Some(&m.obs_norm))
}

/// The snapshot of `model` for `task`, trained on chunks of
/// `steps_per_env` steps; `teacher_acting`: the actors act with the labels.
pub fn latent_snapshot(
    model: &LatentModel,
    task: &str,
    steps_per_env: usize,
    teacher_acting: bool,
    version: u64,
    learner_run_id: u64,
) -> PolicySnapshot {
    let (manifest, weights) = pack(tensors(model));
    let text = toml::to_string(&model.manifest).expect("manifest serialises");
    PolicySnapshot {
        version,
        learner_run_id,
        metadata: vec![
            (POLICY_KIND_KEY.into(), LATENT_KIND.into()),
            ("task".into(), task.into()),
            ("steps_per_env".into(), steps_per_env.to_string()),
            (MANIFEST_KEY.into(), text),
            ("obs_norm.count".into(), model.obs_norm.count().to_string()),
            (TEACHER_ACTING_KEY.into(), teacher_acting.to_string()),
        ],
        manifest,
        weights,
    }
}

/// What a latent snapshot says besides its weights.
#[derive(Clone, Debug, PartialEq)]
pub struct LatentArch {
    pub task: String,
    pub steps_per_env: usize,
    /// Act with the observation's last `action_dim` values (the teacher's
    /// label), not the student.
    pub teacher_acting: bool,
    pub manifest: LatentManifest,
}

impl LatentArch {
    /// Reads and checks the metadata of a latent snapshot.
    pub fn from_snapshot(snap: &PolicySnapshot) -> Result<Self, SnapshotError> {
        let err = |key: &str, problem: String| SnapshotError::Metadata {
            version: snap.version,
            key: key.into(),
            problem,
        };
        if !is_latent(snap) {
            return Err(err(POLICY_KIND_KEY, format!("not `{LATENT_KIND}`")));
        }
        let get = |key: &str| meta(snap, key).ok_or_else(|| err(key, "missing".into()));
        let text = get(MANIFEST_KEY)?;
        let manifest: LatentManifest =
            toml::from_str(text).map_err(|e| err(MANIFEST_KEY, e.message().to_string()))?;
        manifest
            .validate()
            .map_err(|e| err(MANIFEST_KEY, e.to_string()))?;
        let steps = get("steps_per_env")?;
        let steps_per_env = steps
            .parse::<usize>()
            .ok()
            .filter(|&t| (1..=1 << 16).contains(&t))
            .ok_or_else(|| err("steps_per_env", format!("`{steps}` is not in 1..=65536")))?;
        let teacher_acting = match meta(snap, TEACHER_ACTING_KEY) {
            None | Some("false") => false,
            Some("true") => true,
            Some(v) => return Err(err(TEACHER_ACTING_KEY, format!("`{v}` is not a bool"))),
        };
        Ok(LatentArch {
            task: get("task")?.to_string(),
            steps_per_env,
            teacher_acting,
            manifest,
        })
    }
}

/// Overwrites `model`'s networks and normaliser with the snapshot's after
/// checking every tensor ([`checked_tensors`]); on error `model` is unchanged.
pub fn apply_latent_snapshot(
    model: &mut LatentModel,
    snap: &PolicySnapshot,
) -> Result<(), SnapshotError> {
    let expected: Vec<(String, Vec<usize>)> =
        tensors(model).into_iter().map(|(n, s, _)| (n, s)).collect();
    let slices = checked_tensors(snap, &expected)?;
    let count = meta_count(snap, "obs_norm.count")?;
    let m = model;
    let nets = vec![
        m.encoder.params_mut(),
        m.decoder.params_mut(),
        m.prior.params_mut(),
    ];
    write_tensors(nets, Some(&mut m.obs_norm), slices, count);
    Ok(())
}

/// The model a latent snapshot describes, with its weights.
pub fn latent_from_snapshot(
    snap: &PolicySnapshot,
) -> Result<(LatentModel, LatentArch), SnapshotError> {
    let arch = LatentArch::from_snapshot(snap)?;
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let mut model = LatentModel::new(arch.manifest.clone(), &mut rng);
    apply_latent_snapshot(&mut model, snap)?;
    Ok((model, arch))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn model(seed: u64) -> LatentModel {
        let manifest = LatentManifest {
            latent_dim: 4,
            obs_dim: 12,
            prop_dim: 5,
            action_dim: 3,
            encoder_hidden: vec![16],
            decoder_hidden: vec![16, 8],
            prior_hidden: vec![8],
            activation: "elu".into(),
            action_scale: 0.25,
            teacher: "t".into(),
            teacher_digest: "00".into(),
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut m = LatentModel::new(manifest, &mut rng);
        let rows: Vec<f32> = (0..36).map(|i| (i as f32 * 0.37).sin()).collect();
        m.obs_norm
            .observe(faer::MatRef::from_row_major_slice(&rows, 3, 12));
        m
    }

    #[test]
    fn a_latent_snapshot_round_trips_and_acts_the_same() {
        let m = model(3);
        let snap = latent_snapshot(&m, "distill", 16, false, 7, 9);
        assert!(is_latent(&snap));
        let (back, arch) = latent_from_snapshot(&snap).unwrap();
        assert_eq!(arch.steps_per_env, 16);
        assert!(!arch.teacher_acting);
        let forced = latent_snapshot(&m, "distill", 16, true, 7, 9);
        assert!(LatentArch::from_snapshot(&forced).unwrap().teacher_acting);
        assert_eq!(arch.task, "distill");
        assert_eq!(arch.manifest, m.manifest);
        let obs: Vec<f32> = (0..24).map(|i| (i as f32 * 0.11).cos()).collect();
        let (mut a, mut b) = (vec![0.0; 6], vec![0.0; 6]);
        let mut ws = Default::default();
        m.act_encoded(&mut ws, &obs, 12, &mut a);
        back.act_encoded(&mut ws, &obs, 12, &mut b);
        assert_eq!(a, b);
        assert_eq!(back.obs_norm.count(), m.obs_norm.count());
    }

    #[test]
    fn bad_latent_snapshots_are_refused_by_name() {
        let m = model(3);
        let good = latent_snapshot(&m, "distill", 16, false, 7, 9);
        let mut nan = good.clone();
        let at = nan.manifest[2].offset as usize;
        nan.weights[at] = f32::NAN;
        let name = nan.manifest[2].name.clone();
        assert!(matches!(
            latent_from_snapshot(&nan),
            Err(SnapshotError::BadValue { name: n, .. }) if n == name
        ));
        let mut short = good.clone();
        short.weights.truncate(10);
        assert!(matches!(
            latent_from_snapshot(&short),
            Err(SnapshotError::OutOfRange { .. })
        ));
        let mut huge = good.clone();
        for (k, v) in &mut huge.metadata {
            if k == MANIFEST_KEY {
                *v = v.replace("latent_dim = 4", "latent_dim = 100000");
            }
        }
        assert!(matches!(
            latent_from_snapshot(&huge),
            Err(SnapshotError::Metadata { key, .. }) if key == MANIFEST_KEY
        ));
        let mut kind = good.clone();
        kind.metadata.retain(|(k, _)| k != POLICY_KIND_KEY);
        assert!(!is_latent(&kind));
        assert!(LatentArch::from_snapshot(&kind).is_err());
        // Checks first, then writes: a refused snapshot leaves the model as it was.
        let mut target = model(4);
        let before = target.decoder.params().values().to_vec();
        assert!(apply_latent_snapshot(&mut target, &nan).is_err());
        assert_eq!(target.decoder.params().values(), &before[..]);
    }
}
