//! Fault tests of distributed training on one host (iceoryx2): a learner
//! process (`striker learner --iceoryx2`) and two actor processes
//! (`striker actor --transport iceoryx2`, 4 CartPole envs each unless
//! said otherwise: one update = one chunk of each), driven from outside as
//! an operator would:
//!
//! - `kill_actor_every_few_seconds`: `kill -9` an actor (alternately)
//!   every ≥ 0.5 s and ≥ 10 updates (each actor every ~2 s) and restart
//!   it at once; training still reaches mean return ≥ 475, every restart
//!   rejoins as a new run id, the accounting identity holds, no iceoryx2
//!   shared memory is left.
//! - `train_supervisor_restarts_killed_actors`: the same through
//!   `striker train cartpole --actors 2`, killing the children its
//!   supervisor lists (`actors.json`) early in training: the supervisor
//!   restarts each (counted in its report), and the same holds.
//! - `kill_learner_and_resume`: `kill -9` the learner after a few updates
//!   (checkpoint every update) and restart it with `--resume`: it continues
//!   from the checkpoint's version (the next update is that version + 1),
//!   keeps its learner run id, and still reaches the target; the actors
//!   ride it out without restarting.
//! - `frozen_learner_bounded_actor_memory`: `SIGSTOP` the learner for 10 s
//!   while free-running actors produce chunks as fast as they can; their
//!   resident memory (`/proc/PID/status`, sampled every 100 ms) grows by
//!   less than [`RSS_GROWTH_BOUND`], they report backpressure retries (the
//!   full transport held them), no update happens while frozen, and after
//!   `SIGCONT` training finishes with the accounting balanced.
//!
//! Every wait has a deadline; every process is killed when its test ends,
//! passing or not; each test has its own iceoryx2 prefix and folder.

mod common;
mod harness;

use common::{ChildGuard, phase, spawn_command, unique_prefix};
use harness::{
    Fleet, RunDir, assert_no_stale_shm, finish, freeze, rss_bytes, runs_with_chunks, striker,
    wait_status,
};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

/// The learner comes up and the actors' first chunks arrive.
const START: Duration = Duration::from_secs(60);
/// Training reaches its target or update limit (a bound, not a pace).
const TRAIN: Duration = Duration::from_secs(240);
/// A restarted actor's new run shows up at the learner.
const REJOIN: Duration = Duration::from_secs(30);
/// Kills come at least this long and this many updates after the
/// previous kill, alternating between the actors, each once its previous
/// restart has shown up at the learner (`status.json`, up to a second
/// late). Training to the target takes 100–200 updates, 5–10 s in the
/// debug build here: about one kill per second, each actor killed every
/// ~2 s. Interval, update count and rejoin wait together keep the kills
/// inside training on slower and faster machines alike.
const KILL_EVERY: Duration = Duration::from_millis(500);
const KILL_EVERY_UPDATES: u64 = 10;
/// `train_supervisor_restarts_killed_actors` kills only while the mean
/// return is below this.
const SUPERVISED_KILLS_BELOW: f64 = 425.0;
/// CartPole-v1's "solved" mean return over the last 100 episodes.
const TARGET: f64 = 475.0;
/// How long the learner stays frozen.
const FREEZE: Duration = Duration::from_secs(10);
/// Interval of the RSS samples while frozen.
const RSS_EVERY: Duration = Duration::from_millis(100);
/// The most an actor's resident memory may grow while the learner is
/// frozen. The test's actors run free (16 envs, no wait for snapshots):
/// here each produces ~40 chunks/s of ~94 KiB (16 envs × 128 steps × 11
/// f32 + 2 flags), so an actor that queued what it could not send would
/// grow by ~35 MiB in the 10 s; one that holds a single chunk in hand
/// (as the actor does, retrying it) stays flat. Measured here: +0.7 MiB
/// (allocator noise, thread stacks of the retry path).
const RSS_GROWTH_BOUND: u64 = 8 << 20;

/// A test's folder, run folder and iceoryx2 prefix.
struct Setup {
    dir: tempfile::TempDir,
    run: RunDir,
    prefix: String,
}

fn setup(test: &str) -> Setup {
    let dir = tempfile::tempdir().expect("a temp folder");
    let run = RunDir::new(dir.path().join("run"));
    Setup {
        run,
        prefix: unique_prefix(test),
        dir,
    }
}

impl Setup {
    /// `striker learner` over iceoryx2 on the CartPole task; it waits up to
    /// 20 s for the actors' goodbyes after training (the test stops them).
    fn learner(&self, name: &str, extra: &[&str]) -> ChildGuard {
        let run = self.run.path.to_str().unwrap();
        let mut args = vec![
            "learner",
            "--iceoryx2",
            "--prefix",
            &self.prefix,
            "--run-dir",
            run,
            "--task",
            "cartpole",
            "--json",
            "--set",
            "learner.drain_s=20",
            // Every run of the many restarts stays in the report (the
            // default holds the current run and 3 superseded ones per actor
            // id, summing older ones into `retired`).
            "--set",
            "learner.max_runs_per_actor=1000",
        ];
        args.extend_from_slice(extra);
        spawn_command(self.dir.path(), name, &mut striker(&args))
    }

    /// Two actors of `envs` envs; `extra` is appended to every start.
    fn fleet(&self, envs: usize, extra: &[&str]) -> Fleet {
        let prefix = self.prefix.clone();
        let extra: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        Fleet::start(
            2,
            self.dir.path(),
            Box::new(move |id, generation| {
                let mut c = striker(&[
                    "actor",
                    "--transport",
                    "iceoryx2",
                    "--prefix",
                    &prefix,
                    "--task",
                    "cartpole",
                    "--json",
                ]);
                c.args(["--envs", &envs.to_string()]);
                c.args(["--id", &id.to_string()]);
                c.args(["--seed", &(1000 * id + generation).to_string()]);
                c.args(&extra);
                c
            }),
        )
    }
}

/// `status.json` once both actors' chunks have arrived.
fn wait_both_actors(s: &Setup, learner: &mut ChildGuard) -> Value {
    wait_status(&s.run, learner, "both actors' chunks", START, |st| {
        (0..2).all(|id| !runs_with_chunks(st, id).is_empty())
    })
}

fn f64_of(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("`{key}` is not a number in {v}"))
}

fn u64_of(v: &Value, key: &str) -> u64 {
    v[key]
        .as_u64()
        .unwrap_or_else(|| panic!("`{key}` is not an integer in {v}"))
}

/// The report's accounting: identity flag and the sums, recomputed.
fn assert_identity(report: &Value) {
    assert_eq!(
        report["identity_holds"], true,
        "identity: {}",
        report["identity_error"]
    );
    assert_sums(report);
}

/// The sums of the report's accounting, recomputed from its runs (held
/// and retired): what the actors say they sent is applied, pending,
/// rejected or unaccounted, less what arrived beyond their last count.
fn assert_sums(report: &Value) {
    let acc = &report["accounting"];
    let retired = |key: &str| u64_of(&acc["retired"], key);
    let sum = |key: &str| {
        acc["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| u64_of(r, key))
            .sum::<u64>()
            + retired(key)
    };
    assert_eq!(sum("sent"), u64_of(acc, "sent"));
    assert_eq!(sum("unaccounted"), u64_of(acc, "unaccounted"));
    assert_eq!(
        u64_of(acc, "sent"),
        u64_of(acc, "applied")
            + u64_of(acc, "pending")
            + u64_of(acc, "rejected")
            + u64_of(acc, "unaccounted")
            - u64_of(acc, "unannounced"),
        "Σ sent = applied + pending + rejected + unaccounted - unannounced: {acc}"
    );
}

/// Training reached the target (the mean of the last 100 training
/// episodes) and the final policy was evaluated. The deterministic
/// evaluation is reported, not bounded: a policy that just reached a
/// training mean of 475 has evaluated anywhere from ~350 to 500 here.
fn assert_reached_target(report: &Value) {
    assert_eq!(report["stop_reason"], "target_return", "{report}");
    let mean = f64_of(report, "mean_return");
    assert!(mean >= TARGET, "mean return {mean} < {TARGET}");
    let eval = &report["final_eval"];
    assert_eq!(eval["episodes"], 100, "{eval}");
    assert!(f64_of(eval, "mean_return").is_finite(), "{eval}");
}

/// An actor's own report (`--json` prints it on stdout when it stops).
fn actor_report(p: &ChildGuard) -> Value {
    p.stdout_json()
}

/// The report's runs of `actor_id`, by hex run id.
fn runs_of(report: &Value, actor_id: u32) -> BTreeMap<String, Value> {
    report["accounting"]["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["actor_id"] == actor_id)
        .map(|r| (format!("{:016x}", u64_of(r, "run_id")), r.clone()))
        .collect()
}

/// Kills actors `0` and `1` alternately with `kill(id)` while the learner
/// trains (see [`KILL_EVERY`]), each once its previous restart has shown up
/// at the learner and while `may_kill(status)`; waits until the last
/// restarts have rejoined. Returns every run id (hex) of each actor id, in
/// order, as `status.json` showed them.
fn kill_during_training(
    run: &RunDir,
    learner: &mut ChildGuard,
    kill: &mut dyn FnMut(u32),
    may_kill: &dyn Fn(&Value) -> bool,
) -> Vec<Vec<String>> {
    let first = wait_status(run, learner, "both actors' chunks", START, |st| {
        (0..2).all(|id| !runs_with_chunks(st, id).is_empty())
    });
    let mut seen: Vec<Vec<String>> = (0..2).map(|id| runs_with_chunks(&first, id)).collect();
    assert!(seen.iter().all(|r| r.len() == 1), "{first}");
    // Per actor: a restart whose new run the learner has not shown yet.
    let mut rejoining = [false; 2];
    let note_rejoins = |st: &Value, seen: &mut Vec<Vec<String>>, rejoining: &mut [bool; 2]| {
        for id in 0..2u32 {
            let i = id as usize;
            let fresh: Vec<String> = runs_with_chunks(st, id)
                .into_iter()
                .filter(|r| !seen[i].contains(r))
                .collect();
            assert!(
                fresh.len() <= usize::from(rejoining[i]),
                "one new run per restart: {st}"
            );
            if let Some(r) = fresh.into_iter().next() {
                seen[i].push(r);
                rejoining[i] = false;
            }
        }
    };
    // (`updates.jsonl` has every update at once, `status.json` a second late.)
    let version = || run.updates().last().map_or(0, |u| u64_of(u, "version"));
    let mut kills = 0u32;
    let mut last_kill = (Instant::now(), version());
    loop {
        let id = kills % 2;
        let next = harness::poll_until(TRAIN, || {
            let st = run.status()?;
            note_rejoins(&st, &mut seen, &mut rejoining);
            if phase(&st) != "training" {
                return Some(false);
            }
            let due = last_kill.0.elapsed() >= KILL_EVERY
                && version() >= last_kill.1 + KILL_EVERY_UPDATES;
            (due && !rejoining[id as usize] && may_kill(&st)).then_some(true)
        });
        match next {
            Some(true) if learner.try_status().is_none() => {}
            Some(_) => break,
            None => panic!(
                "kill {kills}: training did not end in {TRAIN:?}: {:?}\n{}",
                run.status(),
                learner.logs()
            ),
        }
        kill(id);
        rejoining[id as usize] = true;
        kills += 1;
        last_kill = (Instant::now(), version());
    }
    // Restarts of the last moments rejoin while the learner drains.
    wait_status(run, learner, "the last restarts' runs", REJOIN, |st| {
        note_rejoins(st, &mut seen, &mut rejoining);
        !rejoining.contains(&true)
    });
    seen
}

/// What a report must show after [`kill_during_training`] saw `seen`.
fn assert_killed_runs(report: &Value, seen: &[Vec<String>]) {
    assert_reached_target(report);
    assert_identity(report);
    assert_eq!(report["drained"], true, "every live run said goodbye");
    for (id, ids) in seen.iter().enumerate() {
        let runs = runs_of(report, id as u32);
        assert_eq!(
            runs.keys().cloned().collect::<BTreeSet<_>>(),
            ids.iter().cloned().collect(),
            "actor {id}: the learner's runs are exactly the started ones"
        );
        let (last, killed) = ids.split_last().unwrap();
        for r in killed {
            let run = &runs[r];
            assert_eq!(run["superseded"], true, "killed run {r}: {run}");
            // A killed run never said goodbye: its `sent` is its last
            // heartbeat's count (0 if it died within a heartbeat period),
            // what arrived beyond that is `unannounced`.
            assert_eq!(run["finished"], false, "killed run {r}: {run}");
            assert_eq!(
                u64_of(run, "sent") + u64_of(run, "unannounced"),
                u64_of(run, "next_seq") - u64_of(run, "lost") + u64_of(run, "unaccounted"),
                "killed run {r}: {run}"
            );
            assert!(
                u64_of(run, "next_seq") > 0,
                "killed run {r} sent nothing: {run}"
            );
        }
        let live = &runs[last];
        assert_eq!(
            (&live["superseded"], &live["finished"], &live["unaccounted"]),
            (&Value::Bool(false), &Value::Bool(true), &Value::from(0)),
            "the last run of actor {id}: {live}"
        );
        assert!(u64_of(live, "sent") > 0, "{live}");
        let applied: u64 = runs.values().map(|r| u64_of(r, "applied")).sum();
        assert!(applied > 0, "actor {id}'s chunks trained the policy");
    }
}

#[test]
fn kill_actor_every_few_seconds() {
    let s = setup("kill-actor");
    let target = TARGET.to_string();
    let mut learner = s.learner("learner", &["--target-return", &target]);
    let mut fleet = s.fleet(4, &[]);
    let started = Instant::now();
    let seen = kill_during_training(
        &s.run,
        &mut learner,
        &mut |id| {
            fleet.assert_running();
            fleet.kill_and_restart(id);
        },
        &|_| true,
    );
    let kills: u32 = fleet.restarts.iter().sum();
    let report = finish(&s.run, &mut learner, &mut fleet, TRAIN);
    eprintln!(
        "kill_actor_every_few_seconds: {kills} kills, {} updates, {:.1} s, rejects {}",
        report["updates"],
        started.elapsed().as_secs_f64(),
        report["rejects"]
    );
    assert!(kills >= 3, "only {kills} kills before training ended");
    for (id, ids) in seen.iter().enumerate() {
        assert_eq!(ids.len() as u32, fleet.restarts[id] + 1, "actor {id}");
    }
    assert_killed_runs(&report, &seen);
    assert_no_stale_shm(&s.prefix);
}

/// `striker train cartpole --actors 2`: its supervisor restarts actors
/// killed with `kill -9` (pids from its roster, `actors.json`).
#[test]
fn train_supervisor_restarts_killed_actors() {
    let s = setup("kill-supervised");
    let mut train = spawn_command(
        s.dir.path(),
        "train",
        &mut striker(&[
            "train",
            "cartpole",
            "--actors",
            "2",
            // An upper bound only: it stops at the target (the default
            // 200,000 steps can end a slow run first).
            "--steps",
            "600000",
            "--prefix",
            &s.prefix,
            "--run-dir",
            s.run.path.to_str().unwrap(),
            "--json",
            "--set",
            "learner.max_runs_per_actor=1000",
        ]),
    );
    let train_pid = train.pid();
    let roster = s.run.path.join("actors.json");
    let started = Instant::now();
    // Only early in training (mean return < SUPERVISED_KILLS_BELOW), so
    // that a restart (after the supervisor's back-off) rejoins before
    // training ends and the supervisor stops its children.
    let seen = kill_during_training(
        &s.run,
        &mut train,
        &mut |id| {
            let list = common::read_json(&roster).expect("actors.json");
            let pid =
                list.as_array()
                    .unwrap()
                    .iter()
                    .find(|a| a["actor_id"] == id)
                    .and_then(|a| a["pid"].as_u64())
                    .unwrap_or_else(|| panic!("actor {id} is down: {list}")) as u32;
            assert_eq!(parent_pid(pid), Some(train_pid), "{pid} is train's child");
            // SAFETY: plain syscall; the pid was just checked to be a live
            // child of `train`, which reaps it only after this kill.
            assert_eq!(unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) }, 0);
        },
        &|st| {
            st["mean_return"]
                .as_f64()
                .is_some_and(|m| m < SUPERVISED_KILLS_BELOW)
        },
    );
    train.wait_success(TRAIN);
    let report = train.stdout_json();
    let kills = seen.iter().map(|r| r.len() as u64 - 1).sum::<u64>();
    eprintln!(
        "train_supervisor_restarts_killed_actors: {kills} kills, {} updates, {:.1} s, supervisor {}",
        report["updates"],
        started.elapsed().as_secs_f64(),
        report["supervisor"]
    );
    assert!(kills >= 3, "only {kills} kills before training ended");
    assert_eq!(
        report["supervisor"]["restarts"], kills,
        "{}",
        report["supervisor"]
    );
    assert_killed_runs(&report, &seen);
    assert_no_stale_shm(&s.prefix);
}

/// The parent of process `pid` (field 4 of `/proc/PID/stat`).
fn parent_pid(pid: u32) -> Option<u32> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    stat.rsplit_once(')')?
        .1
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

#[test]
fn kill_learner_and_resume() {
    let s = setup("kill-learner");
    let target = TARGET.to_string();
    let args = ["--target-return", &target, "--checkpoint-every", "1"];
    let mut learner = s.learner("learner-0", &args);
    let before = wait_status(&s.run, &mut learner, "the learner run id", START, |st| {
        st["learner_run_id"]
            .as_str()
            .is_some_and(|id| !id.is_empty())
    });
    let mut fleet = s.fleet(4, &[]);
    // (`updates.jsonl` has each update at once, `status.json` a second later.)
    common::wait_for(
        "5 updates",
        START,
        || learner.logs(),
        || (s.run.updates().len() >= 5).then_some(()),
    );
    learner.kill9();
    let ck_version = s.run.checkpoint_version().expect("a checkpoint");
    let run_id = s.run.checkpoint_metadata("learner.run_id").unwrap();
    let logged = s.run.updates();
    assert!(
        ck_version >= 4,
        "checkpoint v{ck_version} after ≥ 5 updates"
    );
    assert_eq!(before["learner_run_id"].as_str(), Some(run_id.as_str()));
    assert!(
        logged.len() as u64 >= ck_version,
        "{} update lines, checkpoint v{ck_version}",
        logged.len()
    );
    let actor_pids = fleet.pids();
    std::fs::remove_file(s.run.status_path()).unwrap();

    let mut args = args.to_vec();
    args.push("--resume");
    let mut resumed = s.learner("learner-1", &args);
    let report = finish(&s.run, &mut resumed, &mut fleet, TRAIN);
    eprintln!(
        "kill_learner_and_resume: killed after {} updates, checkpoint v{ck_version}, resumed to v{} ({} updates)",
        logged.len(),
        report["version"],
        report["updates"]
    );
    assert_eq!(fleet.pids(), actor_pids, "the actors were never restarted");
    assert_eq!(fleet.restarts, vec![0, 0]);
    assert_eq!(report["resumed"], true);
    assert_eq!(u64_of(&report, "start_version"), ck_version);
    assert_eq!(report["learner_run_id"].as_str(), Some(run_id.as_str()));
    assert!(u64_of(&report, "version") > ck_version);
    // The resumed learner's first update is the checkpoint's version + 1.
    let after = s.run.updates();
    let first_resumed = after
        .get(logged.len())
        .unwrap_or_else(|| panic!("no update after the resume"));
    assert_eq!(u64_of(first_resumed, "version"), ck_version + 1);
    assert_eq!(
        u64_of(&report, "updates"),
        u64_of(&report, "version"),
        "updates count across the resume"
    );
    assert_reached_target(&report);
    // Chunks the actors published while no learner listened never arrive:
    // then the identity cannot hold, and the report says exactly why
    // (skipped seqs, nothing else unaccounted).
    let acc = &report["accounting"];
    let lost = u64_of(acc, "lost");
    assert_eq!(u64_of(acc, "unaccounted"), lost, "{acc}");
    assert_eq!(report["identity_holds"], lost == 0, "{acc}");
    if lost > 0 {
        let err = report["identity_error"].as_str().unwrap();
        assert!(err.contains("skipped seqs"), "{err}");
    }
    assert_sums(&report);
    // The actors' runs continued: one run per actor id across both learners.
    for id in 0..2 {
        assert_eq!(runs_of(&report, id).len(), 1, "actor {id}");
    }
    assert_no_stale_shm(&s.prefix);
}

#[test]
fn frozen_learner_bounded_actor_memory() {
    let s = setup("frozen-learner");
    // Free-running actors (`policy_wait_ms = 0`: never wait for a newer
    // snapshot) of 16 envs: each produces chunks of 16 × 128 steps as fast
    // as it can step them, far more than the learner uses (the surplus is
    // rejected as stale) and, while it is frozen, than anything takes.
    let mut learner = s.learner(
        "learner",
        &["--max-updates", "30", "--set", "learner.ppo.num_envs=32"],
    );
    let mut fleet = s.fleet(16, &["--set", "actor.policy_wait_ms=0"]);
    wait_both_actors(&s, &mut learner);
    wait_status(&s.run, &mut learner, "3 updates", START, |st| {
        st["policy_version"].as_u64() >= Some(3)
    });
    let pids = fleet.pids();
    let base: Vec<u64> = pids.iter().map(|&p| rss_bytes(p).unwrap()).collect();
    freeze(&learner);
    let frozen_at = Instant::now();
    let updates_frozen = s.run.updates().len();
    let mut peak = base.clone();
    while frozen_at.elapsed() < FREEZE {
        for (i, &pid) in pids.iter().enumerate() {
            let rss = rss_bytes(pid).unwrap_or_else(|| {
                panic!(
                    "actor {i} died while the learner was frozen\n{}",
                    fleet.logs()
                )
            });
            peak[i] = peak[i].max(rss);
        }
        std::thread::sleep(RSS_EVERY);
    }
    assert_eq!(
        s.run.updates().len(),
        updates_frozen,
        "no update while frozen"
    );
    learner.signal(libc::SIGCONT);
    for i in 0..pids.len() {
        let growth = peak[i] - base[i];
        eprintln!(
            "frozen_learner_bounded_actor_memory: actor {i} RSS {:.1} MiB → peak {:.1} MiB (+{:.2} MiB) over {FREEZE:?}",
            base[i] as f64 / 1048576.0,
            peak[i] as f64 / 1048576.0,
            growth as f64 / 1048576.0
        );
        assert!(
            growth < RSS_GROWTH_BOUND,
            "actor {i} grew by {growth} bytes while the learner was frozen"
        );
    }
    let report = finish(&s.run, &mut learner, &mut fleet, TRAIN);
    for p in &fleet.procs {
        let actor = actor_report(p);
        eprintln!(
            "frozen_learner_bounded_actor_memory: {}: {} chunks, {} snapshots, {} backpressure retries, {} policy waits ran out",
            p.name,
            actor["chunks_sent"],
            actor["snapshots"],
            actor["backpressure_retries"],
            actor["policy_wait_timeouts"]
        );
        // A full transport held the actor back: it waited and retried
        // instead of queueing chunks.
        assert!(u64_of(&actor, "backpressure_retries") > 0, "{actor}");
        assert_eq!(actor["said_goodbye"], true, "{actor}");
    }
    assert_eq!(report["stop_reason"], "max_updates", "{report}");
    assert_eq!(u64_of(&report, "updates"), 30);
    assert_identity(&report);
    assert_eq!(fleet.restarts, vec![0, 0]);
    assert_no_stale_shm(&s.prefix);
}
