//! Online DAgger learns: a student distilled from a teacher that replays
//! the clips (a zero-output tracker policy with the reference offset)
//! matches its labels and keeps the robot on the clips longer after a few
//! thousand steps than at the start, on the job's own evaluation (every
//! training clip from its start, randomisation off, encoder latents).

use rand::SeedableRng;
use striker_learner::distill::{DistillConfig, DistillOptions, Teacher, distill};
use striker_sim::motion::MotionLibrary;
use striker_sim::robot::g1;
use striker_tasks::Env;
use striker_tasks::policy::{NetSpec, Policy};
use striker_tasks::tracker::{TrackerConfig, TrackerEnv};

#[test]
fn dagger_from_a_replaying_teacher_improves_the_students_tracking() {
    let model = g1();
    let lib = MotionLibrary::builtin(&model);
    let tracker = TrackerConfig {
        randomize: false,
        ..TrackerConfig::default()
    };
    let probe = TrackerEnv::new(&model, lib.clone(), tracker.clone(), 0).unwrap();
    let net = NetSpec {
        actor_hidden: vec![16],
        critic_hidden: vec![16],
        activation: "elu".into(),
        normalize_observations: false,
        init_noise_std: 0.5,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut policy = Policy::new(&net, &probe.seats()[0], &mut rng);
    policy.actor.params_mut().values_mut().fill(0.0);
    let teacher = Teacher {
        policy,
        tracker,
        name: "replay".into(),
        digest: "0".into(),
    };
    let config = DistillConfig {
        latent_dim: 8,
        encoder_hidden: vec![64],
        decoder_hidden: vec![128, 64],
        prior_hidden: vec![32],
        num_envs: 4,
        steps_per_env: 16,
        env_threads: 1,
        updates_per_iteration: 8,
        minibatch: 256,
        buffer: 20_000,
        learning_rate: 1e-3,
        ..DistillConfig::default()
    };
    let dir = std::env::temp_dir().join(format!("striker-distill-{}", std::process::id()));
    let opts = DistillOptions {
        run_dir: dir.clone(),
        minutes: 30.0,
        seed: 1,
        eval_every: 1000,
        max_env_steps: Some(60 * 64),
    };
    let s = distill(&model, lib, teacher, &config, &opts, |_| {}).unwrap();
    assert_eq!(s.env_steps, 60 * 64);
    let (a, b) = (&s.first_eval, &s.last_eval);
    eprintln!(
        "MPKPE {:.1} -> {:.1} mm, falls {:.2} -> {:.2}, episode {:.2} -> {:.2} s",
        a.mean_mpkpe_mm,
        b.mean_mpkpe_mm,
        a.fall_rate,
        b.fall_rate,
        a.mean_episode_s,
        b.mean_episode_s
    );
    assert!(
        b.mean_episode_s >= 2.0 * a.mean_episode_s,
        "episodes {} -> {} s",
        a.mean_episode_s,
        b.mean_episode_s
    );
    let csv = std::fs::read_to_string(dir.join("train.csv")).unwrap();
    let recon: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(3).unwrap().parse().unwrap())
        .collect();
    assert!(
        recon[recon.len() - 1] < 0.05 * recon[0],
        "reconstruction {} -> {}",
        recon[0],
        recon[recon.len() - 1]
    );
    for f in [
        "curves.png",
        "eval.csv",
        "checkpoints/latest.safetensors",
        "replays",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
