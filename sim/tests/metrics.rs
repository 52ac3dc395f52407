//! Metrics against hand-computed values on tiny synthetic traces.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use striker_sim::arena::BoutConfig;
use striker_sim::metrics::*;

fn at(x: f64, y: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, 0.8),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    )
}

#[test]
fn base_stability_values() {
    assert_eq!(base_stability(&UnitQuaternion::identity()), 1.0);
    // Tilted 90°: g_base = (1, 0, 0) (pitch +90° about y), ‖g_b − g_w‖² = 2.
    let tilted = UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0);
    assert!((base_stability(&tilted) - (-2.0f64).exp()).abs() < 1e-12);
    // Upside down: ‖(0,0,1) − (0,0,−1)‖² = 4.
    let flipped = UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0);
    assert!((base_stability(&flipped) - (-4.0f64).exp()).abs() < 1e-12);
}

#[test]
fn torque_smoothness_values() {
    // ‖(3,4)−(0,0)‖ = 5, ‖(3,4)−(3,4)‖ = 0, ‖(0,0)−(3,4)‖ = 5 → mean 10/3.
    let trace = vec![
        vec![0.0, 0.0],
        vec![3.0, 4.0],
        vec![3.0, 4.0],
        vec![0.0, 0.0],
    ];
    assert!((torque_smoothness(&trace) - 10.0 / 3.0).abs() < 1e-12);
    assert_eq!(torque_smoothness(&trace[..1]), 0.0);
}

#[test]
fn engagement_values() {
    let cfg = BoutConfig::default();
    let ego = at(0.0, 0.0, 0.0);
    assert!(engaged(
        &ego,
        &at(1.0, 0.0, std::f64::consts::PI),
        cfg.engage_distance,
        cfg.engage_facing_cos
    ));
    assert!(
        !engaged(
            &ego,
            &at(1.3, 0.0, std::f64::consts::PI),
            cfg.engage_distance,
            cfg.engage_facing_cos
        ),
        "too far"
    );
    assert!(
        !engaged(
            &ego,
            &at(0.4, 0.0, std::f64::consts::PI),
            cfg.engage_distance,
            cfg.engage_facing_cos
        ),
        "too close"
    );
    // Opponent 30° off the heading: cos 30° = 0.866 < 0.9.
    let off = at(30f64.to_radians().cos(), 30f64.to_radians().sin(), 0.0);
    assert!(!engaged(
        &ego,
        &off,
        cfg.engage_distance,
        cfg.engage_facing_cos
    ));
    let (d, c) = distance_and_facing(&ego, &off);
    assert!((d - 1.0).abs() < 1e-12 && (c - 30f64.to_radians().cos()).abs() < 1e-12);
}

#[test]
fn mpkpe_values() {
    let a = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0)];
    let b = [Vector3::new(0.0, 0.0, 0.03), Vector3::new(1.0, 0.04, 0.0)];
    assert!((mpkpe(&a, &b) - 35.0).abs() < 1e-9, "(30 + 40) / 2 mm");
}

#[test]
fn attempts_and_landing_rate() {
    let (speed, range) = (1.0, 0.8);
    let mut t = AttemptTracker::default();
    // Attempt 1 lands: fast approach in range, then a hit.
    for (v, d, hit) in [
        (0.2, 0.7, false),
        (1.5, 0.6, false),
        (2.0, 0.4, true),
        (0.1, 0.3, false),
    ] {
        t.update(v, d, hit, speed, range);
    }
    // Fast but out of range: no attempt.
    t.update(3.0, 1.0, false, speed, range);
    t.update(0.0, 1.0, false, speed, range);
    // Attempt 2 misses.
    for (v, d) in [(1.2, 0.7), (0.9, 0.5), (0.3, 0.45)] {
        t.update(v, d, false, speed, range);
    }
    // A hit without an attempt (slow push) does not count as landed.
    t.update(0.1, 0.3, true, speed, range);
    assert_eq!((t.attempts, t.landed), (2, 1));
    assert_eq!(t.rate(), 0.5);
}

#[test]
fn accumulator_combines_the_terms() {
    let cfg = BoutConfig::default();
    let mut acc = MetricsAccumulator::new(1);
    let ego = at(0.0, 0.0, 0.0);
    let tilted = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.8),
        UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0),
    );
    let opp = at(1.0, 0.0, std::f64::consts::PI);
    acc.push(
        &StepSample {
            root: &ego,
            opponent_root: Some(&opp),
            torque: &[0.0, 0.0],
            fists: &[(1.5, 0.5, None)],
        },
        &cfg,
    );
    acc.push(
        &StepSample {
            root: &tilted,
            opponent_root: Some(&opp),
            torque: &[3.0, 4.0],
            fists: &[(1.5, 0.4, Some(20.0))],
        },
        &cfg,
    );
    let m = acc.summary();
    assert_eq!(m.steps, 2);
    assert_eq!((m.hits, m.attempts, m.landed), (1, 1, 1));
    assert_eq!(m.landing_rate, 1.0);
    assert_eq!(m.engagement_rate, 1.0, "tilted ego still heads +x");
    assert!((m.base_stability - (1.0 + (-2.0f64).exp()) / 2.0).abs() < 1e-12);
    assert!((m.torque_smoothness - 5.0).abs() < 1e-12);
    assert_eq!(m.max_hit_force, 20.0);
}
