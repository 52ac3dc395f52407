//! The Python references of the league's tests.

/// Whether `STRIKER_SKIP_PYTHON=1` asks to skip the Python references
/// (said on stderr, with `what` is skipped).
pub fn skip_python(what: &str) -> bool {
    let skip = std::env::var("STRIKER_SKIP_PYTHON").as_deref() == Ok("1");
    if skip {
        eprintln!("STRIKER_SKIP_PYTHON=1: skipping {what}");
    }
    skip
}

/// Runs `script` with python3 and parses the JSON list of numbers it prints;
/// `needs` names the packages for the message when it cannot run.
pub fn python_floats(script: &str, needs: &str) -> Vec<f64> {
    let out = std::process::Command::new("python3")
        .args(["-c", script])
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "python3 with {needs} is needed (pip install {needs}, or STRIKER_SKIP_PYTHON=1): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}
