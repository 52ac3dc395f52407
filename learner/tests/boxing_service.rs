//! The boxing task through the learner core and the actors' worker: chunks
//! carry each step's AMP transition, the learner shapes the style reward
//! from them and trains its discriminator; a learner asked for AMP on a
//! task without AMP transitions is refused.

use striker_actor::RolloutWorker;
use striker_learner::amp::AmpConfig;
use striker_learner::service::{LearnerCore, LearnerServiceConfig, task_preset};

fn config(amp: Option<AmpConfig>) -> LearnerServiceConfig {
    let mut ppo = task_preset("boxing").unwrap();
    (ppo.num_envs, ppo.steps_per_env) = (4, 16);
    LearnerServiceConfig {
        task: "boxing".into(),
        ppo,
        seed: 5,
        amp,
        ..LearnerServiceConfig::default()
    }
}

#[test]
fn the_learner_shapes_a_style_reward_from_the_chunks_amp_transitions() {
    let amp = AmpConfig {
        minibatch: 64,
        ..AmpConfig::default()
    };
    let mut core = LearnerCore::new(config(Some(amp)), 1).unwrap();
    let mut workers: Vec<RolloutWorker> = (0..2)
        .map(|a| RolloutWorker::new(core.envs(), "boxing", a, 10 + a as u64, 2, 1, 3))
        .collect();
    let mut logs = Vec::new();
    for _ in 0..6 {
        let snap = core.snapshot();
        for w in &mut workers {
            w.set_policy(&snap).unwrap();
            let c = w.collect_chunk().unwrap().clone();
            assert_eq!(c.extras_dim, 154);
            assert_eq!(c.extras.len(), 154 * c.samples());
            core.offer(c, Some(w.actor_id)).unwrap();
        }
        let r = core.update().unwrap().unwrap();
        logs.push(r.amp.expect("an AMP learner reports its discriminator"));
    }
    let (first, last) = (logs[0], logs[5]);
    eprintln!(
        "style {:.3} -> {:.3}, accuracy {:.3} -> {:.3}",
        first.style_reward, last.style_reward, first.disc_accuracy, last.disc_accuracy
    );
    assert!(logs.iter().all(|l| (0.0..=1.0).contains(&l.style_reward)));
    // The discriminator learns to tell the robot from the clips.
    assert!(last.disc_accuracy > 0.6, "{logs:?}");
    // Checkpoint and resume: the discriminator comes back too.
    let ck = core.save();
    assert!(ck.tensor_names().any(|n| n.starts_with("disc.")));
    let amp = AmpConfig {
        minibatch: 64,
        ..AmpConfig::default()
    };
    LearnerCore::load(config(Some(amp)), &ck).unwrap();
}

#[test]
fn amp_on_a_task_without_amp_transitions_is_refused() {
    let cfg = LearnerServiceConfig {
        amp: Some(AmpConfig::default()),
        ..LearnerServiceConfig::default()
    };
    let err = LearnerCore::new(cfg, 1)
        .err()
        .expect("cartpole has no AMP transitions")
        .to_string();
    assert!(err.contains("amp") && err.contains("cartpole"), "{err}");
}
