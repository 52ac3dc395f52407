//! Tests and examples that link the `mujoco` engine (through feature
//! unification) find libmujoco through an rpath.
fn main() {
    striker_rpath();
}

include!("../sim/build_rpath.rs");
