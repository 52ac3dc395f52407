//! Each physics engine behind `PhysicsEngine`: link frames against the
//! model's forward kinematics, torque limits, ground force = weight, and
//! state round trips (velocities included) through `reset`.

mod common;

use nalgebra::{UnitQuaternion, Vector3};
use striker_sim::arena::{ArenaConfig, EngineKind, Gains, new_engine};
use striker_sim::physics::{PhysicsEngine, RobotState, WorldVariation};
use striker_sim::robot::{Kinematics, RobotPose, g1};

per_engine!(
    link_poses_match_fk_after_build,
    torques_respect_limits_and_contacts_report_the_weight,
    reset_round_trips_the_state,
);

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
