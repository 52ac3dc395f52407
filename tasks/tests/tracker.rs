//! The motion-tracking env: observation layout and reference window,
//! same seed ⇒ same rollout, reference replay beats zero and random
//! actions, terminations and truncations, non-finite actions, evaluation
//! and a real LAFAN clip (read from `shared/`, never copied).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::sync::{Arc, OnceLock};
use striker_sim::motion::MotionLibrary;
use striker_sim::obs::write_reference;
use striker_sim::robot::{RobotModel, g1};
use striker_tasks::Env;
use striker_tasks::tracker::*;

fn model() -> &'static RobotModel {
    static M: OnceLock<RobotModel> = OnceLock::new();
    M.get_or_init(g1)
}

fn builtin() -> Arc<MotionLibrary> {
    static L: OnceLock<Arc<MotionLibrary>> = OnceLock::new();
    L.get_or_init(|| Arc::new(MotionLibrary::builtin(model())))
        .clone()
}

/// Evaluation-style config: randomisation off; actions offset from the
/// default pose, so that `replay` is a non-trivial policy.
fn quiet() -> TrackerConfig {
    TrackerConfig {
        action_offset: ActionOffset::Default,
        randomize: false,
        ..TrackerConfig::default()
    }
}

fn env(config: TrackerConfig, seed: u64) -> TrackerEnv {
    TrackerEnv::new(model(), builtin(), config, seed).expect("tracker env builds")
}

/// The action that asks for the next reference frame's joint angles:
/// `a = (q_ref − q_default) / scale`, read from the observation.
fn replay(obs: &[f32], action: &mut [f32], scale: f64) {
    for (a, o) in action.iter_mut().zip(&obs[93..122]) {
        *a = (f64::from(*o) / scale) as f32;
    }
}

#[derive(Debug, Default)]
struct Rollout {
    steps: u32,
    reward: f64,
    terminated: u32,
}

/// Every clip from its start, with `policy`.
fn run_clips(env: &mut TrackerEnv, policy: &mut dyn FnMut(&[f32], &mut [f32])) -> Rollout {
    let mut obs = vec![0.0; env.obs_dim()];
    let mut action = vec![0.0; 29];
    let mut r = Rollout::default();
    for clip in 0..env.library().clips.len() {
        env.reset_to_clip(clip, 0.0, &mut obs);
        loop {
            policy(&obs, &mut action);
            let s = env.step_one(&action, &mut obs);
            r.steps += 1;
            r.reward += f64::from(s.reward);
            if s.done() {
                r.terminated += u32::from(s.terminated);
                break;
            }
        }
    }
    r
}

fn random_policy(seed: u64) -> impl FnMut(&[f32], &mut [f32]) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    move |_, a| a.iter_mut().for_each(|a| *a = rng.random_range(-1.0..1.0))
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn observation_layout_and_reference_window_follow_the_clip() {
    let mut e = env(
        TrackerConfig {
            action_offset: ActionOffset::Default,
            reference_spacing: 2,
            ..quiet()
        },
        0,
    );
    let links = model().links.len();
    assert_eq!(e.actor_obs_dim(), 207);
    assert_eq!(e.seats()[0].actor_obs_dim, 207);
    assert_eq!(
        e.obs_dim(),
        207 + 4 + 3 * links,
        "policy part + privileged part"
    );
    assert_eq!(e.action_space().dim(), 29);
    let names: Vec<_> = e
        .obs_layout()
        .fields
        .iter()
        .map(|f| (f.name.as_str(), f.offset, f.len))
        .collect();
    assert_eq!(names[4], ("prev_action", 64, 29));
    assert_eq!(names[5], ("ref0_joint_pos", 93, 29));
    assert_eq!(names[6], ("ref0_root_pos", 122, 3));
    assert_eq!(names[7], ("ref0_root_rot", 125, 6));
    assert_eq!(names[13], ("ref2_root_rot", 93 + 2 * 38 + 32, 6));
    assert_eq!(
        names[14..],
        [
            ("priv_base_lin_vel", 207, 3),
            ("priv_root_height", 210, 1),
            ("priv_body_pos_error", 211, 3 * links)
        ]
    );
    let jab = e
        .library()
        .clips
        .iter()
        .position(|c| c.name == "jab")
        .unwrap();
    let clip = e.library().clips[jab].clone();
    let mut obs = vec![0.0; e.obs_dim()];
    let t0 = 0.37;
    e.reset_to_clip(jab, t0, &mut obs);
    let dt = e.control_dt();
    let mut action = vec![0.0; 29];
    for n in 0..5 {
        let t = t0 + n as f64 * dt;
        let frames: Vec<_> = (1..=3)
            .map(|k| clip.sample(t + (2 * k) as f64 * dt).pose())
            .collect();
        let prev: Vec<f64> = obs[64..93].iter().map(|v| f64::from(*v)).collect();
        let mut want = Vec::new();
        e.arena().observe(0, &prev, &mut want);
        write_reference(e.state(), e.default_joint_pos(), &frames, &mut want);
        assert_eq!(
            bits(&obs[..207]),
            bits(&want),
            "step {n}: obs = proprio + clip.sample(t + 2k·dt)"
        );
        let st = e.state();
        let v = st.root_quat.inverse() * st.root_lin_vel;
        let want_priv: Vec<f32> = v
            .iter()
            .chain([&st.root_pos.z])
            .map(|&x| x as f32)
            .collect();
        assert_eq!(
            bits(&obs[207..211]),
            bits(&want_priv),
            "step {n}: privileged root"
        );
        if n == 0 {
            // Reference state initialisation: every link where the reference's is.
            assert!(
                obs[211..].iter().all(|x| x.abs() < 1e-6),
                "{:?}",
                &obs[211..]
            );
        }
        // The reference the reward compares with is the clip at t.
        assert_eq!(e.reference_frame(), &clip.sample(t), "step {n}");
        replay(&obs, &mut action, 0.25);
        e.step_one(&action, &mut obs);
        let applied: Vec<f32> = action.clone();
        assert_eq!(
            bits(&obs[64..93]),
            bits(&applied),
            "prev_action is the action just applied"
        );
    }
}

#[test]
fn same_seed_gives_bit_identical_episodes() {
    let rollout = |seed: u64| {
        let mut e = env(TrackerConfig::default(), seed);
        let mut policy = random_policy(11);
        let mut obs = vec![0.0; e.obs_dim()];
        let mut action = vec![0.0; 29];
        let mut trace: Vec<u32> = Vec::new();
        for _ in 0..3 {
            e.reset(&mut obs);
            trace.extend(bits(&obs));
            trace.push(e.clip_index() as u32);
            for _ in 0..15 {
                policy(&obs, &mut action);
                let s = e.step_one(&action, &mut obs);
                trace.extend(bits(&obs));
                trace.push(s.reward.to_bits());
                if s.done() {
                    break;
                }
            }
        }
        trace
    };
    let a = rollout(5);
    assert_eq!(a, rollout(5), "same seed, same rollout");
    assert_ne!(a, rollout(6), "another seed, other episodes");
}

#[test]
fn reset_draws_clips_and_start_times_uniformly() {
    let mut e = env(quiet(), 3);
    let mut obs = vec![0.0; e.obs_dim()];
    let n = e.library().clips.len();
    let mut seen = vec![0u32; n];
    for _ in 0..200 {
        e.reset(&mut obs);
        seen[e.clip_index()] += 1;
        let d = e.library().clips[e.clip_index()].duration();
        let t = e.start_time();
        assert!(
            t >= 0.0 && t <= (d - 1.0).max(0.0),
            "start {t} in a {d} s clip"
        );
    }
    assert!(
        seen.iter().all(|&c| c > 0),
        "every clip (mirrors included) drawn: {seen:?}"
    );
}

#[test]
fn reward_terms_are_at_their_maxima_at_the_start_of_an_rsi_episode() {
    let mut e = env(quiet(), 0);
    let mut obs = vec![0.0; e.obs_dim()];
    for clip in 0..e.library().clips.len() {
        e.reset_to_clip(clip, 0.5, &mut obs);
        let t = e.last_reward_terms();
        let kernels = &t.values()[..9];
        assert!(
            kernels.iter().all(|k| *k > 0.999),
            "{}: {t:?}",
            e.clip_name()
        );
        assert_eq!(t.values()[9..], [0.0, 0.0, 0.0], "{}: {t:?}", e.clip_name());
        assert!(
            e.mpkpe_mm()[0] < 1.0,
            "{}: {:?}",
            e.clip_name(),
            e.mpkpe_mm()
        );
    }
}

#[test]
fn replaying_the_reference_beats_zero_and_random_actions() {
    let mut e = env(quiet(), 0);
    let scale = e.config().action_scale;
    let rep = run_clips(&mut e, &mut |o, a| replay(o, a, scale));
    let zero = run_clips(&mut e, &mut |_, a| a.fill(0.0));
    let rnd = run_clips(&mut e, &mut random_policy(3));
    eprintln!("replay {rep:?}\nzero {zero:?}\nrandom {rnd:?}");
    for other in [&zero, &rnd] {
        assert!(
            rep.steps >= 2 * other.steps,
            "episodes: replay {rep:?} vs {other:?}"
        );
        assert!(
            rep.reward >= 2.0 * other.reward,
            "return: replay {rep:?} vs {other:?}"
        );
    }
    let per_step = rep.reward / f64::from(rep.steps);
    assert!(per_step > 3.0, "replay earns {per_step} of 5 per step");
}

#[test]
fn extreme_actions_terminate_and_report_why() {
    let mut e = env(quiet(), 0);
    let mut obs = vec![0.0; e.obs_dim()];
    e.reset_to_clip(0, 0.0, &mut obs);
    let mut sign = 1.0;
    let mut steps = 0;
    let last = loop {
        let s = e.step_one(&[100.0 * sign; 29], &mut obs);
        sign = -sign;
        steps += 1;
        if s.done() {
            break s;
        }
    };
    assert!(
        last.terminated && !last.truncated,
        "{last:?} after {steps} steps"
    );
    assert!(e.last_termination().is_some());
    assert!(steps < 50, "collapsed after {steps} steps");
}

#[test]
fn episodes_are_truncated_at_the_horizon_and_at_the_clip_end() {
    let scale = 0.25;
    // Horizon: 0.2 s = 10 steps, well inside the 2 s guard clip.
    let mut e = env(
        TrackerConfig {
            action_offset: ActionOffset::Default,
            max_episode_s: 0.2,
            ..quiet()
        },
        0,
    );
    assert_eq!(e.horizon_steps(), 10);
    let mut obs = vec![0.0; e.obs_dim()];
    let mut action = vec![0.0; 29];
    e.reset_to_clip(0, 0.0, &mut obs);
    for n in 1..=10 {
        replay(&obs, &mut action, scale);
        let s = e.step_one(&action, &mut obs);
        assert!(!s.terminated, "step {n}: {:?}", e.last_termination());
        assert_eq!(s.truncated, n == 10, "step {n}");
    }
    // Clip end: 0.1 s before the end of guard = 5 steps.
    let mut e = env(quiet(), 0);
    let d = e.library().clips[0].duration();
    e.reset_to_clip(0, d - 0.1, &mut obs);
    for n in 1..=5 {
        replay(&obs, &mut action, scale);
        let s = e.step_one(&action, &mut obs);
        assert!(!s.terminated, "step {n}: {:?}", e.last_termination());
        assert_eq!(s.truncated, n == 5, "step {n}");
    }
}

#[test]
fn non_finite_actions_terminate_the_episode_and_name_the_joint() {
    let mut e = env(quiet(), 0);
    let mut obs = vec![0.0; e.obs_dim()];
    e.reset_to_clip(0, 0.0, &mut obs);
    let before = e.state().clone();
    let mut action = vec![0.0; 29];
    action[3] = f32::NAN;
    let s = e.step_one(&action, &mut obs);
    assert!(s.terminated && s.reward == 0.0, "{s:?}");
    assert_eq!(e.last_termination(), Some(Termination::InvalidAction));
    assert_eq!(e.invalid_actions(), 1);
    assert_eq!(e.state(), &before, "the robot was not stepped");
    assert!(obs.iter().all(|v| v.is_finite()));
    let msg = e.last_error().expect("error kept").to_string();
    assert!(
        msg.contains("left_knee_joint") && msg.contains("NaN"),
        "{msg}"
    );
    action[3] = f32::INFINITY;
    assert!(
        e.step_one(&action, &mut obs).terminated,
        "infinity is not clipped to the box"
    );
    assert_eq!(e.invalid_actions(), 2);
    e.reset(&mut obs);
    assert!(e.last_error().is_none());
}

#[test]
fn evaluation_is_deterministic_serialisable_and_exact_at_the_first_frame() {
    let lib: MotionLibrary = MotionLibrary {
        clips: builtin().clips[..2].to_vec(),
    };
    let cfg = TrackerConfig {
        action_offset: ActionOffset::Default,
        max_episode_s: 0.5,
        ..TrackerConfig::default()
    };
    let mut first = Vec::new();
    let mut frames = 0;
    let mut observer = |s: &EvalStep| {
        frames += 1;
        if s.step == 0 {
            first.push(s.mpkpe_mm[0]);
        }
        assert_eq!(s.links.len(), s.reference_links.len());
    };
    let mut policy = |o: &[f32], a: &mut [f32]| replay(o, a, 0.25);
    let a = evaluate(model(), lib.clone(), &cfg, &mut policy, Some(&mut observer)).unwrap();
    let b = evaluate(model(), lib, &cfg, &mut policy, None).unwrap();
    assert_eq!(a, b, "deterministic");
    assert_eq!(a.len(), 2);
    assert_eq!(first.len(), 2);
    assert!(
        first.iter().all(|m| *m < 1.0),
        "MPKPE at the first frame {first:?} mm"
    );
    let steps: u32 = a.iter().map(|c| c.steps).sum();
    assert_eq!(
        frames,
        steps as usize + 2,
        "start state + one call per step"
    );
    let json = serde_json::to_string(&a).unwrap();
    assert!(
        json.contains("\"clip\":\"guard\"") && json.contains("mpkpe_mm"),
        "{json}"
    );
    for c in &a {
        assert!(
            c.mpkpe_mm.is_finite() && c.mpkpe_mm > 0.0 && c.steps > 0,
            "{c:?}"
        );
        assert_eq!(c.fell, c.termination.is_some());
        assert!((c.seconds - f64::from(c.steps) * 0.02).abs() < 1e-9);
    }
}

#[test]
fn config_parses_from_partial_toml_and_rejects_bad_values() {
    let cfg: TrackerConfig = toml::from_str("").unwrap();
    assert_eq!(cfg, TrackerConfig::default());
    assert!(cfg.randomize && cfg.arena_config().randomization.enabled);
    assert_eq!(cfg.arena_config().robots, 1);
    assert!(!cfg.evaluation().arena_config().randomization.enabled);
    let cfg: TrackerConfig = toml::from_str(
        "action_scale = 0.5\n[reward]\nbody_pos = { weight = 2.0, sigma = 0.2 }\n[arena]\nphysics_dt = 0.004",
    )
    .unwrap();
    assert_eq!((cfg.action_scale, cfg.reward.body_pos.weight), (0.5, 2.0));
    assert_eq!(
        cfg.reward.root_pos,
        TrackerConfig::default().reward.root_pos
    );
    assert_eq!(
        cfg.arena_config().robots,
        1,
        "the tracker always runs one robot"
    );
    assert!(toml::from_str::<TrackerConfig>("action_scal = 1.0").is_err());
    let bad = TrackerConfig {
        action_offset: ActionOffset::Default,
        reference_frames: 0,
        ..TrackerConfig::default()
    };
    let err = TrackerEnv::new(model(), builtin(), bad, 0)
        .err()
        .expect("rejected");
    assert!(
        err.to_string().contains("tracker.reference_frames"),
        "{err}"
    );
    let bad = TrackerConfig {
        action_offset: ActionOffset::Default,
        body_links: vec!["tail_link".into()],
        ..TrackerConfig::default()
    };
    let err = TrackerEnv::new(model(), builtin(), bad, 0)
        .err()
        .expect("rejected");
    assert!(err.to_string().contains("tail_link"), "{err}");
}

#[test]
fn a_real_lafan_fight_clip_loads_and_steps() {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/motions/lafan1_g1/fight1_subject2.csv"
    ));
    let lib = MotionLibrary::load(path, model())
        .expect("fight clip loads (read from shared/, never copied)")
        .with_mirrors(model());
    assert_eq!(lib.clips.len(), 2);
    let mut e = TrackerEnv::new(model(), lib, TrackerConfig::default(), 9).unwrap();
    let mut obs = vec![0.0; e.obs_dim()];
    let mut action = vec![0.0; 29];
    for _ in 0..3 {
        e.reset(&mut obs);
        let k = e.last_reward_terms().values();
        assert!(k[..7].iter().all(|v| *v > 0.99), "RSI start {k:?}");
        for _ in 0..30 {
            replay(&obs, &mut action, 0.25);
            let s = e.step_one(&action, &mut obs);
            assert!(obs.iter().all(|v| v.is_finite()) && s.reward.is_finite());
            if s.done() {
                break;
            }
        }
        assert!(e.steps() > 0);
    }
}

#[test]
fn the_commented_config_file_holds_the_defaults() {
    #[derive(serde::Deserialize)]
    struct File {
        tracker: TrackerConfig,
    }
    let text = include_str!("../../config/default.toml");
    let file: File = toml::from_str(text).expect("config/default.toml parses");
    assert_eq!(file.tracker, TrackerConfig::default());
}

#[test]
fn an_evaluation_rollout_records_robot_and_reference_to_mcap() {
    use striker_sim::record::{Recorder, RobotVisual, summarize};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("jab.mcap");
    let visuals = RobotVisual::tracking_pair();
    let mut rec = Recorder::create(&path, model(), &visuals).unwrap();
    let lib = MotionLibrary {
        clips: vec![builtin().clips[1].clone()],
    };
    let cfg = TrackerConfig {
        action_offset: ActionOffset::Default,
        max_episode_s: 0.3,
        ..TrackerConfig::default()
    };
    let mut frames = 0;
    let mut observer = |s: &EvalStep| {
        rec.write_frame(s.time_s, &[s.links, s.reference_links])
            .expect("frame written");
        frames += 1;
    };
    let mut policy = |o: &[f32], a: &mut [f32]| replay(o, a, 0.25);
    evaluate(model(), lib, &cfg, &mut policy, Some(&mut observer)).unwrap();
    rec.finish().unwrap();
    let summary = summarize(&path).expect("the replay reads back");
    assert_eq!(summary.frames, frames, "{summary:?}");
    assert!(frames > 1);
    assert_eq!(summary.robots, ["g1", "reference"], "{summary:?}");
}

#[test]
fn with_the_reference_offset_a_zero_action_replays_the_clip() {
    let steps = |cfg: TrackerConfig, policy: &mut dyn FnMut(&[f32], &mut [f32])| {
        let mut e = env(cfg, 5);
        let mut obs = vec![0.0; e.obs_dim()];
        let mut action = vec![0.0; 29];
        e.reset_to_clip(1, 0.0, &mut obs);
        let mut rewards = Vec::new();
        for _ in 0..15 {
            policy(&obs, &mut action);
            let s = e.step_one(&action, &mut obs);
            rewards.push(s.reward);
            if s.done() {
                break;
            }
        }
        rewards
    };
    let by_reference = TrackerConfig {
        action_offset: ActionOffset::Reference,
        ..quiet()
    };
    let zero = steps(by_reference, &mut |_, a| a.fill(0.0));
    let replayed = steps(quiet(), &mut |o, a| replay(o, a, 0.25));
    assert_eq!(zero.len(), replayed.len());
    for (z, r) in zero.iter().zip(&replayed) {
        assert!(
            (z - r).abs() < 0.05 * r.abs().max(0.1),
            "{zero:?} vs {replayed:?}"
        );
    }
}

#[test]
fn observation_noise_is_bounded_per_field_and_spares_actions_references_and_the_critic() {
    let config = TrackerConfig {
        action_offset: ActionOffset::Default,
        ..TrackerConfig::default()
    };
    assert!(config.randomize && config.obs_noise.enabled);
    let mut e = env(config.clone(), 4);
    let mut obs = vec![0.0; e.obs_dim()];
    let clip = e.library().clips[0].clone();
    let (t0, dt) = (0.5, e.control_dt());
    e.reset_to_clip(0, t0, &mut obs);
    let mut action = vec![0.0; 29];
    let mut moved = vec![false; e.actor_obs_dim()];
    for n in 0..3 {
        let t = t0 + n as f64 * dt;
        let frames: Vec<_> = (1..=3)
            .map(|k| clip.sample(t + k as f64 * dt).pose())
            .collect();
        let prev: Vec<f64> = obs[64..93].iter().map(|v| f64::from(*v)).collect();
        let mut clean = Vec::new();
        e.arena().observe(0, &prev, &mut clean);
        write_reference(e.state(), e.default_joint_pos(), &frames, &mut clean);
        for f in e.obs_layout().fields.iter().filter(|f| f.offset < 207) {
            let w = config.obs_noise.width_of(&f.name);
            for i in f.offset..f.offset + f.len {
                let d = (obs[i] - clean[i]).abs();
                assert!(
                    d <= w * 1.0001,
                    "step {n} {}[{}]: |noise| {d} > {w}",
                    f.name,
                    i - f.offset
                );
                moved[i] |= d > 0.0;
            }
        }
        let st = e.state();
        let v = st.root_quat.inverse() * st.root_lin_vel;
        assert_eq!(
            obs[207..210],
            [v.x as f32, v.y as f32, v.z as f32],
            "privileged: no noise"
        );
        replay(&obs, &mut action, 0.25);
        e.step_one(&action, &mut obs);
    }
    for f in e.obs_layout().fields.iter().filter(|f| f.offset < 207) {
        let any = moved[f.offset..f.offset + f.len].iter().any(|&m| m);
        assert_eq!(
            any,
            config.obs_noise.width_of(&f.name) > 0.0,
            "{} noised",
            f.name
        );
    }
}

#[test]
fn adaptive_sampling_draws_starts_where_episodes_failed() {
    let chains = builtin().chained(10.0).unwrap();
    let mut e = TrackerEnv::new(model(), chains, TrackerConfig::default(), 9).unwrap();
    let mut obs = vec![0.0; e.obs_dim()];
    let clip = (0..e.library().clips.len())
        .find(|&c| e.library().clips[c].duration() > 3.5)
        .expect("a clip of more than 3.5 s");
    let bins = e.start_distribution().expect("on by default");
    let bin = bins
        .iter()
        .position(|b| b.clip == clip && b.start_s == 2.0)
        .unwrap();
    let uniform = bins[bin].probability;
    // Episodes started at 2.05 s into the clip with wild actions fail
    // within the bin [2, 3) s.
    for i in 0..40 {
        e.reset_to_clip(clip, 2.05, &mut obs);
        let wild: Vec<f32> = (0..29)
            .map(|j| if (i + j) % 2 == 0 { 60.0 } else { -60.0 })
            .collect();
        let ended = (0..45).any(|_| e.step_one(&wild, &mut obs).terminated);
        assert!(ended, "wild actions terminate within 0.9 s");
        e.reset(&mut obs);
    }
    let bins = e.start_distribution().unwrap();
    let p = bins[bin].probability;
    assert!(p > 10.0 * uniform, "{p} vs {uniform}");
    // Resets without steps record nothing; their starts follow the table.
    let hits = (0..300)
        .filter(|_| {
            e.reset(&mut obs);
            e.clip_index() == clip && (2.0..3.0).contains(&e.start_time())
        })
        .count();
    let want = p * 300.0;
    assert!(
        (hits as f64 - want).abs() < 4.0 * want.sqrt() + 5.0,
        "{hits} starts in the bin, want ~{want}"
    );
    assert_eq!(
        e.start_distribution().unwrap(),
        bins,
        "resets without an episode change nothing"
    );
}
