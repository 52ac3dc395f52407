//! Arena behaviour: standing, knockdowns and results, hits, determinism.
//! The tests about physics run once per engine (`per_engine!`); the rest
//! (bout clock, input checks) on the default engine.

mod common;

use common::punch_pose;

use striker_sim::arena::{Arena, ArenaConfig, BoutResult, Controller, EndReason, EngineKind};
use striker_sim::metrics::{base_stability, engaged, l2_diff};
use striker_sim::robot::g1;

per_engine!(
    both_robots_stand_ten_seconds_with_the_standing_controller,
    a_limp_robot_falls_and_loses,
    a_single_limp_robot_ends_the_episode_with_a_fall,
    a_scripted_punch_from_0_65_m_hits_the_torso,
    same_seed_same_actions_same_bits,
    metrics_follow_their_definitions_and_freeze_at_the_knockdown,
);

fn arena_on(engine: EngineKind, robots: usize, distance: f64) -> Arena {
    let cfg = ArenaConfig {
        robots,
        start_distance: distance,
        engine,
        ..ArenaConfig::default()
    };
    Arena::new(&g1(), cfg, 1).unwrap()
}

fn arena(robots: usize, distance: f64) -> Arena {
    arena_on(EngineKind::Rapier, robots, distance)
}

/// [`arena_on`] with every fall a knockdown (`knockdown_window_s` < 0):
/// for the knockdown mechanics themselves.
fn arena_every_fall_counts(engine: EngineKind, robots: usize, distance: f64) -> Arena {
    let mut cfg = ArenaConfig {
        robots,
        start_distance: distance,
        engine,
        ..ArenaConfig::default()
    };
    cfg.bout.knockdown_window_s = -1.0;
    Arena::new(&g1(), cfg, 1).unwrap()
}

fn run(a: &mut Arena, steps: usize, targets: &[Vec<f64>]) -> Option<striker_sim::arena::BoutEnd> {
    let refs: Vec<&[f64]> = targets.iter().map(Vec::as_slice).collect();
    for _ in 0..steps {
        if let Some(end) = a.step(&refs).unwrap().end {
            return Some(end);
        }
    }
    None
}

fn both_robots_stand_ten_seconds_with_the_standing_controller(engine: EngineKind) {
    let mut a = arena_on(engine, 2, 1.0);
    let none = vec![vec![]; 2];
    for second in 0..10 {
        assert!(run(&mut a, 50, &none).is_none(), "bout ended at {second} s");
        for r in 0..2 {
            let z = a.state(r).root_pos.z;
            assert!(z > 0.6, "robot {r} pelvis {z} m at {} s", second + 1);
        }
    }
    for r in 0..2 {
        let m = a.metrics(r);
        assert!(m.base_stability > 0.99, "BOS {}", m.base_stability);
        assert_eq!(m.hits, 0);
    }
}

fn a_limp_robot_falls_and_loses(engine: EngineKind) {
    // Unhit, the fall is a draw (no knockdown without a hit before it).
    let mut a = arena_on(engine, 2, 1.5);
    a.set_controller(1, Controller::Limp);
    let end =
        run(&mut a, 500, &[vec![], vec![]]).expect("the limp robot should go down within 10 s");
    assert_eq!(
        (end.reason, end.winner, end.result(0), end.result(1)),
        (
            EndReason::FallWithoutHit,
            None,
            BoutResult::Draw,
            BoutResult::Draw
        )
    );
    assert_eq!(end.fallen, vec![1]);
    // With every fall a knockdown, it loses.
    let mut a = arena_every_fall_counts(engine, 2, 1.5);
    a.set_controller(1, Controller::Limp);
    let end =
        run(&mut a, 500, &[vec![], vec![]]).expect("the limp robot should go down within 10 s");
    assert_eq!(end.reason, EndReason::Knockdown);
    assert_eq!(end.winner, Some(0));
    assert_eq!(end.fallen, vec![1]);
    assert_eq!(end.result(0), BoutResult::Win);
    assert_eq!(end.result(1), BoutResult::Loss);
    assert!(a.state(0).root_pos.z > 0.6);
}

#[test]
fn timeout_is_a_draw() {
    let cfg = ArenaConfig {
        bout: striker_sim::arena::BoutConfig {
            max_seconds: 1.0,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut a = Arena::new(&g1(), cfg, 3).unwrap();
    let end = run(&mut a, 100, &[vec![], vec![]]).unwrap();
    assert_eq!(end.reason, EndReason::Timeout);
    assert_eq!(end.result(0), BoutResult::Draw);
    assert_eq!(end.result(1), BoutResult::Draw);
    assert_eq!(a.steps(), 50);
}

fn a_single_limp_robot_ends_the_episode_with_a_fall(engine: EngineKind) {
    let mut a = arena_on(engine, 1, 1.0);
    a.set_controller(0, Controller::Limp);
    let end = run(&mut a, 500, &[vec![]]).expect("falls");
    assert_eq!(end.reason, EndReason::Fall);
    assert_eq!(end.result(0), BoutResult::Loss);
}

fn a_scripted_punch_from_0_65_m_hits_the_torso(engine: EngineKind) {
    let mut a = arena_on(engine, 2, 0.65);
    a.set_controller(0, Controller::Stiff);
    let torso = a.model().link_index("torso_link").unwrap();
    let mut hits = Vec::new();
    for step in 0..40 {
        let q = punch_pose(&a, (step as f64 / 10.0).min(1.0));
        let info = a.step(&[&q, &[]]).unwrap();
        hits.extend(info.hits);
    }
    assert!(!hits.is_empty(), "no hit registered");
    let h = &hits[0];
    assert_eq!(h.attacker, 0);
    assert_eq!(h.target_link, torso);
    assert!(h.force > 10.0, "force {}", h.force);
    let m = a.metrics(0);
    assert_eq!(m.hits as usize, hits.len());
    assert!(m.attempts >= 1 && m.landed >= 1, "{m:?}");
    assert_eq!(a.metrics(1).hits, 0);
}

fn same_seed_same_actions_same_bits(engine: EngineKind) {
    let go = || {
        let cfg = ArenaConfig {
            start_distance: 0.65,
            engine,
            randomization: striker_sim::arena::RandomizationConfig {
                enabled: true,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut a = Arena::new(&g1(), cfg, 42).unwrap();
        a.set_controller(0, Controller::Stiff);
        let mut trace = Vec::new();
        for step in 0..60 {
            let q = punch_pose(&a, (step as f64 / 10.0).min(1.0));
            a.step(&[&q, &[]]).unwrap();
            for r in 0..2 {
                let s = a.state(r);
                trace.extend(s.joint_pos.iter().chain(&s.joint_vel).map(|v| v.to_bits()));
                trace.extend(s.root_pos.iter().map(|v| v.to_bits()));
            }
        }
        trace
    };
    assert_eq!(go(), go());
}

#[test]
fn malformed_actions_are_rejected_and_counted() {
    let mut a = arena(2, 1.0);
    a.set_controller(0, Controller::Policy);
    let mut q = a.default_joint_pos().to_vec();
    q[4] = f64::NAN;
    let e = a.step(&[&q, &[]]).unwrap_err().to_string();
    assert!(
        e.contains("left_ankle_pitch_joint") && e.contains("robot 0"),
        "{e}"
    );
    let e = a.step(&[&q[..3], &[]]).unwrap_err().to_string();
    assert!(e.contains("3 values"), "{e}");
    assert_eq!(a.invalid_actions(), 2);
    assert_eq!(a.steps(), 0);
}

#[test]
fn settle_holds_the_robots_then_restarts_the_bout_clock() {
    let mut a = arena_every_fall_counts(EngineKind::Rapier, 2, 1.0);
    a.set_controller(0, Controller::Limp);
    a.settle(1.0).unwrap();
    assert_eq!((a.steps(), a.time(), a.end()), (0, 0.0, None));
    assert!(
        a.state(0).root_pos.z > 0.6,
        "the standing controller held robot 0"
    );
    // Robot 0's own controller (limp) is restored after settling.
    let end = run(&mut a, 500, &[vec![], vec![]]).expect("robot 0 falls");
    assert_eq!(end.winner, Some(1));
}

/// The arena's bout metrics, recomputed by their definitions from what the
/// arena reports each step (root poses, applied torques, hits), agree with
/// the accumulated ones; once the bout is decided further steps change
/// none of them. Regression: metrics kept accumulating after the end.
fn metrics_follow_their_definitions_and_freeze_at_the_knockdown(engine: EngineKind) {
    let mut a = arena_every_fall_counts(engine, 2, 0.65);
    let cfg = a.config().bout.clone();
    // Robot 0 throws a jab and holds it; robot 1 is limp and goes down.
    a.set_controller(0, Controller::Stiff);
    a.set_controller(1, Controller::Limp);
    let mut engaged_steps = [0u64; 2];
    let mut bos = [0.0f64; 2];
    let mut ts = [0.0f64; 2];
    let mut hits = [0u32; 2];
    let mut prev: Vec<Vec<f64>> = Vec::new();
    let mut steps = 0u64;
    let end = loop {
        assert!(steps < 500, "robot 1 should be down within 10 s");
        let q = punch_pose(&a, (steps as f64 / 10.0).min(1.0));
        let info = a.step(&[&q, &[]]).unwrap();
        steps += 1;
        for h in &info.hits {
            hits[h.attacker] += 1;
        }
        for r in 0..2 {
            let (me, opp) = (&a.link_poses(r)[0], &a.link_poses(1 - r)[0]);
            engaged_steps[r] += engaged(me, opp, cfg.engage_distance, cfg.engage_facing_cos) as u64;
            bos[r] += base_stability(&me.rotation);
            if let Some(p) = prev.get(r) {
                ts[r] += l2_diff(a.torques(r), p);
            }
        }
        prev = (0..2).map(|r| a.torques(r).to_vec()).collect();
        if let Some(end) = info.end {
            break end;
        }
    };
    assert!(
        matches!(
            end.reason,
            EndReason::Knockdown | EndReason::DoubleKnockdown
        ),
        "{end:?}"
    );
    assert!(steps > 1);
    let at_end: Vec<_> = (0..2).map(|r| a.metrics(r)).collect();
    for r in 0..2 {
        let m = &at_end[r];
        let n = steps as f64;
        assert_eq!(m.steps, steps);
        assert_eq!(m.hits, hits[r], "robot {r}");
        assert!((m.engagement_rate - engaged_steps[r] as f64 / n).abs() < 1e-12);
        assert!((m.base_stability - bos[r] / n).abs() < 1e-12);
        assert!((m.torque_smoothness - ts[r] / (n - 1.0)).abs() < 1e-9);
    }
    assert!(
        at_end[0].torque_smoothness > 0.0,
        "robot 0 moved its joints"
    );
    assert!(
        at_end[0].engagement_rate > 0.0,
        "robot 0 faced robot 1 at first"
    );
    assert!(at_end[1].base_stability < 1.0, "robot 1 tipped over");
    // The bout is over: robot 0 keeps punching, robot 1 lies there.
    for k in 0..50 {
        let q = punch_pose(&a, if k % 10 < 5 { 0.0 } else { 1.0 });
        a.step(&[&q, &[]]).unwrap();
    }
    for (r, m) in at_end.iter().enumerate() {
        assert_eq!(&a.metrics(r), m, "robot {r}: metrics moved after the end");
    }
    assert_eq!(a.end(), Some(&end));
}

#[test]
fn metrics_freeze_at_the_time_limit() {
    let cfg = ArenaConfig {
        bout: striker_sim::arena::BoutConfig {
            max_seconds: 0.5,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut a = Arena::new(&g1(), cfg, 3).unwrap();
    let end = run(&mut a, 100, &[vec![], vec![]]).unwrap();
    assert_eq!(end.reason, EndReason::Timeout);
    let at_end = a.metrics(0);
    assert_eq!(at_end.steps, 25);
    // After the bell robot 0 goes limp and falls: its BOS would drop, and
    // the fall must not turn the draw into a knockdown.
    a.set_controller(0, Controller::Limp);
    for _ in 0..100 {
        a.step(&[&[], &[]]).unwrap();
    }
    assert_eq!(a.metrics(0), at_end);
    assert_eq!(a.end(), Some(&end));
    assert!(
        base_stability(&a.link_poses(0)[0].rotation) < 0.5 * at_end.base_stability,
        "robot 0 did fall after the end, so a moving BOS would show"
    );
}
