//! With the `mujoco` feature, tests find libmujoco at run time through an
//! rpath to the folder they were linked against.
fn main() {
    striker_rpath();
}

include!("build_rpath.rs");
