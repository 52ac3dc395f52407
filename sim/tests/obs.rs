//! Observation layout and contents.

use nalgebra::{UnitQuaternion, Vector3};
use striker_sim::arena::{Arena, ArenaConfig};
use striker_sim::obs::{ObsLayout, write_reference};
use striker_sim::robot::RobotPose;
use striker_sim::robot::g1;

#[test]
fn layout_sizes_match_what_is_written() {
    let a = Arena::new(&g1(), ArenaConfig::default(), 0).unwrap();
    let (p, g) = (ObsLayout::proprio(29), ObsLayout::goal(2));
    assert_eq!(
        (p.size(), g.size(), ObsLayout::reference(29, 3).size()),
        (93, 12, 114)
    );
    let prev = vec![0.5; 29];
    let mut out = Vec::new();
    a.observe(0, &prev, &mut out);
    assert_eq!(out.len(), p.size() + g.size());
    // At spawn: joints at the default pose, upright, at rest.
    assert!(out[..58].iter().all(|v| v.abs() < 1e-4));
    let grav = &out[61..64];
    assert!((grav[2] + 1.0).abs() < 1e-4, "{grav:?}");
    assert!(out[64..93].iter().all(|v| *v == 0.5));
    // Robots 1 m apart facing each other: the opponent torso is ahead (+x)
    // for both robots, by the same amount (mirror symmetry).
    let mut other = Vec::new();
    a.observe(1, &prev, &mut other);
    for k in 0..2 {
        let ego = &out[93 + 3 * k..96 + 3 * k];
        assert!(
            ego[0] > 0.5 && ego[0] < 1.1,
            "fist {k} → opponent torso {ego:?}"
        );
        assert!((ego[0] - other[93 + 3 * k]).abs() < 1e-3);
    }
}

#[test]
fn reference_window_is_relative_to_the_current_root() {
    let m = g1();
    let (z, q) = m.keyframe("home").unwrap();
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5);
    let state =
        striker_sim::physics::RobotState::at_rest(Vector3::new(1.0, 2.0, z), yaw, q.clone());
    let target = RobotPose {
        root_pos: Vector3::new(1.0, 2.0, z) + yaw * Vector3::new(0.1, 0.0, 0.0),
        root_quat: yaw,
        joints: q.clone(),
    };
    let mut out = Vec::new();
    write_reference(&state, &q, &[target], &mut out);
    assert_eq!(out.len(), 38);
    assert!(out[..29].iter().all(|v| *v == 0.0));
    let p = &out[29..32];
    assert!(
        (p[0] - 0.1).abs() < 1e-6 && p[1].abs() < 1e-6 && p[2].abs() < 1e-6,
        "{p:?}"
    );
    let r = &out[32..38];
    for (a, b) in r.iter().zip([1.0, 0.0, 0.0, 0.0, 1.0, 0.0]) {
        assert!((a - b).abs() < 1e-6, "{r:?}");
    }
}
