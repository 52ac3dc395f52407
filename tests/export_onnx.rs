//! `striker export onnx` on the committed models (the Stage I tracker and
//! the LS-NFSP latent boxer) and `striker deploy run` on what it wrote:
//!
//! - the file's metadata: joint order, period, PD gains `kp = I ω²`,
//!   `kd = 2 I ζ ω`, the checkpoint's sha256, the latent dimension;
//! - tract (in the binary) within 1e-5 of our forward pass on random and
//!   runtime-recorded observations, and `deploy/check_onnx.py`: the ONNX
//!   checker (`full_check`) passes and onnxruntime agrees within 1e-5;
//! - the runtime runs both on the simulated G1, on both engines (a
//!   policy trained on MuJoCo, run on rapier: sim-to-sim), through its
//!   soft start into the policy, without a late cycle;
//! - the gate refuses a file that is not an export.
//!
//! `STRIKER_SKIP_PYTHON=1` skips the Python check (as the other Python
//! checks). Needs the `mujoco` feature (`scripts/test` has it).
#![cfg(feature = "mujoco")]

mod common;

use common::league::{striker as run, striker_json as striker};
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use striker_deploy::DeployPolicy;

/// Exports `model`, checks the summary and the metadata, returns the paths.
fn export(model: &str, dir: &Path, kind: &str) -> (String, String) {
    let onnx = dir.join(format!("{kind}.onnx")).display().to_string();
    let samples = dir
        .join(format!("{kind}.samples.json"))
        .display()
        .to_string();
    let s = striker(&[
        "export",
        "onnx",
        model,
        "--out",
        &onnx,
        "--samples",
        &samples,
        "--json",
    ]);
    assert_eq!(s["kind"], kind, "{s}");
    let smp = &s["samples"];
    assert_eq!(smp["recorded_rows"], 100, "{s}");
    for k in ["tract_random", "tract_recorded"] {
        for d in smp[k].as_array().unwrap() {
            assert!(d.as_f64().unwrap() <= 1e-5, "tract vs ours: {s}");
        }
    }
    let p = DeployPolicy::from_onnx(&std::fs::read(&onnx).unwrap()).unwrap();
    let m = &p.meta;
    let g1 = striker_sim::robot::g1();
    let names: Vec<String> = g1.joints().map(|j| j.name.clone()).collect();
    assert_eq!(m.joint_names, names);
    assert_eq!(m.control_dt, 0.02);
    let w = 2.0 * std::f64::consts::PI * 10.0;
    for (j, joint) in g1.joints().enumerate() {
        assert!((m.kp[j] - joint.armature * w * w).abs() < 1e-9);
        assert!((m.kd[j] - 2.0 * joint.armature * 2.0 * w).abs() < 1e-9);
    }
    let ck = Path::new(model).join("checkpoints/latest.safetensors");
    let sha = striker_league::store::file_sha256(&ck).unwrap();
    assert_eq!(m.provenance.checkpoint_sha256, sha);
    assert_eq!(m.provenance.trained_engine, "mujoco");
    (onnx, samples)
}

fn python_check(onnx: &str, samples: &str) {
    if std::env::var_os("STRIKER_SKIP_PYTHON").is_some() {
        eprintln!("STRIKER_SKIP_PYTHON set: onnx checker and onnxruntime skipped");
        return;
    }
    let out = Command::new("python3")
        .args(["deploy/check_onnx.py", onnx, samples])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "check_onnx.py: {stdout} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["checker"], "passed");
    assert_eq!(
        (v["ir_version"].as_i64(), v["opset"][0].as_i64()),
        (Some(8), Some(17))
    );
    for (_, d) in v["max_abs_diff"].as_object().unwrap() {
        assert!(d.as_f64().unwrap() <= 1e-5, "{v}");
    }
    println!("{v}");
}

/// `deploy run` on `engine`: the soft start into the policy, no late
/// cycle, no fault; the report.
fn deploy(onnx: &str, engine: &str, extra: &[&str]) -> Value {
    let mut args = vec![
        "--engine",
        engine,
        "deploy",
        "run",
        onnx,
        "--seconds",
        "2",
        "--json",
    ];
    args.extend_from_slice(extra);
    let s = striker(&args);
    for r in s["runs"].as_array().unwrap() {
        let rep = &r["report"];
        assert_eq!(rep["cycles_by_mode"]["stand"], 50, "{rep}");
        assert_eq!(rep["cycles_by_mode"]["blend"], 100, "{rep}");
        assert!(
            rep["cycles_by_mode"]["policy"].as_u64().unwrap() > 0,
            "{rep}"
        );
        for k in [
            "late_cycles",
            "stale_readings",
            "nonfinite_observations",
            "nonfinite_actions",
        ] {
            assert_eq!(rep[k], 0, "{k}: {rep}");
        }
        assert!(rep["compute"]["median_us"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(s["engine"], engine);
    s
}

#[test]
fn committed_models_export_check_and_run_on_both_engines() {
    let dir = tempfile::tempdir().unwrap();
    let (tracker, tracker_samples) = export("models/tracker", dir.path(), "tracker");
    let (boxer, boxer_samples) = export("models/ls-nfsp", dir.path(), "latent_boxer");
    let meta = DeployPolicy::from_onnx(&std::fs::read(&boxer).unwrap())
        .unwrap()
        .meta;
    assert_eq!(meta.latent_dim, Some(32));
    assert!(meta.provenance.latent_sha256.is_some());
    python_check(&tracker, &tracker_samples);
    python_check(&boxer, &boxer_samples);
    for engine in ["rapier", "mujoco"] {
        let t = deploy(&tracker, engine, &["--clips", "jab"]);
        let mm = t["mpkpe_root_mm"].as_f64().unwrap();
        assert!(mm > 0.0 && mm < 100.0, "{engine}: tracking {mm} mm");
        deploy(&boxer, engine, &[]);
    }
    // Not an export: a truncated file is refused, naming it.
    let bad = dir.path().join("cut.onnx");
    let bytes = std::fs::read(&tracker).unwrap();
    std::fs::write(&bad, &bytes[..bytes.len() / 3]).unwrap();
    let out = run(&["deploy", "run", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("cut.onnx") && err.contains("not an ONNX model"),
        "{err}"
    );
}
