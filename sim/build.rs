//! Tests of the `mujoco` engine find libmujoco at run time through an rpath
//! to the folder it was linked from (see `build_rpath.rs`).
fn main() {
    striker_rpath();
}

include!("build_rpath.rs");
