//! The runtime on the G1 backend, against a fake robot process over DDS
//! (RustDDS, loopback): `striker deploy fake-g1` is the simulated G1 in
//! real time behind Unitree's `rt/lowstate` / `rt/lowcmd` (and the motion
//! capture topic of its root); `striker deploy run --robot g1` drives it
//! with the exported tracker.
//!
//! Asserted: the soft start and the policy's cycles happen over the
//! network; every command the runtime sent that arrived passed the fake's
//! CRC check; the states the fake corrupted on purpose (every 50th) were
//! dropped and counted by the runtime; a two-tenths-of-a-second stall of
//! the state stream made the watchdog hold, then damp (latched). The DDS
//! domain is derived from the process id so that parallel runs do not
//! meet.

use serde_json::Value;
use std::process::{Command, Stdio};

fn striker() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_striker"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn json(out: std::process::Output, what: &str) -> Value {
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{what}: {stderr}");
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{what}: {e}: {stdout}"))
}

#[test]
fn the_runtime_drives_a_fake_g1_over_dds() {
    let dir = tempfile::tempdir().unwrap();
    let onnx = dir.path().join("tracker.onnx");
    let onnx = onnx.to_str().unwrap();
    let out = striker()
        .args(["export", "onnx", "models/tracker", "--out", onnx])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let domain = (20 + std::process::id() % 200).to_string();
    // The fake robot: 14 s, every 50th state corrupted, no state from
    // 6.0 s to 6.2 s (the runtime's policy runs from its 3 s on).
    let fake = striker()
        .args(["deploy", "fake-g1", "--domain", &domain, "--seconds", "14"])
        .args([
            "--corrupt-every",
            "50",
            "--stall-at",
            "6.0",
            "--stall-s",
            "0.2",
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The runtime: soft start (1 + 2 s), settle 1 s, the clip 5 s.
    let run = striker()
        .args(["deploy", "run", onnx, "--robot", "g1", "--domain", &domain])
        .args(["--clips", "jab", "--seconds", "5", "--json"])
        .output()
        .unwrap();
    let fake = json(fake.wait_with_output().unwrap(), "fake-g1");
    let run = json(run, "deploy run --robot g1");
    println!("{run}\n{fake}");
    let rep = &run["report"];
    let modes = &rep["cycles_by_mode"];
    assert_eq!(modes["stand"], 50, "{rep}");
    assert_eq!(modes["blend"], 100, "{rep}");
    assert!(modes["policy"].as_u64().unwrap() >= 50, "{rep}");
    // The stall: held, then damping only, latched to the end.
    assert!(rep["stale_readings"].as_u64().unwrap() >= 5, "{rep}");
    assert!(modes["hold"].as_u64().unwrap() >= 1, "{rep}");
    assert!(modes["damp"].as_u64().unwrap() >= 1, "{rep}");
    // CRCs both ways.
    let dds = &run["dds"];
    assert_eq!(fake["bad_crc"], 0, "{fake}");
    assert!(fake["commands"].as_u64().unwrap() > 0);
    assert!(fake["commands"].as_u64().unwrap() <= dds["commands"].as_u64().unwrap());
    assert_eq!(dds["commands"], rep["cycles"]);
    assert!(dds["bad_crc"].as_u64().unwrap() >= 1, "{dds}");
    assert!(dds["bad_crc"].as_u64().unwrap() <= fake["corrupted_states"].as_u64().unwrap());
    // States taken: the reader keeps the latest sample, one a cycle.
    assert!(dds["states"].as_u64().unwrap() > 300, "{dds}");
}
