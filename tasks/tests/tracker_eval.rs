//! The tracker's honest evaluation: the built-in held-out split (disjoint,
//! deterministic, mirrors kept with their originals, never drawn by a
//! training env), windows from seeded random start times, MPKPE with falls
//! counted, and the zero-action baseline beside the policy.

use std::sync::OnceLock;
use striker_sim::motion::{
    BuiltinSplit, HELD_OUT_CLIPS, MIRROR_SUFFIX, MotionLibrary, builtin_names, is_held_out,
};
use striker_sim::robot::{RobotModel, g1};
use striker_tasks::Env;
use striker_tasks::tracker::*;

fn model() -> &'static RobotModel {
    static M: OnceLock<RobotModel> = OnceLock::new();
    M.get_or_init(g1)
}

fn split(s: BuiltinSplit) -> MotionLibrary {
    MotionLibrary::builtin_split(model(), s)
}

fn clips(lib: &MotionLibrary, names: &[&str]) -> MotionLibrary {
    MotionLibrary {
        clips: names
            .iter()
            .map(|n| lib.get(n).expect("built-in clip").clone())
            .collect(),
    }
}

/// Evaluation config with fewer windows (the tests run on rapier, debug).
fn config(random_windows: usize) -> TrackerConfig {
    TrackerConfig {
        eval: EvalConfig {
            random_windows,
            ..EvalConfig::default()
        },
        ..TrackerConfig::default()
    }
}

/// Full-scale alternating joint targets: the robot collapses within a
/// few dozen steps.
fn thrash() -> impl FnMut(&[f32], &mut [f32]) {
    let mut sign = 1.0;
    move |_, a| {
        sign = -sign;
        a.fill(100.0 * sign);
    }
}

fn names(lib: &MotionLibrary) -> Vec<String> {
    lib.clips.iter().map(|c| c.name.clone()).collect()
}

#[test]
fn the_held_out_split_is_disjoint_deterministic_and_keeps_mirrors_together() {
    let (train, held, all) = (
        names(&split(BuiltinSplit::Train)),
        names(&split(BuiltinSplit::HeldOut)),
        names(&split(BuiltinSplit::All)),
    );
    assert_eq!(all, builtin_names(), "`all` is the whole built-in set");
    assert_eq!(
        held,
        ["hook", "step_out", "hook_mirror", "step_out_mirror"],
        "held out: {HELD_OUT_CLIPS:?} and their mirrors"
    );
    assert_eq!(train.len(), 12);
    assert!(train.iter().all(|n| !held.contains(n)), "disjoint");
    let mut union: Vec<_> = train.iter().chain(&held).cloned().collect();
    union.sort();
    let mut every = all.clone();
    every.sort();
    assert_eq!(union, every, "the two splits cover the library");
    for n in &all {
        let base = n.strip_suffix(MIRROR_SUFFIX).unwrap_or(n);
        let mirror = format!("{base}{MIRROR_SUFFIX}");
        assert_eq!(
            train.contains(&base.to_string()),
            train.contains(&mirror),
            "{n}: a clip and its mirror are in the same split"
        );
        assert_eq!(is_held_out(n), held.contains(n), "{n}");
    }
    assert_eq!(
        split(BuiltinSplit::Train),
        split(BuiltinSplit::Train),
        "the same clips, frame for frame, every time"
    );
    let full = MotionLibrary::builtin(model());
    assert_eq!(
        split(BuiltinSplit::HeldOut).clips[0],
        *full.get("hook").unwrap(),
        "a split's clips are the built-in clips themselves"
    );
}

#[test]
fn training_envs_never_draw_a_held_out_clip() {
    assert_eq!(TrackerConfig::default().train_clips, BuiltinSplit::Train);
    let lib = split(TrackerConfig::default().train_clips);
    let mut env = TrackerEnv::new(model(), lib, TrackerConfig::default(), 4).unwrap();
    let mut obs = vec![0.0; env.obs_dim()];
    let mut seen = std::collections::BTreeSet::new();
    for _ in 0..300 {
        env.reset(&mut obs);
        assert!(!is_held_out(env.clip_name()), "drew {}", env.clip_name());
        seen.insert(env.clip_name().to_string());
    }
    assert_eq!(seen.len(), 12, "every training clip is drawn: {seen:?}");
}

#[test]
fn window_start_times_are_seeded_per_clip_and_inside_the_margin() {
    let e = EvalConfig::default();
    let starts = window_starts(&e, "jab", 1.2);
    assert_eq!(starts.len(), 1 + e.random_windows);
    assert_eq!(starts[0], 0.0, "the first window starts at t = 0");
    assert!(
        starts[1..].iter().all(|t| *t >= 0.0 && *t <= 1.2 - 0.5),
        "{starts:?}"
    );
    assert!(
        starts[1..].iter().any(|t| *t > 0.0),
        "random starts: {starts:?}"
    );
    assert_eq!(starts, window_starts(&e, "jab", 1.2), "same seed");
    let other = EvalConfig {
        seed: 1,
        ..e.clone()
    };
    assert_ne!(starts, window_starts(&other, "jab", 1.2), "another seed");
    assert_ne!(starts, window_starts(&e, "cross", 1.2), "another clip");
    // A clip shorter than the margin has only t = 0 to start from.
    assert!(window_starts(&e, "x", 0.3).iter().all(|t| *t == 0.0));
}

#[test]
fn window_evaluation_is_deterministic_for_a_seed() {
    let lib = clips(&split(BuiltinSplit::All), &["jab", "hook_mirror"]);
    let mut zero = |_: &[f32], a: &mut [f32]| a.fill(0.0);
    let a = evaluate_windows(model(), lib.clone(), &config(2), &mut zero).unwrap();
    let b = evaluate_windows(model(), lib.clone(), &config(2), &mut zero).unwrap();
    assert_eq!(a, b, "same seed, same windows, same figures");
    let mut seeded = config(2);
    seeded.eval.seed = 9;
    let c = evaluate_windows(model(), lib, &seeded, &mut zero).unwrap();
    assert_ne!(a, c, "another seed, other start times");
    assert_eq!(a.len(), 2);
    for clip in &a {
        assert_eq!(clip.windows.len(), 3);
        assert_eq!(clip.windows[0].start_s, 0.0);
    }
}

#[test]
fn mpkpe_with_falls_counted_penalises_a_policy_that_falls() {
    let lib = clips(&split(BuiltinSplit::All), &["guard", "hook"]);
    let cfg = config(2);
    let falling = evaluate_windows(model(), lib.clone(), &cfg, &mut thrash()).unwrap();
    // The oracle for a window's length: the same windows with every
    // termination rule off run until the env truncates them.
    let endless = TrackerConfig {
        termination: TerminationConfig {
            root_height: 1e3,
            gravity_z: 1e3,
            end_effector_height: 1e3,
            on_fall: false,
            ..TerminationConfig::default()
        },
        ..cfg.clone()
    };
    let mut zero = |_: &[f32], a: &mut [f32]| a.fill(0.0);
    let full = evaluate_windows(model(), lib, &endless, &mut zero).unwrap();
    let p = cfg.eval.fall_penalty_mm;
    for (f, r) in falling.iter().zip(&full) {
        for (wf, wr) in f.windows.iter().zip(&r.windows) {
            assert_eq!(wf.start_s, wr.start_s, "same windows for both policies");
            assert!(wf.fell && wf.steps < wf.window_steps, "{}: {wf:?}", f.clip);
            assert!(
                !wr.fell && wr.steps == wr.window_steps,
                "{}: {wr:?}",
                r.clip
            );
            // Built-in clips are shorter than the 5 s window: a window
            // runs to the clip's end.
            let end = wr.start_s + f64::from(wr.steps) * 0.02;
            let d = r.clip_duration_s;
            assert!(
                end >= d - 1e-9 && end < d + 0.02,
                "{}: ends at {end}",
                r.clip
            );
            assert_eq!(
                wf.window_steps, wr.steps,
                "{}: a fallen window asks for the steps the env would have run",
                f.clip
            );
            let missed = f64::from(wf.window_steps - wf.steps);
            assert!(
                wf.mpkpe_all_sum_mm >= wf.mpkpe_sum_mm + missed * p - 1e-6,
                "{wf:?}"
            );
            assert_eq!(wr.mpkpe_all_sum_mm, wr.mpkpe_sum_mm, "no fall, no penalty");
        }
    }
    let ff = EvalFigures::of(falling.iter().flat_map(|c| &c.windows));
    assert_eq!(ff.fall_rate, 1.0);
    assert!(ff.completed < 0.5, "{ff:?}");
    assert!(
        ff.mpkpe_all_mm > ff.mpkpe_pre_fall_mm + 100.0,
        "falls counted score worse than before the fall: {ff:?}"
    );
    let fr = EvalFigures::of(full.iter().flat_map(|c| &c.windows));
    assert_eq!((fr.fall_rate, fr.completed), (0.0, 1.0), "{fr:?}");
    assert_eq!(fr.mpkpe_all_mm, fr.mpkpe_pre_fall_mm);
}

#[test]
fn the_report_puts_the_zero_action_beside_the_policy_per_clip_and_set() {
    let all = split(BuiltinSplit::All);
    let sets = [
        (ClipSet::Train, clips(&all, &["jab", "slip_mirror"])),
        (ClipSet::HeldOut, clips(&all, &["hook"])),
    ];
    let trained: Vec<String> = vec!["jab".into(), "hook".into()];
    let cfg = config(1);
    let r = evaluate_sets(model(), &sets, &cfg, &mut thrash(), Some(&trained)).unwrap();
    assert_eq!(r.clips.len(), 3);
    assert_eq!(r.action_offset, ActionOffset::Reference);
    let sets_seen: Vec<_> = r.sets.iter().map(|s| (s.set, s.clips)).collect();
    assert_eq!(
        sets_seen,
        [
            (Some(ClipSet::Train), 2),
            (Some(ClipSet::HeldOut), 1),
            (None, 3)
        ]
    );
    let marks: Vec<_> = r.clips.iter().map(|c| (c.set, c.trained_on)).collect();
    assert_eq!(
        marks,
        [
            (ClipSet::Train, Some(true)),
            (ClipSet::Train, Some(false)),
            (ClipSet::HeldOut, Some(true))
        ]
    );
    assert_eq!(r.leaked, ["hook"], "a held-out clip the run trained on");
    for c in &r.clips {
        assert_eq!(c.policy.windows, 2);
        assert_eq!(c.zero_action.windows, 2);
        assert_eq!(c.policy, EvalFigures::of(&c.policy_windows));
        assert_eq!(c.zero_action, EvalFigures::of(&c.zero_action_windows));
        assert!(
            c.zero_action.completed > c.policy.completed,
            "{}: the baseline replays the clip, the thrashing policy falls",
            c.clip
        );
    }
    let overall = r.sets.last().unwrap();
    let every: Vec<_> = r
        .clips
        .iter()
        .flat_map(|c| &c.zero_action_windows)
        .collect();
    assert_eq!(overall.zero_action, EvalFigures::of(every));
    assert_eq!(overall.policy.fall_rate, 1.0);
    let table = r.table();
    for want in [
        "zero action",
        "(3 clips)",
        "max(500 mm, MPKPE at the fall)",
        "WARNING: the run trained on held-out/given clips: hook",
    ] {
        assert!(table.contains(want), "{want} in\n{table}");
    }
    let line = |start: &str| {
        table
            .lines()
            .find(|l| l.starts_with(start))
            .unwrap_or_else(|| panic!("no row {start} in\n{table}"))
            .split_whitespace()
            .take(4)
            .collect::<Vec<_>>()
    };
    assert_eq!(line("held_out hook "), ["held_out", "hook", "yes", "2"]);
    assert_eq!(
        line("train    slip_mirror "),
        ["train", "slip_mirror", "no", "2"]
    );
    assert_eq!(
        line("held_out (1 clips)")[..3],
        ["held_out", "(1", "clips)"]
    );
    let json = serde_json::to_value(&r).unwrap();
    assert!(json["clips"][0]["zero_action"]["mpkpe_all_mm"].is_number());
    assert_eq!(json["sets"][1]["set"], "held_out");
    // Without a record, nothing is marked or reported as leaked.
    let r = evaluate_sets(model(), &sets[1..], &cfg, &mut thrash(), None).unwrap();
    assert!(r.leaked.is_empty() && r.clips[0].trained_on.is_none());
}
