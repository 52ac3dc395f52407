//! Each physics engine behind `PhysicsEngine`: link frames against the
//! model's forward kinematics, torque limits, ground force = weight (the
//! normal force, also while sliding), state round trips (velocities
//! included) through `reset`, and the contact filter.

mod common;

use nalgebra::{UnitQuaternion, Vector3};
use striker_sim::arena::{ArenaConfig, BoutConfig, BoutRules, EngineKind, Gains, new_engine};
use striker_sim::physics::{Body, PhysicsEngine, RobotState, WorldVariation};
use striker_sim::robot::{Kinematics, RobotPose, g1};

per_engine!(
    link_poses_match_fk_after_build,
    torques_respect_limits_and_contacts_report_the_weight,
    reset_round_trips_the_state,
    the_contact_filter_reads_back_only_the_selected_pairs,
);

/// On rapier; MuJoCo's pyramidal-cone contacts throw the shoved robot into
/// a hop (the normal force spikes, then is zero in flight), so its
/// counterpart checks the normal force against the solver's own pyramid
/// forces instead (`contact_forces_are_the_normal_force_of_the_solver` in
/// `sim/src/physics/mujoco.rs`).
#[test]
fn rapier_contact_force_is_the_normal_force_of_a_sliding_robot() {
    contact_force_is_the_normal_force_of_a_sliding_robot(EngineKind::Rapier);
}

fn engine(kind: EngineKind, states: &[RobotState]) -> Box<dyn PhysicsEngine> {
    let config = ArenaConfig {
        engine: kind,
        ..ArenaConfig::default()
    };
    new_engine(&g1(), &config, states, &variation()).unwrap()
}

fn gains(factor: f64) -> (Vec<f64>, Vec<f64>) {
    let g = Gains::from_armature(&g1(), 10.0, 2.0, factor);
    (g.kp, g.kd)
}

fn home(x: f64) -> RobotState {
    let (z, q) = g1().keyframe("home").unwrap();
    RobotState::at_rest(Vector3::new(x, 0.0, z), UnitQuaternion::identity(), q)
}

fn variation() -> WorldVariation {
    WorldVariation {
        ground_friction: 0.6,
        com_offsets: vec![],
    }
}

fn link_poses_match_fk_after_build(kind: EngineKind) {
    let m = g1();
    let s = home(0.3);
    let e = engine(kind, std::slice::from_ref(&s));
    let mut poses = Vec::new();
    e.link_poses(0, &mut poses);
    let fk = Kinematics::new(&m).forward(&RobotPose {
        root_pos: s.root_pos,
        root_quat: s.root_quat,
        joints: s.joint_pos.clone(),
    });
    for (i, (a, b)) in poses.iter().zip(&fk).enumerate() {
        let d = (a.translation.vector - b.translation.vector).norm();
        assert!(d < 1e-5, "{}: {d}", m.links[i].name);
    }
    let mut st = s.clone();
    e.state(0, &mut st);
    for (a, b) in st.joint_pos.iter().zip(&s.joint_pos) {
        assert!((a - b).abs() < 1e-6);
    }
}

fn torques_respect_limits_and_contacts_report_the_weight(kind: EngineKind) {
    let m = g1();
    let s = home(0.0);
    let mut e = engine(kind, std::slice::from_ref(&s));
    let (kp, kd) = gains(3.0);
    // Targets far off: every actuator saturates at its limit.
    let far: Vec<f64> = m.joints().map(|j| j.range[1]).collect();
    e.set_pd(0, &s.joint_pos, &kp, &kd);
    for _ in 0..100 {
        e.step();
    }
    // Standing still: ground contact forces carry the robot's weight.
    let total: f64 = e.contacts().iter().map(|c| c.force).sum();
    let weight = m.total_mass() * 9.81;
    assert!(
        (total - weight).abs() < 0.05 * weight,
        "ground force {total} N vs weight {weight} N"
    );
    e.set_pd(0, &far, &kp, &kd);
    e.step();
    for (t, j) in e.torques(0).iter().zip(m.joints()) {
        assert!(t.abs() <= j.torque_limit + 1e-9, "{}: {t}", j.name);
    }
    let saturated = e
        .torques(0)
        .iter()
        .zip(m.joints())
        .filter(|(t, j)| (t.abs() - j.torque_limit).abs() < 1e-9)
        .count();
    assert!(saturated > 20, "only {saturated} joints saturated");
}

fn reset_round_trips_the_state(kind: EngineKind) {
    let m = g1();
    let mut s = home(0.2);
    s.root_quat = UnitQuaternion::from_euler_angles(0.05, -0.03, 0.7);
    s.root_lin_vel = Vector3::new(0.3, -0.2, 0.1);
    s.root_ang_vel = Vector3::new(0.4, 0.5, -0.6);
    for (k, v) in s.joint_vel.iter_mut().enumerate() {
        *v = 0.1 * (k as f64 - 14.0);
    }
    let other = home(-0.8);
    let mut e = engine(kind, &[other.clone(), other]);
    e.reset(&[home(-0.8), s.clone()], &variation());
    let mut got = s.clone();
    e.state(1, &mut got);
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5);
    assert!(
        close(got.root_pos.as_slice(), s.root_pos.as_slice()),
        "{got:?}"
    );
    assert!(got.root_quat.angle_to(&s.root_quat) < 1e-5, "{got:?}");
    assert!(
        close(got.root_lin_vel.as_slice(), s.root_lin_vel.as_slice()),
        "{got:?}"
    );
    assert!(
        close(got.root_ang_vel.as_slice(), s.root_ang_vel.as_slice()),
        "{got:?}"
    );
    assert!(close(&got.joint_pos, &s.joint_pos) && close(&got.joint_vel, &s.joint_vel));
    // The root velocity carries the links along: after one step the
    // pelvis moved by about v·dt (gravity adds ½·g·dt² = 0.1 mm).
    e.step();
    e.state(1, &mut got);
    let moved = got.root_pos - s.root_pos;
    let want = s.root_lin_vel * e.dt();
    assert!(
        (moved - want).norm() < 1e-3,
        "moved {moved:?}, want {want:?}"
    );
    assert_eq!(m.num_joints(), got.joint_pos.len());
}

/// Lets a limp robot fall and come to rest on the ground (3 s).
fn lying(kind: EngineKind) -> Box<dyn PhysicsEngine> {
    let s = home(0.0);
    let mut e = engine(kind, std::slice::from_ref(&s));
    let zero = vec![0.0; s.joint_pos.len()];
    e.set_pd(0, &s.joint_pos, &zero, &zero);
    for _ in 0..600 {
        e.step();
    }
    e
}

/// A robot lying on the ground and shoved sideways slides with kinetic
/// friction μ·N (μ = 0.6): the normal force reads its weight, |normal +
/// friction| would read √(1 + μ²) ≈ 1.17 times it.
fn contact_force_is_the_normal_force_of_a_sliding_robot(kind: EngineKind) {
    let m = g1();
    let mut e = lying(kind);
    let weight = m.total_mass() * 9.81;
    let mut s = home(0.0);
    e.state(0, &mut s);
    assert!(s.root_pos.z < 0.3, "lying: pelvis {} m", s.root_pos.z);
    e.push(0, Vector3::new(2.0, 0.0, 0.0));
    e.state(0, &mut s);
    let (x0, v0) = (s.root_pos.x, s.root_lin_vel.x);
    let steps = 20;
    let mut sum = 0.0;
    for _ in 0..steps {
        e.step();
        sum += e
            .contacts()
            .iter()
            .filter(|c| c.a == Body::Ground)
            .map(|c| c.force)
            .sum::<f64>();
    }
    e.state(0, &mut s);
    let (slid, v1) = (s.root_pos.x - x0, s.root_lin_vel.x);
    let mean = sum / steps as f64;
    println!(
        "{kind}: slid {slid:.3} m, vx {v0:.2} -> {v1:.2} m/s, mean ground force {mean:.1} N, \
         weight {weight:.1} N"
    );
    // It slid the whole time (friction acting at every contact) ...
    assert!(slid > 0.1 && v1 > 0.3, "slid {slid} m, vx {v1} m/s");
    assert!(v0 - v1 > 0.3, "friction slowed it: {v0} -> {v1} m/s");
    // ... and the reported force is the normal one.
    assert!(
        (mean - weight).abs() < 0.06 * weight,
        "mean ground force {mean} N vs weight {weight} N"
    );
}

/// With the bout rules' filter an engine reports exactly the selected
/// pairs of what it reports unfiltered (bit for bit), and nothing else: no
/// foot–ground contacts, but the fallen robot's other links on the ground.
fn the_contact_filter_reads_back_only_the_selected_pairs(kind: EngineKind) {
    let m = g1();
    let rules = BoutRules::new(&m, &BoutConfig::default()).unwrap();
    let filter = rules.contact_filter();
    let s = home(0.0);
    let zero = vec![0.0; s.joint_pos.len()];
    let mut all = engine(kind, std::slice::from_ref(&s));
    let mut some = engine(kind, std::slice::from_ref(&s));
    some.set_contact_filter(&filter);
    let (mut dropped, mut kept) = (0, 0);
    for e in [&mut all, &mut some] {
        e.set_pd(0, &s.joint_pos, &zero, &zero);
    }
    for _ in 0..400 {
        all.step();
        some.step();
        let want: Vec<_> = all
            .contacts()
            .iter()
            .filter(|c| filter.wants(c.a, c.b))
            .copied()
            .collect();
        assert_eq!(some.contacts(), &want[..]);
        dropped += all.contacts().len() - want.len();
        kept += want.len();
    }
    assert!(dropped > 0, "foot contacts were left out");
    assert!(kept > 0, "the fallen robot's links on the ground were kept");
    let foot = m.link_index("left_ankle_roll_link").unwrap();
    assert!(!filter.wants(
        Body::Ground,
        Body::Link {
            robot: 0,
            link: foot
        }
    ));
}
