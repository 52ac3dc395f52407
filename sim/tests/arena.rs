//! Arena behaviour: standing, knockdowns and results, hits, determinism.
//! The tests about physics run once per engine (`per_engine!`); the rest
//! (bout clock, input checks) on the default engine.

mod common;

use common::punch_pose;

use striker_sim::arena::{Arena, ArenaConfig, BoutResult, Controller, EndReason, EngineKind};
use striker_sim::robot::g1;

per_engine!(
    both_robots_stand_ten_seconds_with_the_standing_controller,
    a_limp_robot_falls_and_loses,
    a_single_limp_robot_ends_the_episode_with_a_fall,
    a_scripted_punch_from_0_65_m_hits_the_torso,
    same_seed_same_actions_same_bits,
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
    let mut a = arena_on(engine, 2, 1.5);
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
    let mut a = arena(2, 1.0);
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
