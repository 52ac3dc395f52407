//! The exported graph against the training code's own forward pass and
//! against tract-onnx, an independent ONNX engine: every output within
//! 1e-5, on random observations and on observations recorded in the task;
//! and files that are not what the exporter writes are refused by name.

mod common;

use common::*;
use striker_deploy::onnx::{decode, encode};
use striker_deploy::tract::TractPolicy;
use striker_deploy::{DeployPolicy, DeployWorkspace, ImportError};
use striker_tasks::Env;
use striker_tasks::latent::LatentPolicy;

const TOL: f32 = 1e-5;

/// Our forward pass on `obs` rows (and `reference` rows when the graph takes them).
fn ours(p: &DeployPolicy, obs: &[f32], reference: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let b = obs.len() / p.obs_dim();
    let (mut a, mut t) = (vec![0.0; b * 29], vec![0.0; b * 29]);
    p.forward(
        &mut DeployWorkspace::default(),
        obs,
        reference,
        &mut a,
        &mut t,
    );
    (a, t)
}

/// tract on the file's bytes.
fn tract(p: &DeployPolicy, bytes: &[u8], obs: &[f32], reference: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let b = obs.len() / p.obs_dim();
    let mut widths = vec![p.obs_dim()];
    let mut inputs = vec![obs];
    if p.takes_reference() {
        widths.push(29);
        inputs.push(reference);
    }
    TractPolicy::new(bytes, &widths, b)
        .unwrap()
        .run(&inputs)
        .unwrap()
}

/// The tracker's observations along a rollout of its own policy.
fn recorded_tracker_obs(
    policy: &striker_tasks::policy::Policy,
    env: &mut striker_tasks::tracker::TrackerEnv,
    steps: usize,
) -> Vec<f32> {
    let mut obs = vec![0.0; env.obs_dim()];
    env.reset(&mut obs);
    let mut ws = Default::default();
    let mut rows = Vec::new();
    let mut a = vec![0.0; 29];
    for _ in 0..steps {
        rows.extend_from_slice(&obs[..env.actor_obs_dim()]);
        policy.act_deterministic(&mut ws, &obs, &mut a);
        let s = env.step_one(&a, &mut obs);
        if s.terminated || s.truncated {
            env.reset(&mut obs);
        }
    }
    rows
}

#[test]
fn tracker_export_agrees_with_the_policy_and_with_tract() {
    let (d, policy, mut env) = tracker_deploy(3);
    assert_eq!(d.obs_dim(), 207);
    let bytes = d.to_onnx_bytes();
    let recorded = recorded_tracker_obs(&policy, &mut env, 40);
    for (what, obs) in [("random", random_rows(64, 207, 1)), ("recorded", recorded)] {
        let b = obs.len() / 207;
        let reference = random_rows(b, 29, 2);
        let (a, t) = ours(&d, &obs, &reference);
        // The training code's own deterministic action, clipped as the env clips it.
        let mut full = Vec::new();
        for row in obs.chunks(207) {
            full.extend_from_slice(row);
            full.extend(std::iter::repeat_n(0.0, policy.obs_dim() - 207));
        }
        let mut want = vec![0.0; b * 29];
        policy.act_deterministic(&mut Default::default(), &full, &mut want);
        want.iter_mut().for_each(|v| *v = v.clamp(-100.0, 100.0));
        assert!(max_abs_diff(&a, &want) <= TOL, "{what}: ours vs the policy");
        for i in 0..b * 29 {
            let expect = reference[i] + 0.25 * a[i];
            assert!(
                (t[i] - expect).abs() <= TOL,
                "{what}: targets = ref + 0.25 a"
            );
        }
        let (ta, tt) = tract(&d, &bytes, &obs, &reference);
        let (ea, et) = (max_abs_diff(&a, &ta), max_abs_diff(&t, &tt));
        println!("tracker {what}: tract vs ours: action {ea:.2e}, targets {et:.2e}");
        assert!(ea <= TOL && et <= TOL, "{what}: tract disagrees: {ea} {et}");
    }
    // Read back: the same policy, bit for bit.
    let back = DeployPolicy::from_onnx(&bytes).unwrap();
    let obs = random_rows(8, 207, 5);
    let reference = random_rows(8, 29, 6);
    assert_eq!(ours(&back, &obs, &reference), ours(&d, &obs, &reference));
    assert_eq!(back.to_onnx_bytes(), bytes);
}

#[test]
fn latent_boxer_export_composes_residual_prior_and_decoder() {
    let (d, policy, model) = latent_boxer(7);
    assert_eq!((d.obs_dim(), d.meta.latent_dim), (113, Some(32)));
    let bytes = d.to_onnx_bytes();
    let obs = random_rows(32, 113, 8);
    let (a, t) = ours(&d, &obs, &[]);
    // The boxing env's own path: Δz clipped, z = μ_P(s) + Δz, D(s, z/‖z‖).
    let mut lp = LatentPolicy::new(model.clone());
    let mut dz = vec![0.0; 32 * 32];
    policy.act_deterministic(&mut Default::default(), &obs, &mut dz);
    dz.iter_mut().for_each(|v| *v = v.clamp(-1.0, 1.0));
    let s: Vec<f32> = obs.chunks(113).flat_map(|r| r[..93].to_vec()).collect();
    let mut z = vec![0.0; 32 * 32];
    lp.residual_latent(&s, &vec![0.0; 32 * 32], &dz, &mut z);
    let mut want = vec![0.0; 32 * 29];
    lp.decode(&s, &z, &mut want);
    let err = max_abs_diff(&a, &want);
    println!("latent boxer: ours vs the env's path {err:.2e}");
    assert!(err <= TOL);
    let q0 = &d.meta.default_joint_pos;
    for (i, v) in t.iter().enumerate() {
        assert!((v - (q0[i % 29] as f32 + 0.25 * a[i])).abs() <= TOL);
    }
    let (ta, tt) = tract(&d, &bytes, &obs, &[]);
    let (ea, et) = (max_abs_diff(&a, &ta), max_abs_diff(&t, &tt));
    println!("latent boxer: tract vs ours: action {ea:.2e}, targets {et:.2e}");
    assert!(ea <= TOL && et <= TOL);
    let back = DeployPolicy::from_onnx(&bytes).unwrap();
    assert_eq!(ours(&back, &obs, &[]), (a, t));
}

#[test]
fn raw_boxer_export_agrees_with_tract() {
    let (d, _) = raw_boxer(9);
    let bytes = d.to_onnx_bytes();
    let obs = random_rows(16, 113, 10);
    let (a, t) = ours(&d, &obs, &[]);
    let (ta, tt) = tract(&d, &bytes, &obs, &[]);
    assert!(max_abs_diff(&a, &ta) <= TOL && max_abs_diff(&t, &tt) <= TOL);
}

#[test]
fn files_that_are_not_the_exporters_are_refused_by_name() {
    let (d, _) = raw_boxer(11);
    let bytes = d.to_onnx_bytes();
    let edit = |f: &dyn Fn(&mut striker_deploy::onnx::ModelProto)| {
        let mut m = decode(&bytes).unwrap();
        f(&mut m);
        DeployPolicy::from_onnx(&encode(&m)).expect_err("refused")
    };
    // Truncated.
    let e = DeployPolicy::from_onnx(&bytes[..bytes.len() / 2])
        .err()
        .unwrap();
    assert!(matches!(e, ImportError::Decode(_)), "{e}");
    // An operator changed.
    let e = edit(&|m| {
        let g = m.graph.as_mut().unwrap();
        let n = g.node.iter_mut().find(|n| n.op_type == "Elu").unwrap();
        n.op_type = "Relu".into();
    });
    assert!(matches!(e, ImportError::GraphMismatch), "{e}");
    // A NaN weight.
    let e = edit(&|m| {
        let g = m.graph.as_mut().unwrap();
        let t = g
            .initializer
            .iter_mut()
            .find(|t| t.name == "actor.0.weight")
            .unwrap();
        t.raw_data[..4].copy_from_slice(&f32::NAN.to_le_bytes());
    });
    assert!(
        matches!(e, ImportError::NonFinite(ref n) if n == "actor.0.weight"),
        "{e}"
    );
    // A weight tensor cut short.
    let e = edit(&|m| {
        let g = m.graph.as_mut().unwrap();
        let t = g
            .initializer
            .iter_mut()
            .find(|t| t.name == "actor.2.bias")
            .unwrap();
        t.raw_data.truncate(8);
    });
    assert!(matches!(e, ImportError::Shape { .. }), "{e}");
    // No metadata; another format; absurd sizes (refused before allocating).
    let e = edit(&|m| m.metadata_props.clear());
    assert!(matches!(e, ImportError::NoMeta), "{e}");
    let meta_edit = |f: &dyn Fn(&mut serde_json::Value)| {
        edit(&|m| {
            let e = &mut m.metadata_props[0];
            let mut v: serde_json::Value = serde_json::from_str(&e.value).unwrap();
            f(&mut v);
            e.value = v.to_string();
        })
    };
    let e = meta_edit(&|v| v["format"] = 2.into());
    assert!(matches!(e, ImportError::Format { got: 2 }), "{e}");
    let e = meta_edit(&|v| v["nets"][0]["dims"][1] = 1_000_000_000u64.into());
    assert!(matches!(e, ImportError::Meta(_)), "{e}");
    // A metadata value changed but not the graph it describes.
    let e = meta_edit(&|v| v["action_scale"] = 0.5.into());
    assert!(matches!(e, ImportError::GraphMismatch), "{e}");
}
