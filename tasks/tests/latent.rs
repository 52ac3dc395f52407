//! The latent model's checkpoint and manifest, the `LatentPolicy` seam,
//! and the teacher-labelled tracker's action conversion.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use striker_nn::Checkpoint;
use striker_sim::motion::MotionLibrary;
use striker_sim::robot::g1;
use striker_tasks::Env;
use striker_tasks::latent::{LatentManifest, LatentModel, LatentPolicy, TeacherLabelled};
use striker_tasks::policy::{NetSpec, Policy};
use striker_tasks::tracker::{ActionOffset, TrackerConfig, TrackerEnv};

fn manifest() -> LatentManifest {
    LatentManifest {
        latent_dim: 8,
        obs_dim: 207,
        prop_dim: 93,
        action_dim: 29,
        encoder_hidden: vec![32],
        decoder_hidden: vec![32, 16],
        prior_hidden: vec![16],
        activation: "elu".into(),
        action_scale: 0.25,
        teacher: "test".into(),
        teacher_digest: "0".into(),
    }
}

#[test]
fn a_latent_model_round_trips_through_its_checkpoint_and_refuses_bad_manifests() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut m = LatentModel::new(manifest(), &mut rng);
    let obs: Vec<f32> = (0..4 * 207).map(|i| (i as f32 * 0.13).sin()).collect();
    m.obs_norm
        .observe(faer::MatRef::from_row_major_slice(&obs, 4, 207));
    let mut ck = Checkpoint::new();
    m.save(&mut ck);
    let dir = std::env::temp_dir().join(format!("striker-latent-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("m.safetensors");
    ck.save(&path).unwrap();
    let back = LatentModel::load(&Checkpoint::load(&path).unwrap()).unwrap();
    assert_eq!(back.manifest, m.manifest);
    let (mut a, mut b) = (vec![0.0; 4 * 29], vec![0.0; 4 * 29]);
    let mut ws = Default::default();
    m.act_encoded(&mut ws, &obs, 207, &mut a);
    back.act_encoded(&mut ws, &obs, 207, &mut b);
    assert_eq!(a, b, "same actions after the round trip");
    for (key, bad) in [("latent_dim", 0usize), ("prop_dim", 208)] {
        let mut man = manifest();
        match key {
            "latent_dim" => man.latent_dim = bad,
            _ => man.prop_dim = bad,
        }
        let mut ck = Checkpoint::new();
        LatentModel {
            manifest: man,
            ..m.clone()
        }
        .save(&mut ck);
        let e = LatentModel::load(&ck).unwrap_err().to_string();
        assert!(e.contains(key), "{e}");
    }
    assert!(
        LatentModel::load(&Checkpoint::new())
            .unwrap_err()
            .to_string()
            .contains("manifest")
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_decoder_sees_only_the_direction_of_z_and_the_residual_adds_to_a_prior_sample() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let m = Arc::new(LatentModel::new(manifest(), &mut rng));
    let mut p = LatentPolicy::new(m);
    let s: Vec<f32> = (0..2 * 93).map(|i| (i as f32 * 0.07).cos()).collect();
    let z: Vec<f32> = (0..16).map(|i| (i as f32 * 0.31).sin() + 0.1).collect();
    let z3: Vec<f32> = z.iter().map(|x| 3.0 * x).collect();
    let (mut a, mut b) = (vec![0.0; 58], vec![0.0; 58]);
    p.decode(&s, &z, &mut a);
    p.decode(&s, &z3, &mut b);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-5, "{x} vs {y}");
    }
    // ε = 0, Δz = 0: the prior's mean; Δz shifts it.
    let (mut mean, mut log_std) = (vec![0.0; 16], vec![0.0; 16]);
    p.prior(&s, &mut mean, &mut log_std);
    let mut zr = vec![0.0; 16];
    p.residual_latent(&s, &[0.0; 16], &[], &mut zr);
    assert_eq!(zr, mean);
    let dz = vec![0.5; 16];
    p.residual_latent(&s, &[0.0; 16], &dz, &mut zr);
    for k in 0..16 {
        assert!((zr[k] - mean[k] - 0.5).abs() < 1e-6);
    }
}

/// A teacher that always outputs zero: in the reference-offset tracker it
/// replays the clip.
fn replaying_teacher(env: &TrackerEnv) -> Policy {
    let net = NetSpec {
        actor_hidden: vec![16],
        critic_hidden: vec![16],
        activation: "elu".into(),
        normalize_observations: false,
        init_noise_std: 0.5,
    };
    let mut p = Policy::new(&net, &env.seats()[0], &mut ChaCha8Rng::seed_from_u64(3));
    p.actor.params_mut().values_mut().fill(0.0);
    p
}

#[test]
fn labels_are_the_teachers_joint_targets_as_default_offset_actions() {
    let model = g1();
    let lib = Arc::new(MotionLibrary::builtin(&model));
    let config = TrackerConfig {
        randomize: false,
        ..TrackerConfig::default()
    };
    let mut reference = TrackerEnv::new(&model, lib.clone(), config.clone(), 5).unwrap();
    let teacher = Arc::new(replaying_teacher(&reference));
    let mut labelled = TeacherLabelled::new(&model, lib, &config, teacher, 5).unwrap();
    assert_eq!(labelled.seats()[0].actor_obs_dim, reference.actor_obs_dim());
    assert_eq!(labelled.obs_dim(), reference.obs_dim() + 29);
    let (mut ro, mut lo) = (
        vec![0.0; reference.obs_dim()],
        vec![0.0; labelled.obs_dim()],
    );
    reference.reset(&mut ro);
    labelled.reset(&mut lo);
    assert_eq!(labelled.tracker().clip_index(), reference.clip_index());
    let k = labelled.label_offset();
    for step in 0..60 {
        // The label: (q_ref − q_default) / scale, the targets of the replay.
        let q_ref = &labelled.tracker().reference_frame().joints;
        let q_d = labelled.tracker().default_joint_pos();
        for j in 0..29 {
            let want = ((q_ref[j] - q_d[j]) / 0.25) as f32;
            assert!((lo[k + j] - want).abs() < 1e-4, "step {step} joint {j}");
        }
        let label = lo[k..].to_vec();
        let a = reference.step_one(&[0.0; 29], &mut ro);
        labelled.step(&label, &mut lo, &mut [Default::default()]);
        let (ma, mb) = (reference.mpkpe_mm()[0], labelled.tracker().mpkpe_mm()[0]);
        assert!((ma - mb).abs() < 1.0, "step {step}: MPKPE {ma} vs {mb} mm");
        if a.done() {
            break;
        }
    }
    assert_eq!(
        TeacherLabelled::new(
            &model,
            MotionLibrary::builtin(&model),
            &TrackerConfig {
                action_offset: ActionOffset::Default,
                ..config
            },
            Arc::new(replaying_teacher(&reference)),
            0
        )
        .err()
        .map(|e| e.to_string().contains("reference")),
        Some(true)
    );
}
