//! The rapier engine: joint frames, standing, falling, determinism.

use nalgebra::{UnitQuaternion, Vector3};
use striker_sim::physics::{PhysicsEngine, RapierConfig, RapierEngine, RobotState, WorldVariation};
use striker_sim::robot::{Kinematics, RobotPose, g1};

fn gains(factor: f64) -> (Vec<f64>, Vec<f64>) {
    let w = 2.0 * std::f64::consts::PI * 10.0 * factor;
    let m = g1();
    let kp = m.joints().map(|j| j.armature * w * w).collect();
    let kd = m.joints().map(|j| 2.0 * j.armature * 2.0 * w).collect();
    (kp, kd)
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
fn stands_with_stiff_pd() {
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
    e.set_pd(0, &s.joint_pos, &kp, &kd);
    let mut st = s.clone();
    for i in 0..2000 {
        e.step();
        if i % 200 == 199 {
            e.state(0, &mut st);
            eprintln!("t={:.1} z={:.4}", (i + 1) as f64 * 0.005, st.root_pos.z);
        }
    }
    e.state(0, &mut st);
    assert!(st.root_pos.z > 0.6, "pelvis {}", st.root_pos.z);
}
