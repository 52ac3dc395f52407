//! The built-in G1 description against the public MJCF, FK, and model checks.

use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use striker_sim::robot::{Kinematics, RobotModel, RobotPose, g1, import_mjcf};

fn reference_mjcf() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/reference/unitree_g1/g1.xml")
}

#[test]
fn mjcf_import_matches_builtin_g1() {
    let builtin = g1();
    let imported = import_mjcf(&reference_mjcf()).expect("import g1.xml");
    let (mb, mi) = (builtin.total_mass(), imported.total_mass());
    assert!(((mb - mi) / mb).abs() < 1e-6, "mass {mb} vs {mi}");
    assert!((mb - 33.34).abs() < 0.01, "G1 mass {mb}");
    assert_eq!(builtin.num_joints(), 29);
    let (jb, ji): (Vec<_>, Vec<_>) = (builtin.joints().collect(), imported.joints().collect());
    assert_eq!(jb.len(), ji.len());
    for (a, b) in jb.iter().zip(&ji) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.axis, b.axis, "{}", a.name);
        assert_eq!(a.range, b.range, "{}", a.name);
    }
    assert_eq!(builtin.contact_excludes, imported.contact_excludes);
    for (a, b) in builtin.links.iter().zip(&imported.links) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.geoms.len(), b.geoms.len(), "colliders of {}", a.name);
    }

    let (kb, ki) = (Kinematics::new(&builtin), Kinematics::new(&imported));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for _ in 0..100 {
        let joints = jb
            .iter()
            .map(|j| rng.random_range(j.range[0]..j.range[1]))
            .collect();
        let pose = RobotPose {
            root_pos: Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(0.0..1.0),
            ),
            root_quat: UnitQuaternion::from_euler_angles(
                rng.random_range(-3.0..3.0),
                rng.random_range(-1.5..1.5),
                rng.random_range(-3.0..3.0),
            ),
            joints,
        };
        for (a, b) in kb.forward(&pose).iter().zip(ki.forward(&pose)) {
            assert!((a.translation.vector - b.translation.vector).norm() < 1e-6);
            assert!(a.rotation.angle_to(&b.rotation) < 1e-6);
        }
    }
}

#[test]
fn fk_places_feet_on_the_ground_in_the_home_pose() {
    let m = g1();
    let (z, q) = m.keyframe("home").unwrap();
    let pose = RobotPose {
        root_pos: Vector3::new(0.0, 0.0, z),
        root_quat: UnitQuaternion::identity(),
        joints: q,
    };
    let world = Kinematics::new(&m).forward(&pose);
    for foot in ["left_ankle_roll_link", "right_ankle_roll_link"] {
        let i = m.link_index(foot).unwrap();
        let h = striker_sim::robot::link_min_z(&m, i, &world[i]);
        assert!(h.abs() < 0.05, "{foot} sole at {h} m in the home pose");
    }
}

#[test]
fn toml_round_trip_and_validation_errors() {
    let m = g1();
    let again = RobotModel::from_toml_str(&m.to_toml_string(), "mem").unwrap();
    assert_eq!(m, again);

    let mut bad = m.clone();
    bad.links[3].parent = Some("nowhere".into());
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("nowhere") && e.contains(&m.links[3].name), "{e}");

    let mut bad = m.clone();
    bad.links[5].joint.as_mut().unwrap().axis = [0.0, 2.0, 0.0];
    assert!(bad.validate().unwrap_err().to_string().contains("axis"));

    let mut bad = m.clone();
    bad.links[2].inertial.mass = f64::NAN;
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("non-finite")
    );

    let e = RobotModel::from_toml_str("name = 3", "x.toml")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("x.toml"), "{e}");
}

#[test]
fn mjcf_import_rejects_unsupported_colliders() {
    let xml = r#"<mujoco model="boxy"><worldbody><body name="a"><freejoint/>
        <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
        <geom name="crate" type="box" size="0.1 0.1 0.1"/></body></worldbody></mujoco>"#;
    let e = striker_sim::robot::import_mjcf_str(xml, std::path::Path::new("."), "boxy.xml")
        .unwrap_err();
    assert!(e.to_string().contains("crate"), "{e}");
}
