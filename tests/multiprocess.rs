//! The services as separate processes: `striker learner` and two
//! `striker actor` processes train CartPole to a mean return ≥ 475, once
//! through iceoryx2 shared memory and once through Zenoh on loopback; the
//! learner's report.json shows every chunk accounted (`sent == applied +
//! rejected`, `sent` being the actors' own final counts: nothing
//! unaccounted after the drain, and chunks still waiting for a batch at the
//! stop are rejected as `unused`), each actor's own count matching the
//! learner's, and the learner's own deterministic evaluation of the final
//! policy at least CartPole's "solved" line; `striker train cartpole
//! --actors 2` does the same all-in-one; Stage II's online DAgger runs as
//! `striker learner --task distill` with an actor process over Zenoh; and
//! so does the boxing task with the learner's AMP discriminator.
//!
//! Every wait is bounded (tests/common); the guards kill the children
//! whatever happens.

mod common;

use common::{ChildGuard, all_logs, spawn_striker, stopped_training, unique_prefix, wait_json};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use striker_proto::transport::Iceoryx2Config;
use striker_proto::transport::iceoryx2::resource_files;

/// Bounds that only end a broken run; they never pace one.
const START: Duration = Duration::from_secs(60);
const TRAIN: Duration = Duration::from_secs(300);
const STOP: Duration = Duration::from_secs(60);

enum Net {
    Iceoryx2 { prefix: String },
    Zenoh { endpoint: String },
}

/// Asserts what every finished CartPole run's report must show.
fn check_report(r: &Value) {
    assert_eq!(
        r["stop_reason"],
        "target_return",
        "{}",
        r["curve"]
            .as_array()
            .and_then(|c| c.last())
            .unwrap_or(&Value::Null)
    );
    assert!(
        r["mean_return"].as_f64().unwrap() >= 475.0,
        "{}",
        r["mean_return"]
    );
    assert_eq!(r["identity_holds"], true, "{}", r["identity_error"]);
    assert_eq!(
        r["drained"], true,
        "every actor said goodbye and all chunks arrived"
    );
    let a = &r["accounting"];
    let n = |k: &str| a[k].as_u64().unwrap();
    assert_eq!(n("unaccounted"), 0);
    assert_eq!(
        n("unannounced"),
        0,
        "the actors' final counts cover every chunk"
    );
    assert_eq!(n("pending"), 0, "the stop rejects what waits as unused");
    assert_eq!(n("sent"), n("applied") + n("rejected"), "{a}");
    // The training mean above is recomputed from the chunks; the learner's
    // own deterministic evaluation must show a policy that balances: an
    // untrained one (the trivial baseline) lasts ~20 steps, the cap is 500.
    assert_eq!(r["final_eval"]["episodes"], 100);
    let eval = r["final_eval"]["mean_return"].as_f64().unwrap();
    assert!(
        eval >= EVAL_MIN,
        "final evaluation {eval} < {EVAL_MIN}: {}",
        r["final_eval"]
    );
    let e = &a["episodes"];
    assert!(e["verified"].as_u64().unwrap() >= 100, "{e}");
    assert_eq!(
        e["mismatched_chunks"], 0,
        "honest actors' claims match: {e}"
    );
}

/// The least mean return of the final deterministic evaluation: CartPole's
/// classic "solved" line (195). A policy that just reached a training mean
/// of 475 has evaluated from ~350 to 500 here (tests/faults.rs).
const EVAL_MIN: f64 = 195.0;

fn print_summary(label: &str, r: &Value, wall: f64) {
    let a = &r["accounting"];
    println!(
        "{label}: {} after {} updates in {wall:.1} s (learner {:.1} s); mean return {:.1}, final eval {:.1} ± {:.1}; lag {}/{:.2}/{}; sent {} = applied {} + rejected {}; rejects {}",
        r["stop_reason"],
        r["updates"],
        r["wall_s"].as_f64().unwrap_or(0.0),
        r["mean_return"].as_f64().unwrap_or(f64::NAN),
        r["final_eval"]["mean_return"].as_f64().unwrap_or(f64::NAN),
        r["final_eval"]["std_return"].as_f64().unwrap_or(f64::NAN),
        r["lag"]["min"],
        r["lag"]["mean"].as_f64().unwrap_or(f64::NAN),
        r["lag"]["max"],
        a["sent"],
        a["applied"],
        a["rejected"],
        r["rejects"]
    );
}

/// Learner + 2 actor processes on `net`, CartPole to the target.
fn two_actor_processes(net: Net, label: &str) -> Value {
    let start = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let run_s = run.to_str().unwrap();
    let mut learner_args = vec![
        "--seed",
        "1",
        // Long enough for the test to stop the actors: the drain ends as
        // soon as both said goodbye.
        "--set",
        "learner.drain_s=60",
        "learner",
        "--run-dir",
        run_s,
        "--target-return",
        "475",
        "--max-updates",
        "600",
        "--checkpoint-every",
        "50",
        "--json",
    ];
    let mut actor_net: Vec<&str> = Vec::new();
    match &net {
        Net::Iceoryx2 { prefix } => {
            learner_args.extend(["--iceoryx2", "--prefix", prefix]);
            actor_net.extend(["--transport", "iceoryx2", "--prefix", prefix]);
        }
        Net::Zenoh { endpoint } => {
            learner_args.extend(["--listen", endpoint]);
            actor_net.extend(["--connect", endpoint]);
        }
    }
    let mut learner = spawn_striker(dir.path(), "learner", &learner_args);
    let status = run.join("status.json");
    wait_json(
        &status,
        START,
        || learner.logs(),
        |s| s["phase"] == "training",
    );
    let mut actors: Vec<ChildGuard> = (0..2)
        .map(|id| {
            let id = id.to_string();
            let mut args = vec!["--seed", "1", "actor", "--envs", "4", "--id", &id, "--json"];
            args.extend(&actor_net);
            spawn_striker(dir.path(), &format!("actor-{id}"), &args)
        })
        .collect();
    let logs = |actors: &[ChildGuard], learner: &ChildGuard| {
        let mut all: Vec<&ChildGuard> = actors.iter().collect();
        all.push(learner);
        all_logs(&all)
    };
    if let Net::Zenoh { endpoint } = &net {
        // `striker status` over Zenoh while training: the same learner,
        // both actors.
        let s = wait_json(
            &status,
            TRAIN,
            || logs(&actors, &learner),
            |s| s["actors"].as_array().is_some_and(|a| a.len() == 2),
        );
        let q = striker_json(&[
            "status",
            "--connect",
            endpoint,
            "--timeout-ms",
            "10000",
            "--json",
        ]);
        assert_eq!(q["learner_run_id"], s["learner_run_id"], "{q}");
        assert_eq!(q["actors"].as_array().map(Vec::len), Some(2), "{q}");
        let table = striker_ok(&["status", "--connect", endpoint, "--timeout-ms", "10000"]);
        assert!(
            table.contains("policy v") && table.lines().count() >= 6,
            "{table}"
        );
        println!("striker status:\n{table}");
    }
    wait_json(&status, TRAIN, || logs(&actors, &learner), stopped_training);
    for a in &actors {
        a.signal(libc::SIGTERM);
    }
    let mut actor_reports = Vec::new();
    for a in &mut actors {
        a.wait_success(STOP);
        actor_reports.push(a.stdout_json());
    }
    learner.wait_success(STOP);
    let wall = start.elapsed().as_secs_f64();
    let report = common::read_json(&run.join("report.json")).expect("report.json");
    assert_eq!(report, learner.stdout_json(), "--json prints report.json");
    print_summary(label, &report, wall);
    check_report(&report);
    let runs = report["accounting"]["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "{runs:?}");
    for a in &actor_reports {
        assert_eq!(a["said_goodbye"], true);
        let line = runs
            .iter()
            .find(|l| l["run_id"] == a["run_id"])
            .unwrap_or_else(|| panic!("actor run {} missing from {runs:?}", a["run_id"]));
        assert_eq!(line["sent"], a["chunks_sent"], "actor {}", a["actor_id"]);
        assert_eq!(line["finished"], true);
    }
    for f in [
        "config.toml",
        "updates.jsonl",
        "checkpoints/latest.safetensors",
    ] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
    report
}

/// `striker args...` run to completion; its stdout.
fn striker_ok(args: &[&str]) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_striker"))
        .args(args)
        .output()
        .expect("run striker");
    let (o, e) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(
        out.status.success(),
        "striker {args:?}: {}\n{e}\n{o}",
        out.status
    );
    o.into_owned()
}

fn striker_json(args: &[&str]) -> Value {
    let out = striker_ok(args);
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("striker {args:?}: not JSON ({e}): {out}"))
}

fn no_shared_memory_left(prefix: &str) {
    let cfg = Iceoryx2Config {
        prefix: prefix.to_string(),
        ..Iceoryx2Config::default()
    };
    let left = resource_files(&cfg);
    assert!(left.is_empty(), "iceoryx2 files left behind: {left:?}");
}

#[test]
fn cartpole_two_actor_processes_iceoryx2() {
    let prefix = unique_prefix("mp-iox");
    two_actor_processes(
        Net::Iceoryx2 {
            prefix: prefix.clone(),
        },
        "iceoryx2, learner + 2 actor processes",
    );
    no_shared_memory_left(&prefix);
}

#[test]
fn cartpole_two_actor_processes_zenoh_loopback() {
    let endpoint = format!("tcp/127.0.0.1:{}", common::free_port());
    two_actor_processes(
        Net::Zenoh { endpoint },
        "zenoh loopback, learner + 2 actor processes",
    );
}

#[test]
fn train_cartpole_with_two_supervised_actors() {
    let start = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let prefix = unique_prefix("mp-train");
    let mut train = spawn_striker(
        dir.path(),
        "train",
        &[
            "--seed",
            "1",
            "train",
            "cartpole",
            "--actors",
            "2",
            "--steps",
            "600000",
            "--prefix",
            &prefix,
            "--run-dir",
            run.to_str().unwrap(),
            "--json",
        ],
    );
    train.wait_success(TRAIN);
    let report = train.stdout_json();
    print_summary("train --actors 2", &report, start.elapsed().as_secs_f64());
    check_report(&report);
    assert_eq!(report["prefix"], prefix.as_str());
    let sup = &report["supervisor"];
    assert_eq!(sup["restarts"], 0, "{sup}");
    assert_eq!(sup["killed_at_stop"], 0, "{sup}");
    let roster = common::read_json(&run.join("actors.json")).unwrap();
    for a in roster.as_array().unwrap() {
        assert_eq!(a["last_exit"], "exit status 0", "{roster}");
        assert!(a["pid"].is_null());
    }
    assert!(Path::new(&run.join("actors/actor-1.log")).is_file());
    no_shared_memory_left(&prefix);
}

/// `striker [settings] learner [learner args] --listen EP --run-dir RUN
/// --json` and one `striker actor --envs 4` connected to it over Zenoh on
/// loopback, until the learner stops training; both stopped gracefully.
/// Returns the learner's report.json.
/// The learner's report and its run folder (in a temporary directory, kept
/// while the handle lives).
fn learner_with_one_actor(
    settings: &[&str],
    learner_args: &[&str],
) -> (Value, PathBuf, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let endpoint = format!("tcp/127.0.0.1:{}", common::free_port());
    let mut args = vec!["--seed", "2", "--set", "learner.drain_s=60"];
    args.extend(settings);
    args.push("learner");
    args.extend(learner_args);
    let run_s = run.to_str().unwrap();
    args.extend(["--listen", &endpoint, "--run-dir", run_s, "--json"]);
    let mut learner = spawn_striker(dir.path(), "learner", &args);
    let status = run.join("status.json");
    wait_json(
        &status,
        START,
        || learner.logs(),
        |s| s["phase"] == "training",
    );
    let mut actor = spawn_striker(
        dir.path(),
        "actor",
        &[
            "--seed",
            "2",
            "actor",
            "--envs",
            "4",
            "--id",
            "0",
            "--connect",
            &endpoint,
            "--json",
        ],
    );
    wait_json(
        &status,
        TRAIN,
        || all_logs(&[&actor, &learner]),
        stopped_training,
    );
    actor.signal(libc::SIGTERM);
    actor.wait_success(STOP);
    learner.wait_success(STOP);
    let r = common::read_json(&run.join("report.json")).expect("report.json");
    assert_eq!(r["identity_holds"], true, "{}", r["identity_error"]);
    (r, run, dir)
}

/// Stage II through the services: `striker learner --task distill` on
/// Zenoh (loopback) and one `striker actor` process that runs the
/// committed teacher beside its envs; the chunks carry the labels, the
/// learner's own on-policy error of the student falls, every chunk is
/// accounted.
#[test]
fn distill_through_a_learner_and_an_actor_process_over_zenoh() {
    let start = Instant::now();
    let teacher = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/tracker");
    let (r, _, _dir) = learner_with_one_actor(
        &[
            "--set",
            "learner.eval_episodes=2",
            "--set",
            "learner.distill.num_envs=4",
            "--set",
            "learner.distill.steps_per_env=16",
            "--set",
            "learner.distill.updates_per_iteration=8",
            "--set",
            "learner.distill.minibatch=256",
            "--set",
            "learner.distill.learning_rate=0.001",
        ],
        &[
            "--task",
            "distill",
            "--teacher",
            teacher.to_str().unwrap(),
            "--clip-seconds",
            "10",
            "--max-updates",
            "12",
        ],
    );
    assert_eq!(r["task"], "distill");
    assert_eq!(r["updates"], 12, "{}", r["stop_reason"]);
    assert_eq!(r["accounting"]["applied"], 12);
    let err: Vec<f64> = r["curve"]
        .as_array()
        .unwrap()
        .iter()
        .map(|u| u["distill"]["on_policy_error"].as_f64().unwrap())
        .collect();
    println!(
        "distill over zenoh: on-policy error {:.1} -> {:.2} in {:.0} s; final eval {}",
        err[0],
        err[11],
        start.elapsed().as_secs_f64(),
        r["final_eval"]
    );
    assert!(err[11] < err[0] / 3.0, "on-policy error {err:?}");
    assert!(r["final_eval"]["episodes"] == 2, "{}", r["final_eval"]);
}

/// The warmup's task through the services: red acting in the committed
/// latent space (`--latent`, its checkpoint loaded by the actor), the
/// actor's chunks carrying each step's AMP transition over Zenoh (wire
/// schema 3), the learner training its discriminator on them.
#[test]
fn boxing_with_amp_through_a_learner_and_an_actor_process_over_zenoh() {
    let latent = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/latent-d32");
    let (r, run, _dir) = learner_with_one_actor(
        &[
            "--set",
            "learner.eval_episodes=1",
            "--set",
            "learner.ppo.num_envs=4",
            "--set",
            "learner.ppo.steps_per_env=16",
            "--set",
            "learner.amp.style_weight=0.2",
            "--set",
            "learner.amp.minibatch=64",
        ],
        &[
            "--task",
            "boxing",
            "--latent",
            latent.to_str().unwrap(),
            "--max-updates",
            "4",
        ],
    );
    assert_eq!(
        (r["task"].as_str(), r["updates"].as_u64()),
        (Some("boxing"), Some(4))
    );
    assert_eq!(r["curve"][0]["samples"], 64);
    // The learner's policy in bouts, as `eval bout` reads a warmup run.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_striker"))
        .args([
            "--set",
            "arena.bout.max_seconds=1.0",
            "eval",
            "bout",
            "--red",
        ])
        .arg(&run)
        .args(["--bouts", "1", "--json"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let e: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(e["bouts"], 1, "{e}");
    for u in r["curve"].as_array().unwrap() {
        let amp = &u["amp"];
        let acc = amp["disc_accuracy"]
            .as_f64()
            .expect("the learner's discriminator");
        let style = amp["style_reward"].as_f64().unwrap();
        assert!(
            (0.0..=1.0).contains(&acc) && (0.0..=1.0).contains(&style),
            "{amp}"
        );
    }
}
