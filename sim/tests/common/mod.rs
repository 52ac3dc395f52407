//! Shared by the engine-behaviour tests: the `per_engine!` macro runs a
//! test function once per physics engine in this build.

/// For each `name`, a `#[test]` in module `rapier` (and, with the `mujoco`
/// feature, in module `mujoco`) calling `name(EngineKind::...)`.
#[macro_export]
macro_rules! per_engine {
    ($($name:ident),* $(,)?) => {
        mod rapier {
            $(#[test] fn $name() { super::$name(striker_sim::arena::EngineKind::Rapier) })*
        }
        #[cfg(feature = "mujoco")]
        mod mujoco {
            $(#[test] fn $name() { super::$name(striker_sim::arena::EngineKind::Mujoco) })*
        }
    };
}

/// Joint targets of a straight lead-hand (left) punch to the chest.
#[allow(dead_code)] // not every test file strikes
pub fn punch_pose(a: &striker_sim::arena::Arena, amount: f64) -> Vec<f64> {
    let m = a.model();
    let mut q = a.default_joint_pos().to_vec();
    for (name, value) in [
        ("left_shoulder_pitch_joint", -2.0),
        ("left_shoulder_roll_joint", 0.0),
        ("left_elbow_joint", 1.5),
        ("waist_pitch_joint", 0.5),
    ] {
        let j = m.joint_index(name).unwrap();
        q[j] += amount * (value - q[j]);
    }
    q
}
