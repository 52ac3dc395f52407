// Shared by the build scripts of the packages whose binaries and tests may
// link libmujoco (root, `sim`, `learner`; `include!`d): adds an rpath to
// `MUJOCO_DYNAMIC_LINK_DIR` (set by .cargo/config.toml) so that they load it
// without LD_LIBRARY_PATH, which cargo overrides for the processes it
// starts. `cargo::rustc-link-arg` reaches only the package's own binaries,
// tests and examples, hence one call per package; the rpath is harmless
// where the `mujoco` feature is off and nothing links the library.
fn striker_rpath() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
