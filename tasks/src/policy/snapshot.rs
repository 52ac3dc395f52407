//! [`Policy`] ↔ [`PolicySnapshot`]: what the learner broadcasts after
//! every update and what an actor needs to act and to compute values.
//!
//! Manifest (all `f32`, row-major, back to back in `weights`):
//!
//! | tensor | shape |
//! |---|---|
//! | `actor.{2k}.weight` / `actor.{2k}.bias` | `[out, in]` / `[out]` |
//! | `actor.log_std` (Gaussian only) | `[A]` |
//! | `critic.{2k}.weight` / `critic.{2k}.bias` | `[out, in]` / `[out]` |
//! | `obs_norm.mean`, `obs_norm.var` (with observation normalisation) | `[obs_dim]` |
//!
//! Metadata (`key=value`, see [`PolicyArch`]): `task`, `obs_dim`,
//! `actor_obs_dim` (the leading observations the actor reads; absent =
//! `obs_dim`), `action_space` (`discrete:N` or `box:A`), `action_low` / `action_high`
//! (box bounds, comma-separated), `actor_hidden` / `critic_hidden`
//! (comma-separated widths), `activation`, `normalize_observations`,
//! `steps_per_env` (the chunk length `T` the learner accepts),
//! `obs_norm.count` (exact, so not a float tensor) and a human-readable
//! `architecture`.
//!
//! [`apply_snapshot`] checks every name, shape, offset and value before it
//! changes anything, so a bad snapshot leaves the policy as it was.

use super::net::{NetSpec, Policy};
use crate::env::{ActionSpace, Seat};
use crate::registry::TaskSpec;
use rand::SeedableRng;
use striker_nn::{Params, RunningNorm};
use striker_proto::{PolicySnapshot, TensorEntry};

/// A snapshot that does not fit the policy; names the tensor or key.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SnapshotError {
    #[error("policy snapshot v{version}: tensor `{name}` missing from the manifest")]
    Missing { version: u64, name: String },
    #[error("policy snapshot v{version}: unexpected tensor `{name}` in the manifest")]
    Unknown { version: u64, name: String },
    #[error("policy snapshot v{version}: tensor `{name}` listed twice")]
    Duplicate { version: u64, name: String },
    #[error(
        "policy snapshot v{version}: tensor `{name}` has shape {found:?}, the policy needs {expected:?}"
    )]
    Shape {
        version: u64,
        name: String,
        expected: Vec<usize>,
        found: Vec<u32>,
    },
    #[error(
        "policy snapshot v{version}: tensor `{name}` at offset {offset} (+{len}) lies outside the {weights} weights"
    )]
    OutOfRange {
        version: u64,
        name: String,
        offset: u64,
        len: usize,
        weights: usize,
    },
    #[error(
        "policy snapshot v{version}: tensor `{name}`[{index}] = {value} (non-finite, or a negative variance)"
    )]
    BadValue {
        version: u64,
        name: String,
        index: usize,
        value: f32,
    },
    #[error("policy snapshot v{version}: metadata `{key}`: {problem}")]
    Metadata {
        version: u64,
        key: String,
        problem: String,
    },
}

/// The shape of a policy: enough to build a [`Policy`] that a
/// snapshot's weights fit.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyArch {
    pub task: String,
    /// The whole observation (critic, normaliser).
    pub obs_dim: usize,
    /// The leading observations the actor reads (the rest is privileged).
    pub actor_obs_dim: usize,
    pub action_space: ActionSpace,
    pub actor_hidden: Vec<usize>,
    pub critic_hidden: Vec<usize>,
    pub activation: String,
    pub normalize_observations: bool,
    /// Steps per chunk `T` (the learner's `ppo.steps_per_env`).
    pub steps_per_env: usize,
    /// Floats of per-step extras the seat's env reports (the chunks' width).
    pub extras_dim: usize,
}

fn widths(w: &[usize]) -> String {
    w.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

impl PolicyArch {
    /// The architecture of `net` for `task`, trained on chunks of `steps_per_env` steps.
    pub fn new(task: &str, seat: &Seat, net: &NetSpec, steps_per_env: usize) -> Self {
        PolicyArch {
            task: task.to_string(),
            obs_dim: seat.obs_dim,
            actor_obs_dim: seat.actor_obs_dim,
            action_space: seat.action_space.clone(),
            actor_hidden: net.actor_hidden.clone(),
            critic_hidden: net.critic_hidden.clone(),
            activation: net.activation.clone(),
            normalize_observations: net.normalize_observations,
            steps_per_env,
            extras_dim: seat.extras_dim,
        }
    }

    /// A policy of this architecture (weights to be overwritten by
    /// [`apply_snapshot`]; the initial noise is a snapshot tensor too).
    pub fn build(&self) -> Policy {
        let net = NetSpec {
            actor_hidden: self.actor_hidden.clone(),
            critic_hidden: self.critic_hidden.clone(),
            activation: self.activation.clone(),
            normalize_observations: self.normalize_observations,
            init_noise_std: 1.0,
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        Policy::new(&net, &self.seat(), &mut rng)
    }

    /// The seat this architecture acts in.
    pub fn seat(&self) -> Seat {
        Seat::new(&self.task, self.obs_dim, self.action_space.clone())
            .with_actor_obs_dim(self.actor_obs_dim)
            .with_extras_dim(self.extras_dim)
    }

    /// The snapshot metadata entries.
    pub fn to_metadata(&self) -> Vec<(String, String)> {
        let mut m = vec![
            ("task".to_string(), self.task.clone()),
            ("obs_dim".into(), self.obs_dim.to_string()),
            ("actor_obs_dim".into(), self.actor_obs_dim.to_string()),
        ];
        match &self.action_space {
            ActionSpace::Discrete(n) => m.push(("action_space".into(), format!("discrete:{n}"))),
            ActionSpace::Box { low, high } => {
                let list = |v: &[f32]| {
                    v.iter()
                        .map(|x| x.to_string())
                        .collect::<Vec<_>>()
                        .join(",")
                };
                m.push(("action_space".into(), format!("box:{}", low.len())));
                m.push(("action_low".into(), list(low)));
                m.push(("action_high".into(), list(high)));
            }
        }
        // Network outputs: logits per choice or means per action.
        let out = match &self.action_space {
            ActionSpace::Discrete(n) => *n,
            ActionSpace::Box { low, .. } => low.len(),
        };
        m.extend([
            ("actor_hidden".into(), widths(&self.actor_hidden)),
            ("critic_hidden".into(), widths(&self.critic_hidden)),
            ("activation".into(), self.activation.clone()),
            (
                "normalize_observations".into(),
                self.normalize_observations.to_string(),
            ),
            ("steps_per_env".into(), self.steps_per_env.to_string()),
            ("extras_dim".into(), self.extras_dim.to_string()),
            (
                "architecture".into(),
                format!(
                    "mlp actor {}-[{}]-{out} critic {}-[{}]-1 {}",
                    self.actor_obs_dim,
                    widths(&self.actor_hidden),
                    self.obs_dim,
                    widths(&self.critic_hidden),
                    self.activation
                ),
            ),
        ]);
        m
    }

    /// Reads what [`PolicyArch::to_metadata`] wrote.
    pub fn from_snapshot(snap: &PolicySnapshot) -> Result<Self, SnapshotError> {
        let version = snap.version;
        let bad = |key: &str, problem: String| SnapshotError::Metadata {
            version,
            key: key.into(),
            problem,
        };
        let get = |key: &str| {
            meta(snap, key).ok_or_else(|| SnapshotError::Metadata {
                version,
                key: key.into(),
                problem: "missing".into(),
            })
        };
        let int = |key: &str| -> Result<usize, SnapshotError> {
            let v = get(key)?;
            v.parse()
                .map_err(|_| bad(key, format!("`{v}` is not a count")))
        };
        let list = |key: &str| -> Result<Vec<usize>, SnapshotError> {
            let v = get(key)?;
            if v.is_empty() {
                return Ok(Vec::new());
            }
            v.split(',')
                .map(|x| x.parse().map_err(|_| bad(key, format!("`{v}`: bad width"))))
                .collect()
        };
        let floats = |key: &str| -> Result<Vec<f32>, SnapshotError> {
            let v = get(key)?;
            v.split(',')
                .map(|x| {
                    x.parse()
                        .map_err(|_| bad(key, format!("`{v}`: bad number")))
                })
                .collect()
        };
        let space = get("action_space")?;
        let action_space = match space.split_once(':') {
            Some(("discrete", n)) => ActionSpace::Discrete(
                n.parse()
                    .map_err(|_| bad("action_space", format!("`{space}`")))?,
            ),
            Some(("box", _)) => {
                let (low, high) = (floats("action_low")?, floats("action_high")?);
                if low.len() != high.len() || low.is_empty() {
                    return Err(bad("action_high", "bounds of different lengths".into()));
                }
                ActionSpace::Box { low, high }
            }
            _ => return Err(bad("action_space", format!("`{space}`"))),
        };
        let activation = get("activation")?.to_string();
        if !["elu", "tanh", "relu"].contains(&activation.as_str()) {
            return Err(bad("activation", format!("`{activation}`")));
        }
        let normalize_observations = match get("normalize_observations")? {
            "true" => true,
            "false" => false,
            v => return Err(bad("normalize_observations", format!("`{v}`"))),
        };
        let obs_dim = int("obs_dim")?;
        let actor_obs_dim = match meta(snap, "actor_obs_dim") {
            None => obs_dim,
            Some(_) => int("actor_obs_dim")?,
        };
        if actor_obs_dim == 0 || actor_obs_dim > obs_dim {
            return Err(bad(
                "actor_obs_dim",
                format!("{actor_obs_dim} is outside 1..={obs_dim} (obs_dim)"),
            ));
        }
        Ok(PolicyArch {
            task: get("task")?.to_string(),
            obs_dim,
            actor_obs_dim,
            action_space,
            actor_hidden: list("actor_hidden")?,
            critic_hidden: list("critic_hidden")?,
            activation,
            normalize_observations,
            steps_per_env: int("steps_per_env")?,
            extras_dim: match meta(snap, "extras_dim") {
                None => 0,
                Some(_) => int("extras_dim")?,
            },
        })
    }
}

/// The metadata key of the learner's [`TaskSpec`] (its canonical TOML).
pub const TASK_SPEC_KEY: &str = "task_spec";

/// The task spec a learner published with `snap`.
pub fn snapshot_task(snap: &PolicySnapshot) -> Result<TaskSpec, SnapshotError> {
    let text = meta(snap, TASK_SPEC_KEY).ok_or_else(|| SnapshotError::Metadata {
        version: snap.version,
        key: TASK_SPEC_KEY.into(),
        problem: "missing".into(),
    })?;
    TaskSpec::from_toml(text).map_err(|e| SnapshotError::Metadata {
        version: snap.version,
        key: TASK_SPEC_KEY.into(),
        problem: e.to_string(),
    })
}

/// The value of metadata entry `key`.
pub fn meta<'a>(snap: &'a PolicySnapshot, key: &str) -> Option<&'a str> {
    snap.metadata
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.as_str())
}

/// A snapshot tensor: name, shape, values.
pub(crate) type Tensor<'a> = (String, Vec<usize>, &'a [f32]);

/// Every tensor of `nets`, then `norm`'s mean and var as `obs_norm.*`: a
/// snapshot's manifest order.
pub(crate) fn net_tensors<'a>(
    nets: &[&'a Params],
    norm: Option<&'a RunningNorm>,
) -> Vec<Tensor<'a>> {
    let mut out = Vec::new();
    for p in nets {
        for t in p.tensors() {
            out.push((t.name.clone(), t.shape.clone(), p.tensor(t)));
        }
    }
    if let Some(n) = norm {
        out.push(("obs_norm.mean".into(), vec![n.dim()], n.mean()));
        out.push(("obs_norm.var".into(), vec![n.dim()], n.var()));
    }
    out
}

/// The manifest and the weights back to back.
pub(crate) fn pack(tensors: Vec<Tensor<'_>>) -> (Vec<TensorEntry>, Vec<f32>) {
    let mut manifest = Vec::new();
    let mut weights = Vec::new();
    for (name, shape, values) in tensors {
        manifest.push(TensorEntry {
            name,
            shape: shape.iter().map(|&s| s as u32).collect(),
            offset: weights.len() as u64,
        });
        weights.extend_from_slice(values);
    }
    (manifest, weights)
}

/// Writes [`checked_tensors`]' slices (in [`net_tensors`] order) into
/// `nets` and `norm` (with `count`).
pub(crate) fn write_tensors(
    nets: Vec<&mut Params>,
    norm: Option<&mut RunningNorm>,
    slices: Vec<&[f32]>,
    count: u64,
) {
    let mut it = slices.into_iter();
    for p in nets {
        let infos = p.tensors().to_vec();
        for t in infos {
            let src = it.next().expect("one slice per expected tensor");
            p.values_mut()[t.range()].copy_from_slice(src);
        }
    }
    if let Some(n) = norm {
        let (mean, var) = (it.next().expect("mean"), it.next().expect("var"));
        n.set_statistics(mean, var, count);
    }
}

/// The tensors a snapshot of `ac` holds, in manifest order, with their values.
fn tensors(ac: &Policy) -> Vec<Tensor<'_>> {
    net_tensors(
        &[ac.actor.params(), ac.critic.params()],
        ac.obs_norm.as_ref(),
    )
}

/// The snapshot of `ac` as version `version` of learner run `learner_run_id`.
pub fn snapshot_of(
    ac: &Policy,
    arch: &PolicyArch,
    version: u64,
    learner_run_id: u64,
) -> PolicySnapshot {
    let (manifest, weights) = pack(tensors(ac));
    let mut metadata = arch.to_metadata();
    if let Some(n) = &ac.obs_norm {
        metadata.push(("obs_norm.count".into(), n.count().to_string()));
    }
    PolicySnapshot {
        version,
        learner_run_id,
        metadata,
        manifest,
        weights,
    }
}

/// Overwrites `ac`'s actor, critic and normaliser statistics with the
/// snapshot's, after checking that every expected tensor is listed once
/// with the right shape, nothing else is listed, every value is finite and
/// no variance is negative. On error `ac` is unchanged. Optimiser states
/// are not part of a snapshot and stay as they are.
pub fn apply_snapshot(ac: &mut Policy, snap: &PolicySnapshot) -> Result<(), SnapshotError> {
    let expected: Vec<(String, Vec<usize>)> =
        tensors(ac).into_iter().map(|(n, s, _)| (n, s)).collect();
    let slices = checked_tensors(snap, &expected)?;
    let count = match &ac.obs_norm {
        None => 0,
        Some(_) => meta_count(snap, "obs_norm.count")?,
    };
    // Everything checked: write.
    let nets = vec![ac.actor.params_mut(), ac.critic.params_mut()];
    write_tensors(nets, ac.obs_norm.as_mut(), slices, count);
    Ok(())
}

/// The weights of each `expected` (name, shape), in that order, after
/// checking that the snapshot lists every one once with that shape,
/// nothing else, within its weights, every value finite and no
/// `*.var` negative.
pub fn checked_tensors<'a>(
    snap: &'a PolicySnapshot,
    expected: &[(String, Vec<usize>)],
) -> Result<Vec<&'a [f32]>, SnapshotError> {
    let version = snap.version;
    let mut ranges: Vec<Option<std::ops::Range<usize>>> = vec![None; expected.len()];
    for e in &snap.manifest {
        let Some(k) = expected.iter().position(|(n, _)| *n == e.name) else {
            return Err(SnapshotError::Unknown {
                version,
                name: e.name.clone(),
            });
        };
        if ranges[k].is_some() {
            return Err(SnapshotError::Duplicate {
                version,
                name: e.name.clone(),
            });
        }
        let shape = &expected[k].1;
        if e.shape.len() != shape.len() || e.shape.iter().zip(shape).any(|(&a, &b)| a as usize != b)
        {
            return Err(SnapshotError::Shape {
                version,
                name: e.name.clone(),
                expected: shape.clone(),
                found: e.shape.clone(),
            });
        }
        let len: usize = shape.iter().product();
        let start = usize::try_from(e.offset).ok();
        match start.and_then(|s| s.checked_add(len).map(|end| s..end)) {
            Some(r) if r.end <= snap.weights.len() => ranges[k] = Some(r),
            _ => {
                return Err(SnapshotError::OutOfRange {
                    version,
                    name: e.name.clone(),
                    offset: e.offset,
                    len,
                    weights: snap.weights.len(),
                });
            }
        }
    }
    let mut slices = Vec::with_capacity(expected.len());
    for ((name, _), r) in expected.iter().zip(&ranges) {
        let Some(r) = r else {
            return Err(SnapshotError::Missing {
                version,
                name: name.clone(),
            });
        };
        let values = &snap.weights[r.clone()];
        let is_var = name.ends_with(".var");
        if let Some((index, &value)) = values
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite() || (is_var && **v < 0.0))
        {
            return Err(SnapshotError::BadValue {
                version,
                name: name.clone(),
                index,
                value,
            });
        }
        slices.push(values);
    }
    Ok(slices)
}

/// A snapshot metadata count (`obs_norm.count`).
pub fn meta_count(snap: &PolicySnapshot, key: &str) -> Result<u64, SnapshotError> {
    let err = |problem: String| SnapshotError::Metadata {
        version: snap.version,
        key: key.into(),
        problem,
    };
    let v = meta(snap, key).ok_or_else(|| err("missing".into()))?;
    v.parse::<u64>()
        .map_err(|_| err(format!("`{v}` is not a count")))
}

/// Builds the policy a snapshot describes ([`PolicyArch::from_snapshot`])
/// and loads its weights.
pub fn policy_from_snapshot(snap: &PolicySnapshot) -> Result<(Policy, PolicyArch), SnapshotError> {
    let arch = PolicyArch::from_snapshot(snap)?;
    let mut ac = arch.build();
    apply_snapshot(&mut ac, snap)?;
    Ok((ac, arch))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classic::Classic;

    fn policy(task: Classic) -> (Policy, PolicyArch) {
        let net = NetSpec {
            actor_hidden: vec![64, 64],
            critic_hidden: vec![64, 64],
            activation: "tanh".into(),
            normalize_observations: true,
            init_noise_std: 0.7,
        };
        let env = task.env(0, 0);
        let arch = PolicyArch::new("t", &env.seats()[0], &net, 128);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut ac = Policy::new(&net, &env.seats()[0], &mut rng);
        let obs: Vec<f32> = (0..8 * env.obs_dim()).map(|i| i as f32 * 0.37).collect();
        let n = ac.obs_norm.as_mut().unwrap();
        n.observe(faer::MatRef::from_row_major_slice(&obs, 8, env.obs_dim()));
        (ac, arch)
    }

    fn all_values(ac: &Policy) -> Vec<u32> {
        let n = ac.obs_norm.as_ref().unwrap();
        ac.actor
            .params()
            .values()
            .iter()
            .chain(ac.critic.params().values())
            .chain(n.mean())
            .chain(n.var())
            .map(|v| v.to_bits())
            .chain([n.count() as u32])
            .collect()
    }

    #[test]
    fn round_trips_bit_for_bit_for_both_action_spaces() {
        for task in [Classic::CartPole, Classic::Pendulum] {
            let (ac, arch) = policy(task);
            let snap = snapshot_of(&ac, &arch, 7, 99);
            assert_eq!((snap.version, snap.learner_run_id), (7, 99));
            let (back, arch2) = policy_from_snapshot(&snap).unwrap();
            assert_eq!(arch2, arch);
            assert_eq!(all_values(&back), all_values(&ac), "{task:?}");
            let names: Vec<&str> = snap.manifest.iter().map(|e| e.name.as_str()).collect();
            assert!(names.contains(&"critic.0.weight") && names.contains(&"obs_norm.var"));
            assert_eq!(names.contains(&"actor.log_std"), task == Classic::Pendulum);
        }
    }

    #[test]
    fn bad_snapshots_are_refused_and_leave_the_policy_unchanged() {
        let (ac, arch) = policy(Classic::Pendulum);
        let good = snapshot_of(&ac, &arch, 3, 1);
        let (mut target, _) = policy(Classic::Pendulum);
        for v in target.actor.params_mut().values_mut() {
            *v += 1.0;
        }
        let before = all_values(&target);
        let mut cases: Vec<(PolicySnapshot, &str)> = Vec::new();
        let mut s = good.clone();
        s.manifest.remove(0);
        cases.push((s, "missing"));
        let mut s = good.clone();
        s.manifest[1].name = "actor.9.bias".into();
        cases.push((s, "unexpected"));
        let mut s = good.clone();
        s.manifest[0].shape = vec![1, 1];
        cases.push((s, "shape"));
        let mut s = good.clone();
        s.manifest.last_mut().unwrap().offset = u64::MAX - 1;
        cases.push((s, "outside"));
        let mut s = good.clone();
        s.weights[5] = f32::NAN;
        cases.push((s, "non-finite"));
        let mut s = good.clone();
        *s.weights.last_mut().unwrap() = -1.0;
        cases.push((s, "negative"));
        let mut s = good.clone();
        s.metadata.retain(|(k, _)| k != "obs_norm.count");
        cases.push((s, "obs_norm.count"));
        for (s, want) in cases {
            let err = apply_snapshot(&mut target, &s).unwrap_err().to_string();
            assert!(err.contains(want), "{err}");
            assert_eq!(all_values(&target), before, "{err}");
        }
        apply_snapshot(&mut target, &good).unwrap();
        assert_eq!(all_values(&target), all_values(&ac));
    }
}
