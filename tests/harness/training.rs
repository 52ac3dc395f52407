//! A learner and its actors as processes: [`Fleet`] starts, kills and
//! restarts actors; [`wait_status`] and [`finish`] follow the learner
//! through its run folder.

use super::proc::{Proc, Signal, wait_for};
use super::rundir::RunDir;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// How long a graceful stop (`SIGTERM` → final heartbeat → exit) may take.
pub const GRACEFUL: Duration = Duration::from_secs(20);

/// How an actor process is started: `(actor id, generation) → command`;
/// generation 0 is the first start, each restart adds one.
pub type ActorLauncher = Box<dyn Fn(u32, u32) -> Command>;

/// Actor processes `0..n`, restartable (crash-only: a restart is a new
/// process, hence a new run id).
pub struct Fleet {
    launch: ActorLauncher,
    dir: PathBuf,
    /// Index = actor id.
    pub procs: Vec<Proc>,
    /// Restarts per actor id.
    pub restarts: Vec<u32>,
}

impl Fleet {
    /// Starts actors `0..n`; their logs go to `dir/actor-ID-GEN.{out,err}`.
    pub fn start(n: u32, dir: &Path, launch: ActorLauncher) -> Fleet {
        let procs = (0..n)
            .map(|id| Proc::spawn(&format!("actor-{id}-0"), launch(id, 0), dir))
            .collect();
        Fleet {
            launch,
            dir: dir.to_path_buf(),
            procs,
            restarts: vec![0; n as usize],
        }
    }

    /// `kill -9` actor `id` and start it again at once.
    pub fn kill_and_restart(&mut self, id: u32) {
        let i = id as usize;
        let status = self.procs[i].kill9();
        assert_eq!(
            std::os::unix::process::ExitStatusExt::signal(&status),
            Some(libc::SIGKILL),
            "{} had already exited: {status}\n{}",
            self.procs[i].name(),
            self.procs[i].logs()
        );
        self.restarts[i] += 1;
        let generation = self.restarts[i];
        let name = format!("actor-{id}-{generation}");
        self.procs[i] = Proc::spawn(&name, (self.launch)(id, generation), &self.dir);
    }

    pub fn pids(&self) -> Vec<u32> {
        self.procs.iter().map(Proc::pid).collect()
    }

    /// Fails (quoting its logs) if an actor exited.
    pub fn assert_running(&mut self) {
        for p in &mut self.procs {
            if let Some(s) = p.exited() {
                panic!("{} exited unexpectedly: {s}\n{}", p.name(), p.logs());
            }
        }
    }

    /// `SIGTERM` to every actor, then each must exit 0 within [`GRACEFUL`].
    pub fn stop(&mut self) {
        for p in &mut self.procs {
            if p.exited().is_none() {
                p.signal(Signal::Term);
            }
        }
        for p in &mut self.procs {
            let s = p.wait(GRACEFUL);
            assert!(s.success(), "{} exited with {s}\n{}", p.name(), p.logs());
        }
    }

    /// The logs of every current actor, for failure messages.
    pub fn logs(&self) -> String {
        self.procs
            .iter()
            .map(Proc::logs)
            .collect::<Vec<_>>()
            .join("\n")
    }
}

/// Waits for a `status.json` of the learner that satisfies `pred`; fails
/// early, with the learner's logs, if the learner exits first.
pub fn wait_status(
    run: &RunDir,
    learner: &mut Proc,
    what: &str,
    timeout: Duration,
    mut pred: impl FnMut(&Value) -> bool,
) -> Value {
    let mut exited = None;
    let found = super::proc::poll_until(timeout, || {
        if let Some(s) = run.status().filter(|s| pred(s)) {
            return Some(Some(s));
        }
        if let Some(e) = learner.exited() {
            exited = Some(e);
            return Some(None);
        }
        None
    });
    match (found, exited) {
        (Some(Some(s)), _) => s,
        (_, Some(e)) => panic!(
            "waiting for {what}: the learner exited ({e})\nlast status: {:?}\n{}",
            run.status(),
            learner.logs()
        ),
        _ => panic!(
            "timed out after {timeout:?} waiting for {what}\nlast status: {:?}\n{}",
            run.status(),
            learner.logs()
        ),
    }
}

/// The learner's phase in a status (`training`, `draining`, …).
pub fn phase(status: &Value) -> &str {
    status["phase"].as_str().unwrap_or("")
}

/// The run ids (hex) `status.json` lists for `actor_id` with at least one
/// chunk received.
pub fn runs_with_chunks(status: &Value, actor_id: u32) -> Vec<String> {
    status["actors"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|a| a["actor_id"] == actor_id && a["chunks_received"].as_u64() > Some(0))
        .filter_map(|a| a["run_id"].as_str().map(str::to_string))
        .collect()
}

/// Once the learner stops training (target or update limit; or it has
/// exited), stops the actors gracefully, waits up to `timeout` for the
/// learner to drain, evaluate and exit 0, and returns its `report.json`.
pub fn finish(run: &RunDir, learner: &mut Proc, fleet: &mut Fleet, timeout: Duration) -> Value {
    super::proc::poll_until(timeout, || {
        if learner.exited().is_some() {
            return Some(());
        }
        run.status()
            .filter(|s| !matches!(phase(s), "training" | "starting" | ""))
            .map(|_| ())
    })
    .unwrap_or_else(|| {
        panic!(
            "timed out after {timeout:?} waiting for training to end\nlast status: {:?}\n{}\n{}",
            run.status(),
            learner.logs(),
            fleet.logs()
        )
    });
    fleet.stop();
    let status = learner.wait(timeout);
    assert!(
        status.success(),
        "the learner exited with {status}\n{}",
        learner.logs()
    );
    wait_for(
        "report.json",
        Duration::from_secs(5),
        || run.report(),
        || learner.logs(),
    )
}

/// `striker ARGS…`.
pub fn striker<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Command {
    let mut c = Command::new(super::BIN);
    c.args(args);
    c
}
