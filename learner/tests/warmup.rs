//! The warmup job end to end on a small budget: both a latent (AMP) and a
//! raw variant write their run folder, and the same seed gives the same
//! curves and the same checkpoint bytes.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use striker_learner::warmup::{Variant, WarmupConfig, WarmupOptions, train};
use striker_sim::robot::g1;
use striker_tasks::boxing::BoxingConfig;
use striker_tasks::latent::LatentModel;

fn latent() -> Arc<LatentModel> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models/latent-d32/checkpoints/latest.safetensors");
    let ck = striker_nn::Checkpoint::load(path).unwrap();
    Arc::new(LatentModel::load(&ck).unwrap())
}

fn run(variant: Variant, dir: PathBuf) -> PathBuf {
    let mut boxing = BoxingConfig::default();
    boxing.arena.bout.max_seconds = 2.0;
    let mut cfg = WarmupConfig::default();
    cfg.ppo.num_envs = 4;
    cfg.ppo.steps_per_env = 16;
    cfg.ppo.env_threads = 2;
    cfg.eval_bouts = 2;
    cfg.amp.minibatch = 32;
    let opts = WarmupOptions {
        run_dir: dir.clone(),
        minutes: 5.0,
        max_env_steps: Some(256),
        seed: 4,
        eval_every: 2,
        latent_source: Some("models/latent-d32".into()),
    };
    let s = train(&g1(), &boxing, &cfg, variant, Some(latent()), &opts, |_| {}).unwrap();
    assert_eq!((s.iterations, s.env_steps), (4, 256));
    assert_eq!(s.last_eval.bouts, 2);
    let (red, blue) = (&s.last_eval.red, &s.last_eval.blue);
    assert_eq!(red.wins + red.draws + red.losses, 2);
    assert_eq!((blue.wins, blue.losses), (red.losses, red.wins));
    dir
}

/// train.csv without the wall-clock columns.
fn curves(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("train.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !["wall_s", "steps_per_s"].contains(&header[i]))
        .collect();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| f[i].to_string()).collect()
        })
        .collect()
}

#[test]
fn a_warmup_run_writes_its_folder_and_repeats_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    for variant in [Variant::Latent, Variant::Raw] {
        let a = run(variant, tmp.path().join(format!("{}-a", variant.name())));
        let b = run(variant, tmp.path().join(format!("{}-b", variant.name())));
        for f in [
            "train.csv",
            "eval.csv",
            "curves.png",
            "checkpoints/latest.safetensors",
        ] {
            assert!(a.join(f).is_file(), "{f}");
        }
        let rows = curves(&a);
        assert_eq!(rows.len(), 4);
        assert_eq!(
            rows,
            curves(&b),
            "{}: same seed, same curves",
            variant.name()
        );
        // Same tensors and metadata (the file's metadata order may differ).
        let ck = |d: &Path| {
            let bytes = std::fs::read(d.join("checkpoints/latest.safetensors")).unwrap();
            striker_nn::Checkpoint::from_bytes(&bytes, "latest").unwrap()
        };
        assert!(ck(&a) == ck(&b), "{}: same checkpoint", variant.name());
        let meta = striker_nn::Checkpoint::load(a.join("checkpoints/latest.safetensors")).unwrap();
        assert_eq!(meta.metadata("warmup.variant"), Some(variant.name()));
        let has_disc = meta.tensor_names().any(|n| n.starts_with("disc."));
        assert_eq!(has_disc, variant.amp());
        // The latent variant's style reward is logged; the raw one has none.
        let style: f64 = rows[3][7].parse().unwrap();
        assert_eq!(style > 0.0, variant.amp(), "style {style}");
    }
}
