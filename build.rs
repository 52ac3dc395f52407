//! The `striker` binary (and this package's tests) find libmujoco at run
//! time through an rpath to the folder it was linked from (see
//! `sim/build_rpath.rs`).
fn main() {
    striker_rpath();
}

include!("sim/build_rpath.rs");
