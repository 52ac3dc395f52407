//! With the `mujoco` feature, binaries and tests find libmujoco at run time
//! through an rpath to the folder they were linked against.
fn main() {
    striker_rpath();
}

include!("sim/build_rpath.rs");
