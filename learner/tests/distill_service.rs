//! Online DAgger through the learner core and the actors' worker (no
//! transport): the `distill` task's envs run the committed teacher
//! (`models/tracker`) on the actor side, chunks carry its labels, the
//! learner trains the student and broadcasts latent snapshots.

use std::path::{Path, PathBuf};
use striker_actor::RolloutWorker;
use striker_learner::distill::DistillConfig;
use striker_learner::service::{LearnerCore, LearnerServiceConfig, UpdateReport};
use striker_sim::arena::EngineKind;
use striker_tasks::TaskRegistry;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The `distill` task table for the committed teacher (its checkpoint at
/// `checkpoint`), on rapier.
fn task_config(checkpoint: &Path) -> toml::Table {
    let text = std::fs::read_to_string(repo().join("models/tracker/config.toml")).unwrap();
    let cfg: toml::Table = toml::from_str(&text).unwrap();
    // The teacher's tracker runs on its `[arena]` (as `Config::tracker_config`).
    let mut tracker = cfg["tracker"].as_table().unwrap().clone();
    let mut arena = cfg["arena"].as_table().unwrap().clone();
    arena.insert("engine".into(), "rapier".into());
    tracker.insert("arena".into(), arena.into());
    let ppo = cfg["ppo"].as_table().unwrap();
    let mut teacher = toml::Table::new();
    teacher.insert("checkpoint".into(), checkpoint.display().to_string().into());
    for key in [
        "actor_hidden",
        "critic_hidden",
        "activation",
        "normalize_observations",
    ] {
        teacher.insert(key.into(), ppo[key].clone());
    }
    let mut tracking = toml::Table::new();
    tracking.insert("clip_seconds".into(), 10.0.into());
    tracking.insert("tracker".into(), tracker.into());
    let mut t = toml::Table::new();
    t.insert("tracking".into(), tracking.into());
    t.insert("teacher".into(), teacher.into());
    t
}

fn teacher_file() -> PathBuf {
    repo().join("models/tracker/checkpoints/latest.safetensors")
}

fn config(forcing: usize) -> LearnerServiceConfig {
    LearnerServiceConfig {
        task: "distill".into(),
        task_config: task_config(&teacher_file()),
        engine: EngineKind::Rapier,
        seed: 3,
        distill: DistillConfig {
            num_envs: 4,
            steps_per_env: 16,
            encoder_hidden: vec![128, 64],
            decoder_hidden: vec![128, 64],
            prior_hidden: vec![64],
            updates_per_iteration: 8,
            minibatch: 256,
            buffer: 20_000,
            learning_rate: 1e-3,
            teacher_forcing_iterations: forcing,
            ..DistillConfig::default()
        },
        ..LearnerServiceConfig::default()
    }
}

/// Two actors of two envs each; `updates` updates; the reports.
fn train(core: &mut LearnerCore, updates: usize) -> (Vec<UpdateReport>, Vec<RolloutWorker>) {
    let mut workers: Vec<RolloutWorker> = (0..2)
        .map(|a| RolloutWorker::new(core.envs(), "distill", a, 50 + a as u64, 2, 1, 9))
        .collect();
    let mut reports = Vec::new();
    while reports.len() < updates {
        let snap = core.snapshot();
        for w in &mut workers {
            w.set_policy(&snap).unwrap();
            let chunk = w.collect_chunk().unwrap().clone();
            core.offer(chunk, Some(w.actor_id)).unwrap();
        }
        reports.push(
            core.update()
                .unwrap()
                .expect("two chunks of two envs make the batch"),
        );
    }
    (reports, workers)
}

#[test]
fn dagger_through_the_learner_core_imitates_the_teacher_the_actors_run() {
    let mut core = LearnerCore::new(config(1), 1).unwrap();
    let snap = core.snapshot();
    assert!(striker_tasks::latent::is_latent(&snap));
    let (reports, workers) = train(&mut core, 30);
    // The first iteration is teacher-forced: the actors played the labels.
    let d: Vec<_> = reports.iter().map(|r| r.distill.unwrap()).collect();
    let first = d[1].on_policy_error;
    let last = d
        .iter()
        .rev()
        .take(5)
        .map(|x| x.on_policy_error)
        .sum::<f64>()
        / 5.0;
    eprintln!(
        "on-policy error {:.2} -> {:.3}; reconstruction {:.2} -> {:.3}; buffer {}",
        first, last, d[0].recon, d[29].recon, d[29].buffer
    );
    // The learner's own measure on states the student visited, taken
    // before it learnt from them.
    assert!(last < first / 5.0, "on-policy error {first} -> {last}");
    assert_eq!(d[29].buffer, 30 * 4 * 16);
    assert_eq!(core.version(), 30);
    let a = core.accounting();
    assert_eq!(a.applied, 60);
    let w = &workers[0];
    assert_eq!(w.policy_version(), Some(29));
    // Checkpoint and resume: the same student and snapshot.
    let ck = core.save();
    let resumed = LearnerCore::load(config(1), &ck).unwrap();
    assert_eq!(resumed.snapshot(), core.snapshot());
}

#[test]
fn a_teacher_forced_snapshot_makes_the_actors_play_the_labels() {
    let mut core = LearnerCore::new(config(1), 1).unwrap();
    let snap = core.snapshot();
    let mut w = RolloutWorker::new(core.envs(), "distill", 0, 7, 2, 1, 9);
    w.set_policy(&snap).unwrap();
    let c = w.collect_chunk().unwrap();
    let (width, a) = (c.obs_dim as usize, c.action_dim as usize);
    assert_eq!((c.dist_dim, c.log_std.len()), (0, 0));
    for (row, act) in c.obs.chunks(width).zip(c.actions.chunks(a)) {
        assert_eq!(&row[width - a..], act);
    }
    core.offer(c.clone(), Some(0)).unwrap();
    // After one iteration the student acts: its actions are not the labels.
    let mut w2 = RolloutWorker::new(core.envs(), "distill", 1, 8, 2, 1, 9);
    w2.set_policy(&snap).unwrap();
    core.offer(w2.collect_chunk().unwrap().clone(), Some(1))
        .unwrap();
    core.update().unwrap().unwrap();
    w.set_policy(&core.snapshot()).unwrap();
    let c = w.collect_chunk().unwrap();
    let differs = c
        .obs
        .chunks(width)
        .zip(c.actions.chunks(a))
        .any(|(row, act)| &row[width - a..] != act);
    assert!(differs);
}

#[test]
fn an_actor_with_another_teacher_file_refuses_the_spec() {
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("teacher.safetensors");
    std::fs::copy(teacher_file(), &copy).unwrap();
    let registry = TaskRegistry::builtin();
    let spec = registry
        .spec("distill", &task_config(&copy), EngineKind::Rapier)
        .unwrap();
    registry.build(&spec).unwrap();
    let mut bytes = std::fs::read(&copy).unwrap();
    let n = bytes.len();
    bytes[n - 3] ^= 0x40;
    std::fs::write(&copy, &bytes).unwrap();
    let err = registry
        .build(&spec)
        .err()
        .expect("a changed teacher")
        .to_string();
    assert!(err.contains("teacher.digest"), "{err}");
    std::fs::remove_file(&copy).unwrap();
    let err = registry.build(&spec).err().expect("no teacher").to_string();
    assert!(err.contains("teacher.checkpoint"), "{err}");
}
