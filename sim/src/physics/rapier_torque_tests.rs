//! The reported joint torques against the impulse rapier's solver applied.
//!
//! Ground truth: a robot floating in zero gravity, starting at rest, with
//! no contacts (self-collisions off, far above the ground). Over one step
//! the only generalised impulses are the motors', and rapier changes the
//! velocity by the inverse of the multibody's augmented mass matrix `M`
//! (the one the constraint rows were solved with), so the applied motor
//! impulse is `M·v₁` and the applied torque `M·v₁ / dt`, read on each
//! joint's DoF (the free base's six entries must be ~0: nothing else
//! pushes).

use super::*;
use crate::arena::Gains;

const DT: f64 = 0.005;

struct Case {
    /// Largest |reported − applied| over the joints, N·m.
    reported_error: f64,
    /// Largest |post-step PD − applied| (what the engine reported before), N·m.
    post_step_error: f64,
    /// Largest |applied| on the free base's DoFs (should be ~0).
    base_residual: f64,
    /// Largest |applied| over the joints, N·m.
    largest: f64,
    saturated: usize,
}

/// One step from rest toward `offset`-shifted targets at the standing gains.
fn one_step(offset: f64) -> Case {
    let model = crate::robot::g1();
    let (z, q) = model.keyframe("home").expect("home keyframe");
    let state = RobotState::at_rest(
        Vector3::new(0.0, 0.0, z + 2.0),
        UnitQuaternion::identity(),
        q.clone(),
    );
    let config = RapierConfig {
        self_collisions: false,
        ..RapierConfig::default()
    };
    let variation = WorldVariation {
        ground_friction: 0.6,
        com_offsets: vec![],
    };
    let mut e = RapierEngine::new(&model, config, DT, &[state], &variation);
    e.world.gravity = Vector::ZERO;
    let g = Gains::from_armature(&model, 10.0, 2.0, 3.0);
    // Alternate signs so the joints pull against each other through the
    // coupled mass matrix, the hard case for PGS.
    let targets: Vec<f64> = q
        .iter()
        .enumerate()
        .map(|(k, v)| v + if k % 2 == 0 { offset } else { -offset })
        .collect();
    e.set_pd(0, &targets, &g.kp, &g.kd);
    e.step();

    let h = &e.robots[0];
    let mb = multibody(&e.world.multibody_joints, h);
    let lu = mb.inv_augmented_mass();
    let mut m = lu.l() * lu.u();
    lu.p().inv_permute_rows(&mut m);
    assert_eq!(
        m.nrows(),
        mb.ndofs(),
        "no DoF was removed from the mass matrix"
    );
    let v1 = mb.generalized_velocity().clone_owned();
    let applied = (&m * &v1).map(|x| x as f64 / DT);

    let mut case = Case {
        reported_error: 0.0,
        post_step_error: 0.0,
        base_residual: (0..6).map(|i| applied[i].abs()).fold(0.0, f64::max),
        largest: 0.0,
        saturated: 0,
    };
    for (k, j) in model.joints().enumerate() {
        let truth = applied[h.dofs[k]];
        let q1 = mb.link(h.mb_links[k + 1]).expect("link").joint().coords()[3] as f64;
        let v = v1[h.dofs[k]] as f64;
        let post =
            (g.kp[k] * (targets[k] - q1) - g.kd[k] * v).clamp(-j.torque_limit, j.torque_limit);
        case.reported_error = case.reported_error.max((e.torques[0][k] - truth).abs());
        case.post_step_error = case.post_step_error.max((post - truth).abs());
        case.largest = case.largest.max(truth.abs());
        if (truth.abs() - j.torque_limit).abs() < 1e-3 * j.torque_limit {
            case.saturated += 1;
        }
    }
    println!(
        "offset {offset} rad: |applied| up to {:.2} N·m ({} joints at the limit), reported \
         error {:.2e} N·m, post-step PD error {:.2e} N·m, base residual {:.1e}",
        case.largest, case.saturated, case.reported_error, case.post_step_error, case.base_residual
    );
    case
}

/// The ground truth holds (nothing but the motors moved the base) and the
/// reported torques are within 2 % of the largest applied one.
fn assert_reported_matches_applied(c: &Case) {
    assert!(
        c.base_residual < 1e-2 * c.largest,
        "truth: base {}",
        c.base_residual
    );
    assert!(
        c.reported_error < 0.02 * c.largest,
        "reported torque off the solver's by {} N·m (largest {})",
        c.reported_error,
        c.largest
    );
}

/// Measured (this build): reported 0.038 N·m off, the post-step PD
/// 0.043 N·m, largest torque 9.1 N·m.
#[test]
fn applied_torque_matches_the_solver_impulse_below_the_limits() {
    let c = one_step(0.02);
    assert_eq!(c.saturated, 0, "small offsets stay below the torque limits");
    assert!(c.largest > 1.0, "the motors push: {} N·m", c.largest);
    assert_reported_matches_applied(&c);
    assert!(
        c.reported_error < c.post_step_error,
        "the post-step PD ({} N·m off) should be the worse estimate ({} N·m)",
        c.post_step_error,
        c.reported_error
    );
}

/// Measured (this build): 6e-4 N·m off, 25 of 29 motors at their limit.
#[test]
fn applied_torque_matches_the_solver_impulse_at_the_limits() {
    let c = one_step(1.0);
    assert!(c.saturated > 0, "large offsets saturate some motors");
    assert_reported_matches_applied(&c);
}
