//! The boxing bout task with scripted seats: a known punch pays the
//! attacker's hit term and the defender's hit-taken term, a knockdown
//! gives both seats the right outcome, swapping corners swaps the per-seat
//! results, and a latent corner acts through the committed decoder.

use std::sync::Arc;
use striker_sim::robot::g1;
use striker_tasks::Env;
use striker_tasks::boxing::{BoxingConfig, BoxingEnv, Corner, Terms};
use striker_tasks::{Step, latent::LatentModel};

/// Fixed spawn: `d` m apart, facing each other.
fn config(d: f64) -> BoxingConfig {
    BoxingConfig {
        spawn_distance: [d, d],
        spawn_heading_deg: 0.0,
        ..BoxingConfig::default()
    }
}

/// The left jab of the arena tests, as a `Scripted` action (raw units).
fn punch(env: &BoxingEnv, amount: f64) -> Vec<f32> {
    let a = env.arena();
    let m = a.model();
    let default = a.default_joint_pos();
    let mut q = default.to_vec();
    for (name, value) in [
        ("left_shoulder_pitch_joint", -2.0),
        ("left_shoulder_roll_joint", 0.0),
        ("left_elbow_joint", 1.5),
        ("waist_pitch_joint", 0.5),
    ] {
        let j = m.joint_index(name).unwrap();
        q[j] += amount * (value - q[j]);
    }
    let s = env.config().action_scale;
    q.iter()
        .zip(default)
        .map(|(q, d)| ((q - d) / s) as f32)
        .collect()
}

struct Bout {
    rewards: [f64; 2],
    episode: [Terms; 2],
    steps: usize,
    last: [Step; 2],
}

/// Runs until the bout ends or `max` steps; `act(env, step)` gives both
/// seats' actions.
fn bout(
    env: &mut BoxingEnv,
    max: usize,
    mut act: impl FnMut(&BoxingEnv, usize) -> Vec<f32>,
) -> Bout {
    let mut obs = vec![0.0; env.obs_dim()];
    env.reset(&mut obs);
    let mut steps = [Step::default(); 2];
    let mut rewards = [0.0; 2];
    let mut n = 0;
    while n < max {
        let a = act(env, n);
        env.step(&a, &mut obs, &mut steps);
        n += 1;
        for r in 0..2 {
            rewards[r] += steps[r].reward as f64;
            let w = env.terms(r).weighted(&env.config().reward);
            assert!(
                (steps[r].reward as f64 - w).abs() < 1e-4,
                "reward = Σ w·term"
            );
        }
        assert!(obs.iter().all(|x| x.is_finite()));
        if steps[0].done() {
            assert!(steps[1].done(), "the episode ends for both seats");
            break;
        }
    }
    Bout {
        rewards,
        episode: [*env.episode_terms(0), *env.episode_terms(1)],
        steps: n,
        last: steps,
    }
}

#[test]
fn a_scripted_jab_pays_the_hit_and_charges_the_hit_taken() {
    let mut env =
        BoxingEnv::new(&g1(), config(0.65), [Corner::Scripted, Corner::Standing], 1).unwrap();
    assert_eq!(env.seats()[0].obs_dim, 113);
    let mut first_hit = None;
    let b = bout(&mut env, 40, |e, t| {
        if first_hit.is_none() && e.terms(0).hits > 0.0 {
            first_hit = Some((t, *e.terms(0), *e.terms(1)));
        }
        let mut a = punch(e, (t as f64 / 10.0).min(1.0));
        a.extend(vec![0.0; 29]);
        a
    });
    let (_, red, blue) = first_hit.expect("the jab from 0.65 m lands");
    assert_eq!(red.hits, blue.hits_taken);
    assert_eq!((red.hits_taken, blue.hits), (0.0, 0.0));
    assert!(b.episode[0].hits >= 1.0 && b.episode[0].hits == b.episode[1].hits_taken);
    assert!(
        b.episode[0].strike > b.episode[1].strike,
        "red's fist got close"
    );
    let hits = env.arena().metrics(0).hits as f64;
    assert_eq!(b.episode[0].hits, hits, "the arena's own count");
    assert!(b.rewards[0] > b.rewards[1]);
}

/// Blue thrashes with extreme raw targets until it falls; red stands.
/// `every_fall`: every fall a knockdown (no hit needed before it).
fn knockdown(corners: [Corner; 2], thrasher: usize, every_fall: bool) -> Bout {
    let mut cfg = config(1.2);
    if every_fall {
        cfg.arena.bout.knockdown_window_s = -1.0;
    }
    let mut env = BoxingEnv::new(&g1(), cfg, corners, 4).unwrap();
    bout(&mut env, 1000, |_, t| {
        let wild: Vec<f32> = (0..29)
            .map(|j| if (j + t / 10) % 2 == 0 { 8.0 } else { -8.0 })
            .collect();
        let rest = vec![0.0; 29];
        if thrasher == 1 {
            [rest, wild].concat()
        } else {
            [wild, rest].concat()
        }
    })
}

#[test]
fn a_knockdown_ends_the_bout_for_both_with_opposite_outcomes() {
    let b = knockdown([Corner::Standing, Corner::Raw], 1, true);
    assert!(b.steps < 1000, "the thrashing robot goes down");
    assert!(b.last[0].terminated && b.last[1].terminated);
    assert!(!b.last[0].truncated);
    assert_eq!((b.episode[0].outcome, b.episode[1].outcome), (1.0, -1.0));
    assert_eq!((b.episode[0].fall, b.episode[1].fall), (0.0, 1.0));
    // Under the default rules an unhit fall ends the bout as a draw; the
    // faller still pays its fall term.
    let d = knockdown([Corner::Standing, Corner::Raw], 1, false);
    assert_eq!(d.steps, b.steps);
    assert!(d.last[0].terminated && d.last[1].terminated);
    assert_eq!((d.episode[0].outcome, d.episode[1].outcome), (0.0, 0.0));
    assert_eq!((d.episode[0].fall, d.episode[1].fall), (0.0, 1.0));
}

/// The discrete results (outcome, falls, hits) swap exactly; the shaped
/// rewards within 5 %: the physics is not bit-symmetric under the 180°
/// turn that maps one corner onto the other (the solver visits robot 0
/// first; the blue spawn's quaternion is rounded).
#[test]
fn swapping_corners_swaps_the_per_seat_results() {
    let a = knockdown([Corner::Standing, Corner::Raw], 1, true);
    let b = knockdown([Corner::Raw, Corner::Standing], 0, true);
    eprintln!(
        "steps {} vs {}; rewards {:?} vs {:?}",
        a.steps, b.steps, a.rewards, b.rewards
    );
    assert_eq!(a.steps, b.steps);
    for r in 0..2 {
        let (x, y) = (&a.episode[r], &b.episode[1 - r]);
        assert_eq!(
            (x.outcome, x.fall, x.hits, x.hits_taken),
            (y.outcome, y.fall, y.hits, y.hits_taken)
        );
        assert!((a.rewards[r] - b.rewards[1 - r]).abs() < 0.05 * a.rewards[r].abs().max(1.0));
    }
}

#[test]
fn the_clock_truncates_a_draw() {
    let mut cfg = config(1.5);
    cfg.arena.bout.max_seconds = 1.0;
    let mut env = BoxingEnv::new(&g1(), cfg, [Corner::Standing, Corner::Standing], 2).unwrap();
    let b = bout(&mut env, 100, |_, _| vec![0.0; 58]);
    assert_eq!(b.steps, 50);
    assert!(b.last[0].truncated && !b.last[0].terminated);
    assert_eq!((b.episode[0].outcome, b.episode[1].outcome), (0.0, 0.0));
}

#[test]
fn a_latent_corner_acts_through_the_committed_decoder() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../models/latent-d32/checkpoints/latest.safetensors"
    );
    let ck = striker_nn::Checkpoint::load(path).unwrap();
    let model = Arc::new(LatentModel::load(&ck).unwrap());
    let mut env = BoxingEnv::new(
        &g1(),
        config(1.5),
        [Corner::Latent(model), Corner::Standing],
        3,
    )
    .unwrap();
    assert_eq!(env.seats()[0].action_space.dim(), 32);
    // Δz = 0: the prior's mean latent, the calm strategy of the thesis check.
    let b = bout(&mut env, 150, |_, _| vec![0.0; 32 + 29]);
    assert_eq!(b.steps, 150, "the prior mean keeps the robot up for 3 s");
    assert_eq!(b.episode[0].fall, 0.0);
}

#[test]
fn spawns_are_seeded_and_within_the_configured_ranges() {
    let run = |seed| {
        let mut env = BoxingEnv::new(
            &g1(),
            BoxingConfig::default(),
            [Corner::Raw, Corner::Raw],
            seed,
        )
        .unwrap();
        let mut obs = vec![0.0; env.obs_dim()];
        let mut out = Vec::new();
        for _ in 0..20 {
            env.reset(&mut obs);
            let g = env.geometry(0);
            assert!((0.6..=1.5).contains(&g.distance), "distance {}", g.distance);
            // Red's heading is off the line to blue by at most 30°.
            assert!(
                g.facing >= 30f64.to_radians().cos() - 1e-9,
                "facing {}",
                g.facing
            );
            out.push(obs.clone());
        }
        out
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}

#[test]
fn the_boxing_task_builds_one_learner_seat_against_a_bound_opponent() {
    use striker_sim::arena::EngineKind;
    use striker_tasks::TaskRegistry;
    let r = TaskRegistry::builtin();
    let raw = r
        .spec("boxing", &toml::Table::new(), EngineKind::Rapier)
        .unwrap();
    let mut env = r.build(&raw).unwrap().env(1, 0);
    assert_eq!(env.seats().len(), 1);
    assert_eq!((env.obs_dim(), env.action_dim()), (113, 29));
    let mut obs = vec![0.0; 113];
    env.reset(&mut obs);
    let s = env.step_one(&[0.0; 29], &mut obs);
    assert!(s.reward.is_finite() && !s.done());
    // The latent action: the committed decoder, its digest in the spec.
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("latent.safetensors");
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../models/latent-d32/checkpoints/latest.safetensors"
    );
    std::fs::copy(path, &copy).unwrap();
    let table: toml::Table = toml::from_str(&format!(
        "action = \"latent\"\nlatent = {{ checkpoint = \"{}\" }}",
        copy.display()
    ))
    .unwrap();
    let spec = r.spec("boxing", &table, EngineKind::Rapier).unwrap();
    assert_ne!(spec.hash(), raw.hash());
    let env = r.build(&spec).unwrap().env(1, 0);
    assert_eq!(env.action_dim(), 32);
    let mut bytes = std::fs::read(&copy).unwrap();
    let n = bytes.len();
    bytes[n - 2] ^= 1;
    std::fs::write(&copy, bytes).unwrap();
    let e = r.build(&spec).err().unwrap().to_string();
    assert!(e.contains("latent.digest"), "{e}");
    let bad: toml::Table = toml::from_str("opponent = \"ghost\"").unwrap();
    let e = r
        .spec("boxing", &bad, EngineKind::Rapier)
        .unwrap_err()
        .to_string();
    assert!(e.contains("opponent") && e.contains("ghost"), "{e}");
}

#[test]
fn each_step_reports_the_amp_transition_through_the_vec_env() {
    use striker_tasks::rollout::{VecEnv, VecStep};
    let envs: Vec<Box<dyn Env>> = (0..2)
        .map(|i| {
            Box::new(BoxingEnv::new(&g1(), config(1.0), [Corner::Raw, Corner::Raw], i).unwrap())
                as Box<dyn Env>
        })
        .collect();
    let mut v = VecEnv::new(envs, 2);
    let x = v.seat().extras_dim;
    assert_eq!(x, 2 * (2 * 29 + 7 + 12));
    let mut obs = vec![0.0; v.num_lanes() * v.obs_dim()];
    v.reset(&mut obs);
    let mut out = VecStep::default();
    let actions = vec![0.3; v.num_lanes() * 29];
    v.step(&actions, &mut obs, &mut out);
    let first = out.extras.clone();
    assert_eq!(first.len(), 4 * x);
    v.step(&actions, &mut obs, &mut out);
    for lane in 0..4 {
        let (a, b) = (
            &first[lane * x..(lane + 1) * x],
            &out.extras[lane * x..(lane + 1) * x],
        );
        // The state a transition ends in is the next one's start.
        assert_eq!(&a[x / 2..], &b[..x / 2], "lane {lane}");
        assert_ne!(&b[..x / 2], &b[x / 2..], "the robot moved");
    }
}
