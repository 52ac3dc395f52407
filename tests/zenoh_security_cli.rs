//! The CLI's Zenoh security flags end to end, with a throwaway CA made by
//! `openssl` (the README's commands): a learner on `tls/` with `--mtls`,
//! `--users-file` and `--acl-actors 1` trains from actor 0 (client
//! certificate + password); an actor with a wrong password never gets in
//! (it keeps retrying, saying so); an actor authenticated as actor-0 that
//! publishes as actor 1 is stopped by the ACL (the learner never sees
//! actor 1); `striker status` works as another user (with its own client
//! certificate, as mTLS requires) and fails over plain TCP; SIGTERM stops the learner gracefully (drain, report).

mod common;
#[path = "../proto/tests/zenoh_support/pki.rs"]
mod pki;

use common::{ChildGuard, all_logs, spawn_striker, wait_for, wait_json};
use pki::Pki;
use std::process::Command;
use std::time::Duration;

const WAIT: Duration = Duration::from_secs(120);

#[test]
fn tls_passwords_and_acl_through_the_cli() {
    let pki = Pki::new(&["actor-0", "operator"]);
    let d = pki.dir.path();
    std::fs::write(d.join("actor-0.password"), "right-horse-battery\n").unwrap();
    std::fs::write(d.join("wrong.password"), "wrong-horse-battery\n").unwrap();
    std::fs::write(d.join("operator.password"), "operator-pw\n").unwrap();
    pki.users_file(&[
        ("actor-0", "right-horse-battery"),
        ("operator", "operator-pw"),
    ]);
    let p = |f: &str| d.join(f).to_str().unwrap().to_string();
    let run = d.join("run");
    let port = common::free_port();
    let tls = format!("tls/127.0.0.1:{port}");
    let (ca, users, run_s) = (
        p("ca.pem"),
        p("users.txt"),
        run.to_str().unwrap().to_string(),
    );
    let (lcert, lkey) = (p("learner.pem"), p("learner.key"));
    let mut learner = spawn_striker(
        d,
        "learner",
        &[
            "--set",
            "learner.drain_s=30",
            "learner",
            "--listen",
            &tls,
            "--tls-cert",
            &lcert,
            "--tls-key",
            &lkey,
            "--tls-ca",
            &ca,
            "--mtls",
            "--users-file",
            &users,
            "--acl-actors",
            "1",
            "--run-dir",
            &run_s,
            "--max-updates",
            "1000",
            "--json",
        ],
    );
    let status = run.join("status.json");
    wait_json(
        &status,
        WAIT,
        || learner.logs(),
        |s| s["phase"] == "training",
    );
    let (cert, key) = (p("actor-0.pem"), p("actor-0.key"));
    let actor = |name: &str, id: &str, password: &str| {
        spawn_striker(
            d,
            name,
            &[
                "actor",
                "--connect",
                &tls,
                "--tls-ca",
                &ca,
                "--tls-cert",
                &cert,
                "--tls-key",
                &key,
                "--user",
                "actor-0",
                "--password-file",
                password,
                "--envs",
                "8",
                "--id",
                id,
                "--json",
            ],
        )
    };
    let mut good = actor("actor-0", "0", &p("actor-0.password"));
    // Right credentials, someone else's keys: the ACL drops its puts.
    let mut spoofer = actor("spoofer", "1", &p("actor-0.password"));
    let mut intruder = actor("intruder", "1", &p("wrong.password"));
    let logs = |cs: &[&ChildGuard]| all_logs(cs);
    let all = || logs(&[&learner, &good, &spoofer, &intruder]);
    wait_json(&status, WAIT, all, |s| {
        s["counters"]["updates"].as_u64().is_some_and(|u| u >= 3)
    });

    // Status as another user, over TLS; plain TCP to the TLS port fails.
    let query = |endpoint: &str, extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_striker"))
            .args([
                "status",
                "--connect",
                endpoint,
                "--timeout-ms",
                "5000",
                "--json",
            ])
            .args(extra)
            .output()
            .unwrap()
    };
    let (op_pw, op_cert, op_key) = (p("operator.password"), p("operator.pem"), p("operator.key"));
    let ok = query(
        &tls,
        &[
            "--tls-ca",
            &ca,
            "--tls-cert",
            &op_cert,
            "--tls-key",
            &op_key,
            "--user",
            "operator",
            "--password-file",
            &op_pw,
        ],
    );
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let q: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    assert_eq!(q["phase"], "training", "{q}");
    let plain = query(&format!("tcp/127.0.0.1:{port}"), &[]);
    assert!(!plain.status.success(), "plain TCP status must fail");

    // The intruder says why it is not in.
    wait_for("the intruder's refusal", WAIT, all, || {
        std::fs::read_to_string(&intruder.stderr)
            .ok()
            .filter(|e| e.contains("cannot reach the learner"))
    });

    // Graceful stop: learner first (it drains), then the actors.
    learner.signal(libc::SIGTERM);
    wait_json(&status, WAIT, all, common::stopped_training);
    for a in [&good, &spoofer, &intruder] {
        a.signal(libc::SIGTERM);
    }
    good.wait_success(WAIT);
    spoofer.wait_success(WAIT);
    let s = intruder.wait(WAIT);
    assert!(!s.success(), "the intruder never connected: {s}");
    learner.wait_success(WAIT);
    let r = learner.stdout_json();
    assert_eq!(r["stop_reason"], "shutdown");
    assert_eq!(r["identity_holds"], true, "{}", r["identity_error"]);
    assert_eq!(
        r["drained"],
        true,
        "{}\n{}\n{}",
        r["accounting"],
        r["status"]["actors"],
        logs(&[&learner, &good, &spoofer, &intruder])
    );
    let runs = r["accounting"]["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 1, "only actor 0 reached the learner: {runs:?}");
    let g = good.stdout_json();
    assert_eq!(runs[0]["actor_id"], 0);
    assert_eq!(runs[0]["run_id"], g["run_id"]);
    assert_eq!(runs[0]["sent"], g["chunks_sent"]);
    let sp = spoofer.stdout_json();
    assert_eq!(sp["actor_id"], 1);
    println!(
        "learner: {} updates; actor 0 sent {} chunks; the spoofer published {} chunks (policy v{}), none arrived; forged control {}",
        r["updates"],
        g["chunks_sent"],
        sp["chunks_sent"],
        sp["policy_version"],
        r["forged_control"]
    );
}
