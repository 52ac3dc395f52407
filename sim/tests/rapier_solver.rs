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

/// Two robots facing each other, `distance` apart.
fn engine(model: &RobotModel, config: RapierConfig, distance: f64) -> RapierEngine {
    let states = [
        home(model, -distance / 2.0, 0.0),
        home(model, distance / 2.0, std::f64::consts::PI),
    ];
    let variation = WorldVariation {
        ground_friction: 0.6,
        com_offsets: vec![],
    };
    RapierEngine::new(model, config, 0.005, &states, &variation)
}

fn with_merge(model: &RobotModel, merge: bool, distance: f64) -> RapierEngine {
    let config = RapierConfig {
        merge_link_colliders: merge,
        ..RapierConfig::default()
    };
    engine(model, config, distance)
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
    let mut a = engine(&model, always, 0.7);
    let mut b = engine(&model, RapierConfig::default(), 0.7);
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
        let mut e = with_merge(&model, merge, 0.7);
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

/// Dynamics on the merged soles: under the standing controller robot 0 is
/// pushed sideways (0.2 m/s) and recovers, robot 1 (3 m away) goes limp
/// and falls. Per-geom and merged colliders give the same motion in
/// summary: the push's peak lateral excursion and the standing sway's
/// fore-aft range agree within 25 % (the sway is lightly damped, so its
/// phase drifts apart: the paths themselves differ by ~1.5 cm at times),
/// the mean pelvis height within 2 mm, and the limp robot reaches the
/// ground (pelvis < 0.3 m) within 50 ms of each other.
#[test]
fn merged_link_colliders_keep_push_recovery_and_falls() {
    let model = g1();
    let stiff = Gains::from_armature(&model, 10.0, 2.0, 3.0);
    let (_, q) = model.keyframe("home").unwrap();
    let zero = vec![0.0; model.num_joints()];
    let run = |merge: bool| {
        let mut e = with_merge(&model, merge, 3.0);
        e.set_pd(0, &q, &stiff.kp, &stiff.kd);
        e.set_pd(1, &zero, &zero, &zero);
        let mut s = home(&model, 0.0, 0.0);
        let (mut path, mut fell_at) = (Vec::new(), None);
        for step in 0..600 {
            if step == 100 {
                e.push(0, Vector3::new(0.0, 0.2, 0.0));
            }
            e.step();
            e.state(0, &mut s);
            path.push(s.root_pos);
            e.state(1, &mut s);
            if fell_at.is_none() && s.root_pos.z < 0.3 {
                fell_at = Some(step as f64 * 0.005);
            }
        }
        let lateral = path[100..300]
            .iter()
            .map(|p| (p.y - path[100].y).abs())
            .fold(0.0, f64::max);
        let (lo, hi) = path.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
            (lo.min(p.x), hi.max(p.x))
        });
        let mean_z = path.iter().map(|p| p.z).sum::<f64>() / path.len() as f64;
        let end_z = path.last().unwrap().z;
        let fell_at = fell_at.expect("the limp robot falls within 3 s");
        (lateral, hi - lo, mean_z, end_z, fell_at)
    };
    let split = run(false);
    let merged = run(true);
    let within = |a: f64, b: f64, rel: f64| (a - b).abs() <= rel * a.max(b);
    assert!(
        split.0 > 0.01,
        "the push moved the pelvis only {} m",
        split.0
    );
    assert!(
        split.3 > 0.7 && merged.3 > 0.7,
        "pushed robot fell: {split:?} {merged:?}"
    );
    assert!(
        within(split.0, merged.0, 0.25),
        "lateral excursion {split:?} vs {merged:?}"
    );
    assert!(
        within(split.1, merged.1, 0.25),
        "fore-aft sway {split:?} vs {merged:?}"
    );
    assert!(
        (split.2 - merged.2).abs() < 0.002,
        "mean height {split:?} vs {merged:?}"
    );
    assert!(
        (split.4 - merged.4).abs() < 0.05,
        "falls {split:?} vs {merged:?}"
    );
}
