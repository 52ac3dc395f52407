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
