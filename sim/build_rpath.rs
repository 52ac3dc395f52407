// Shared by the root and `sim` build scripts (`include!`d): with the
// `mujoco` feature, adds an rpath to `MUJOCO_DYNAMIC_LINK_DIR` (set by
// .cargo/config.toml) so that binaries and tests load libmujoco without
// LD_LIBRARY_PATH. `cargo::rustc-link-arg` reaches only the package's own
// binaries, tests and examples, hence one call per package.
fn striker_rpath() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_none() {
        return;
    }
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
