//! The rapier engine's two solver shortcuts: limit rows only for joints
//! beyond their limits (exact: same bits) and one compound collider per link
//! (fewer contact rows, same support).

use nalgebra::{UnitQuaternion, Vector3};
use striker_sim::arena::Gains;
use striker_sim::physics::{PhysicsEngine, RapierConfig, RapierEngine, RobotState, WorldVariation};
use striker_sim::robot::{RobotModel, g1};

fn home(model: &RobotModel, x: f64, yaw: f64) -> RobotState {
    let (z, q) = model.keyframe("home").unwrap();
    RobotState::at_rest(
        Vector3::new(x, 0.0, z),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        q,
    )
}

fn engine(model: &RobotModel, config: RapierConfig) -> RapierEngine {
    let states = [
        home(model, -0.35, 0.0),
        home(model, 0.35, std::f64::consts::PI),
    ];
    let variation = WorldVariation {
        ground_friction: 0.6,
        com_offsets: vec![],
    };
    RapierEngine::new(model, config, 0.005, &states, &variation)
}

fn state_bits(e: &RapierEngine, out: &mut Vec<u64>) {
    let mut s = home(&g1(), 0.0, 0.0);
    for r in 0..e.num_robots() {
        e.state(r, &mut s);
        out.extend(s.joint_pos.iter().chain(&s.joint_vel).map(|v| v.to_bits()));
        out.extend(
            s.root_pos
                .iter()
                .chain(s.root_lin_vel.iter())
                .map(|v| v.to_bits()),
        );
        out.extend(s.root_quat.coords.iter().map(|v| v.to_bits()));
    }
    out.extend(e.torques(0).iter().chain(e.torques(1)).map(|v| v.to_bits()));
}

/// Robot 0 swings every joint at its upper limit and beyond (stiff PD to
/// targets past the range), robot 1 goes limp and falls onto it: limits,
/// contacts between the robots and with the ground all act. Lazy and
/// always-on limit rows give the same bits at every step.
#[test]
fn lazy_joint_limits_give_the_same_bits() {
    let model = g1();
    let always = RapierConfig {
        lazy_joint_limits: false,
        ..RapierConfig::default()
    };
    let mut a = engine(&model, always);
    let mut b = engine(&model, RapierConfig::default());
    let stiff = Gains::from_armature(&model, 10.0, 2.0, 3.0);
    let zero = vec![0.0; model.num_joints()];
    let past: Vec<f64> = model
        .joints()
        .map(|j| j.range[1] + 0.3 * (j.range[1] - j.range[0]))
        .collect();
    for e in [&mut a, &mut b] {
        e.set_pd(0, &past, &stiff.kp, &stiff.kd);
        e.set_pd(1, &zero, &zero, &zero);
    }
    let (mut bits_a, mut bits_b) = (Vec::new(), Vec::new());
    let mut beyond_steps = 0;
    let mut s = home(&model, 0.0, 0.0);
    for step in 0..600 {
        a.step();
        b.step();
        bits_a.clear();
        bits_b.clear();
        state_bits(&a, &mut bits_a);
        state_bits(&b, &mut bits_b);
        assert!(bits_a == bits_b, "trajectories differ at step {step}");
        a.state(0, &mut s);
        if s.joint_pos
            .iter()
            .zip(model.joints())
            .any(|(q, j)| *q > j.range[1] as f32 as f64)
        {
            beyond_steps += 1;
        }
    }
    // Not vacuous: joints were pushed past their limits (and held there by
    // the limit rows) for most of the run.
    assert!(
        beyond_steps > 300,
        "only {beyond_steps} steps beyond a limit"
    );
}

/// Standing in `home` under the standing controller, with per-geom
/// colliders and with one compound per link: the merged soles give the
/// solver at most 4 ground points each (their 7 capsules give 3 each), and
/// the robots stand the same (pelvis heights within 5 mm after 2 s, ground
/// force = weight).
#[test]
fn merged_link_colliders_cut_contact_points_and_keep_the_support() {
    let model = g1();
    let stiff = Gains::from_armature(&model, 10.0, 2.0, 3.0);
    let (_, q) = model.keyframe("home").unwrap();
    let run = |merge: bool| {
        let mut e = engine(
            &model,
            RapierConfig {
                merge_link_colliders: merge,
                ..RapierConfig::default()
            },
        );
        for r in 0..2 {
            e.set_pd(r, &q, &stiff.kp, &stiff.kd);
        }
        for _ in 0..400 {
            e.step();
        }
        let mut s = home(&model, 0.0, 0.0);
        let heights: Vec<f64> = (0..2)
            .map(|r| {
                e.state(r, &mut s);
                s.root_pos.z
            })
            .collect();
        let ground: f64 = e.contacts().iter().map(|c| c.force).sum();
        (e.solver_contact_points(), heights, ground)
    };
    let (points_split, heights_split, ground_split) = run(false);
    let (points_merged, heights_merged, ground_merged) = run(true);
    let weight = 2.0 * model.total_mass() * 9.81;
    assert!(
        points_merged.ground <= 2 * 2 * 4,
        "{points_merged:?} solver points merged"
    );
    assert!(
        points_split.ground >= 3 * points_merged.ground,
        "{points_split:?} split vs {points_merged:?} merged"
    );
    for g in [ground_split, ground_merged] {
        assert!(
            (g - weight).abs() < 0.05 * weight,
            "ground {g} N vs {weight} N"
        );
    }
    for (a, b) in heights_split.iter().zip(&heights_merged) {
        assert!(*a > 0.7 && (a - b).abs() < 0.005, "pelvis {a} vs {b}");
    }
}
