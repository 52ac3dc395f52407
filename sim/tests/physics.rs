//! The rapier engine: joint frames, standing, falling, determinism.

use nalgebra::{UnitQuaternion, Vector3};
use striker_sim::arena::Gains;
use striker_sim::physics::{PhysicsEngine, RapierConfig, RapierEngine, RobotState, WorldVariation};
use striker_sim::robot::{Kinematics, RobotPose, g1};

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

#[test]
fn link_poses_match_fk_after_build() {
    let m = g1();
    let s = home(0.3);
    let e = RapierEngine::new(
        &m,
        RapierConfig::default(),
        0.005,
        &[s.clone()],
        &variation(),
    );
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

#[test]
fn torques_respect_limits_and_contacts_report_the_weight() {
    let m = g1();
    let s = home(0.0);
    let mut e = RapierEngine::new(
        &m,
        RapierConfig::default(),
        0.005,
        &[s.clone()],
        &variation(),
    );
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
