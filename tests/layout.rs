//! The crate layout's rule: the actor never depends on the learner (nor on
//! what only the learner needs: the PNG plotter and its fontconfig). Asked
//! of cargo itself, over the normal (non-dev) dependency tree.

use std::process::Command;

fn tree(package: &str) -> Vec<String> {
    let out = Command::new(env!("CARGO"))
        .args([
            "tree",
            "--offline",
            "-q",
            "-e",
            "normal",
            "--prefix",
            "none",
            "-p",
            package,
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run cargo tree");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| l.split_whitespace().next().unwrap_or("").to_string())
        .collect()
}

#[test]
fn the_actor_depends_on_neither_the_learner_nor_the_plotter() {
    let actor = tree("striker-actor");
    assert!(actor.iter().any(|c| c == "striker-tasks"), "{actor:?}");
    for banned in ["striker-learner", "plotters", "yeslogic-fontconfig-sys"] {
        assert!(
            !actor.iter().any(|c| c == banned),
            "striker-actor pulls in {banned}"
        );
    }
    // The task crate needs the codec only, not the transports.
    let tasks = tree("striker-tasks");
    for banned in ["striker-learner", "plotters", "zenoh", "iceoryx2"] {
        assert!(
            !tasks.iter().any(|c| c == banned),
            "striker-tasks pulls in {banned}"
        );
    }
}
