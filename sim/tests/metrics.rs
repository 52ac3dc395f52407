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
    // The tilted ego's x axis is vertical: the tie-break heading (its y axis
    // turned −90°) is its own yaw, +x, toward the opponent.
    assert_eq!(m.engagement_rate, 1.0);
    assert!((m.base_stability - (1.0 + (-2.0f64).exp()) / 2.0).abs() < 1e-12);
    assert!((m.torque_smoothness - 5.0).abs() < 1e-12);
    assert_eq!(m.max_hit_force, 20.0);
}

/// A pose at `(x, y)` with yaw `yaw`, then pitched by `pitch` about its own y axis.
fn pitched(x: f64, y: f64, yaw: f64, pitch: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, 0.3),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw)
            * UnitQuaternion::from_euler_angles(0.0, pitch, 0.0),
    )
}

/// Regression: with the pelvis x axis vertical the heading fell back to the
/// world +x axis, robot 0's spawn direction, so of two robots lying face
/// down toward each other robot 0 counted as facing its opponent and robot
/// 1 as facing away. The tie-break now depends only on each robot's own
/// orientation: both count alike, in any world orientation of the scene.
#[test]
fn heading_tie_break_treats_both_robots_alike() {
    use std::f64::consts::{FRAC_PI_2, PI};
    let cfg = BoutConfig::default();
    for pitch in [FRAC_PI_2, -FRAC_PI_2] {
        for yaw in [0.0, 0.7, FRAC_PI_2, 2.0, PI, -1.1] {
            let (c, s) = (f64::cos(yaw), f64::sin(yaw));
            // The whole scene turned by `yaw`: robot 0 at the origin facing
            // robot 1, 1 m away, facing back; both pitched 90°.
            let r0 = pitched(0.0, 0.0, yaw, pitch);
            let r1 = pitched(c, s, yaw + PI, pitch);
            let x_axis = r0.rotation * Vector3::x();
            assert!(x_axis.z.abs() > 1.0 - 1e-12, "x axis vertical");
            let (d0, c0) = distance_and_facing(&r0, &r1);
            let (d1, c1) = distance_and_facing(&r1, &r0);
            assert!((d0 - 1.0).abs() < 1e-12 && (d1 - 1.0).abs() < 1e-12);
            assert!(
                (c0 - c1).abs() < 1e-12,
                "pitch {pitch}, yaw {yaw}: robot 0 facing {c0}, robot 1 facing {c1}"
            );
            assert!(
                (c0 - 1.0).abs() < 1e-12,
                "each faces the other by its yaw: {c0}"
            );
            assert_eq!(
                engaged(&r0, &r1, cfg.engage_distance, cfg.engage_facing_cos),
                engaged(&r1, &r0, cfg.engage_distance, cfg.engage_facing_cos)
            );
            // The heading turns with the robot: equivariant under the scene's yaw.
            let h = heading(&r0.rotation);
            assert!(
                (h - Vector3::new(c, s, 0.0)).norm() < 1e-12,
                "{h:?} at yaw {yaw}"
            );
        }
    }
}

#[test]
fn heading_is_the_projected_x_axis_when_it_is_not_vertical() {
    // Pitched 60° forward, yaw 0.4: the projection of x is along the yaw.
    let q = pitched(0.0, 0.0, 0.4, 60f64.to_radians()).rotation;
    let h = heading(&q);
    assert!((h - Vector3::new(0.4f64.cos(), 0.4f64.sin(), 0.0)).norm() < 1e-12);
    // Just above the tie-break's threshold the projection still decides:
    // pitched past vertical by a little, x projects backwards.
    let tilt = 2.0 * HEADING_MIN_PROJECTION;
    let q = pitched(0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2 + tilt).rotation;
    assert!((heading(&q) - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-9);
}
