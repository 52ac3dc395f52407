//! Checkpoint round trip (the next step is bit-identical after reload) and
//! malformed files (errors, never panics).

mod common;

use common::{random_mat, rng};
use faer::Mat;
use striker_nn::{
    Activation, Adam, AdamConfig, Checkpoint, CheckpointError, GaussianPolicy, Mlp, MlpBuilder,
    MlpWorkspace, PolicyWorkspace, RunningNorm,
};

struct Agent {
    policy: GaussianPolicy,
    critic: Mlp,
    actor_opt: Adam,
    critic_opt: Adam,
    norm: RunningNorm,
}

fn fresh(seed: u64) -> Agent {
    let mut r = rng(seed);
    let actor = MlpBuilder::new(5)
        .name("actor")
        .hidden(&[8, 6])
        .activation(Activation::Elu)
        .output(2)
        .build(&mut r);
    let critic = MlpBuilder::new(5)
        .name("critic")
        .hidden(&[8])
        .output(1)
        .build(&mut r);
    let policy = GaussianPolicy::new(actor, 1.0);
    let actor_opt = Adam::new(AdamConfig::adam().with_lr(3e-3), policy.params());
    let critic_opt = Adam::new(AdamConfig::adamw(), &critic.params().clone());
    Agent {
        policy,
        critic,
        actor_opt,
        critic_opt,
        norm: RunningNorm::new(5),
    }
}

/// One update on a fixed batch: normalise obs, policy log-prob loss, value
/// regression, Adam on both.
fn step(a: &mut Agent, k: u64) {
    let mut r = rng(100 + k);
    let mut obs = random_mat(&mut r, 16, 5, 3.0);
    let actions = random_mat(&mut r, 16, 2, 1.0);
    let targets = random_mat(&mut r, 16, 1, 1.0);
    a.norm.forward(obs.as_mut());
    let mut pws = PolicyWorkspace::new();
    a.policy.forward(&mut pws, obs.as_ref());
    a.policy.params_mut().zero_grad();
    a.policy
        .backward(&mut pws, actions.as_ref(), &[-1.0 / 16.0; 16], -0.01);
    a.actor_opt.set_lr(a.actor_opt.lr() * 0.9);
    a.actor_opt.step(a.policy.params_mut());
    let mut cws = MlpWorkspace::new();
    let v = a.critic.forward(&mut cws, obs.as_ref());
    let dv = Mat::from_fn(16, 1, |i, _| 2.0 * (v[(i, 0)] - targets[(i, 0)]) / 16.0);
    a.critic.params_mut().zero_grad();
    a.critic.backward(&mut cws, dv.as_ref());
    a.critic_opt.step(a.critic.params_mut());
}

fn save(a: &Agent) -> Checkpoint {
    let mut ck = Checkpoint::new();
    ck.add_mlp(a.policy.mlp());
    ck.add_mlp(&a.critic);
    ck.add_adam("adam", &a.actor_opt, a.policy.params());
    ck.add_adam("adam", &a.critic_opt, a.critic.params());
    ck.add_norm("obs_norm", &a.norm);
    ck.set_metadata("iteration", "3");
    ck
}

fn load(ck: &Checkpoint, a: &mut Agent) -> Result<(), CheckpointError> {
    // The policy's Params include log_std, so load them whole.
    ck.load_params(a.policy.params_mut())?;
    ck.load_mlp(&mut a.critic)?;
    ck.load_adam("adam", &mut a.actor_opt, a.policy.params())?;
    ck.load_adam("adam", &mut a.critic_opt, a.critic.params())?;
    ck.load_norm("obs_norm", &mut a.norm)
}

#[test]
fn round_trip_gives_a_bit_identical_next_step() {
    let mut a = fresh(1);
    for k in 0..3 {
        step(&mut a, k);
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("agent.safetensors");
    save(&a).save(&path).unwrap();
    let ck = Checkpoint::load(&path).unwrap();
    assert_eq!(ck.metadata("iteration"), Some("3"));
    assert_eq!(ck.metadata("format"), Some("striker-nn"));
    for name in [
        "actor.0.weight",
        "actor.log_std",
        "adam.actor.0.weight.m",
        "adam.critic.step",
        "obs_norm.count",
    ] {
        assert!(ck.names().any(|n| n == name), "{name} missing");
    }
    let mut b = fresh(2); // different initial weights: everything must come from the file
    load(&ck, &mut b).unwrap();
    assert_eq!(b.actor_opt.lr(), a.actor_opt.lr());
    step(&mut a, 3);
    step(&mut b, 3);
    assert_eq!(a.policy.params().values(), b.policy.params().values());
    assert_eq!(a.critic.params().values(), b.critic.params().values());
    assert_eq!(a.actor_opt, b.actor_opt);
    assert_eq!(a.norm, b.norm);
    assert_ne!(
        fresh(1).policy.params().values(),
        a.policy.params().values(),
        "the steps did train"
    );
}

#[test]
fn truncated_and_corrupted_files_are_errors() {
    let bytes = save(&fresh(3)).to_bytes().unwrap();
    for cut in [0, 4, 8, 20, bytes.len() / 2, bytes.len() - 1] {
        let err = Checkpoint::from_bytes(&bytes[..cut], "cut.safetensors").unwrap_err();
        assert!(err.to_string().contains("cut.safetensors"), "{err}");
    }
    let mut flipped = bytes.clone();
    let n = flipped.len();
    flipped[n - 3] ^= 0x40;
    let err = Checkpoint::from_bytes(&flipped, "flip.safetensors").unwrap_err();
    assert!(
        matches!(err, CheckpointError::Metadata { ref key, .. } if key == "data_fnv1a64"),
        "{err}"
    );
    let mut header = bytes.clone();
    header[10] = b'#';
    assert!(Checkpoint::from_bytes(&header, "h.safetensors").is_err());
    let err = Checkpoint::load("/nonexistent/dir/x.safetensors").unwrap_err();
    assert!(matches!(err, CheckpointError::Io { .. }), "{err}");
}

#[test]
fn wrong_shapes_missing_tensors_and_nan_are_named() {
    let ck = save(&fresh(4));
    let mut r = rng(5);
    let mut wide = MlpBuilder::new(5)
        .name("critic")
        .hidden(&[9])
        .output(1)
        .build(&mut r);
    let err = ck.load_params(wide.params_mut()).unwrap_err();
    match &err {
        CheckpointError::Shape {
            tensor,
            expected,
            found,
            ..
        } => {
            assert_eq!(
                (tensor.as_str(), &expected[..], &found[..]),
                ("critic.0.weight", &[9, 5][..], &[8, 5][..])
            );
        }
        e => panic!("expected a shape error, got {e}"),
    }
    assert!(matches!(
        ck.load_mlp(&mut wide),
        Err(CheckpointError::Metadata { .. })
    ));
    let mut other = MlpBuilder::new(5).name("disc").output(1).build(&mut r);
    let err = ck.load_params(other.params_mut()).unwrap_err();
    assert!(
        matches!(err, CheckpointError::Missing { ref tensor, .. } if tensor == "disc.0.weight"),
        "{err}"
    );
    let mut norm = RunningNorm::new(4);
    assert!(matches!(
        ck.load_norm("obs_norm", &mut norm),
        Err(CheckpointError::Shape { .. })
    ));

    let mut bad = fresh(6);
    bad.critic.params_mut().values_mut()[3] = f32::NAN;
    let ck = Checkpoint::from_bytes(&save(&bad).to_bytes().unwrap(), "nan.safetensors").unwrap();
    let before = fresh(7).critic.params().values().to_vec();
    let mut target = fresh(7);
    let err = ck.load_mlp(&mut target.critic).unwrap_err();
    assert!(
        err.to_string().contains("critic.0.weight") && err.to_string().contains("nan.safetensors"),
        "{err}"
    );
    assert_eq!(
        target.critic.params().values(),
        &before[..],
        "a failed load changes nothing"
    );

    // A negative variance cannot be a normaliser's state.
    let mut ck = save(&fresh(8));
    let mut fake = striker_nn::Params::new("obs_norm");
    fake.push("var", &[5], &[1.0, 1.0, -0.5, 1.0, 1.0]);
    ck.add_params(&fake);
    let ck = Checkpoint::from_bytes(&ck.to_bytes().unwrap(), "neg.safetensors").unwrap();
    let err = ck
        .load_norm("obs_norm", &mut RunningNorm::new(5))
        .unwrap_err();
    assert!(
        matches!(err, CheckpointError::Invalid { ref tensor, .. } if tensor == "obs_norm.var"),
        "{err}"
    );
}
