//! A learner and its actors as processes: [`Fleet`] starts, kills and
//! restarts actors; [`wait_status`] and [`finish`] follow the learner
//! through its run folder; [`freeze`] stops a process.

use super::rundir::RunDir;
use crate::common::{ChildGuard, POLL, spawn_command, stopped_training, wait_for};
use serde_json::Value;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// How long a graceful stop (`SIGTERM` → final heartbeat → exit) may take.
pub const GRACEFUL: Duration = Duration::from_secs(20);
/// How long the kernel may take to show a `SIGSTOP`ped process stopped.
const STOPPING: Duration = Duration::from_secs(10);

/// How an actor process is started: `(actor id, generation) → command`;
/// generation 0 is the first start, each restart adds one.
pub type ActorLauncher = Box<dyn Fn(u32, u32) -> Command>;

/// Actor processes `0..n`, restartable (crash-only: a restart is a new
/// process, hence a new run id).
pub struct Fleet {
    launch: ActorLauncher,
    dir: PathBuf,
    /// Index = actor id.
    pub procs: Vec<ChildGuard>,
    /// Restarts per actor id.
    pub restarts: Vec<u32>,
}

impl Fleet {
    /// Starts actors `0..n`; their logs go to `dir/actor-ID-GEN.{out,err}`.
    pub fn start(n: u32, dir: &Path, launch: ActorLauncher) -> Fleet {
        let procs = (0..n)
            .map(|id| spawn_command(dir, &format!("actor-{id}-0"), &mut launch(id, 0)))
            .collect();
        Fleet {
            launch,
            dir: dir.to_path_buf(),
            procs,
            restarts: vec![0; n as usize],
        }
    }

    /// `kill -9` actor `id` (which must still be running) and start it
    /// again at once.
    pub fn kill_and_restart(&mut self, id: u32) {
        let i = id as usize;
        let status = self.procs[i].kill9();
        assert_eq!(
            status.signal(),
            Some(libc::SIGKILL),
            "{} had already exited: {status}\n{}",
            self.procs[i].name,
            self.procs[i].logs()
        );
        self.restarts[i] += 1;
        let name = format!("actor-{id}-{}", self.restarts[i]);
        let mut cmd = (self.launch)(id, self.restarts[i]);
        self.procs[i] = spawn_command(&self.dir, &name, &mut cmd);
    }

    pub fn pids(&self) -> Vec<u32> {
        self.procs.iter().map(ChildGuard::pid).collect()
    }

    /// Fails (quoting its logs) if an actor exited.
    pub fn assert_running(&mut self) {
        for p in &mut self.procs {
            if let Some(s) = p.try_status() {
                panic!("{} exited unexpectedly: {s}\n{}", p.name, p.logs());
            }
        }
    }

    /// `SIGTERM` to every actor, then each must exit 0 within [`GRACEFUL`].
    pub fn stop(&mut self) {
        self.assert_running();
        for p in &self.procs {
            p.signal(libc::SIGTERM);
        }
        for p in &mut self.procs {
            p.wait_success(GRACEFUL);
        }
    }

    /// The logs of every current actor, for failure messages.
    pub fn logs(&self) -> String {
        let all: Vec<&ChildGuard> = self.procs.iter().collect();
        crate::common::all_logs(&all)
    }
}

/// Polls `poll` until it returns `Some`, for at most `timeout`; `None`
/// after the deadline.
pub fn poll_until<T>(timeout: Duration, mut poll: impl FnMut() -> Option<T>) -> Option<T> {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(v) = poll() {
            return Some(v);
        }
        if Instant::now() >= deadline {
            return None;
        }
        std::thread::sleep(POLL);
    }
}

/// The state letter of `/proc/PID/stat` (`R`, `S`, `T` stopped, …).
fn proc_state(pid: u32) -> Option<char> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // `PID (COMM) STATE …`; COMM may hold spaces and parentheses.
    stat.rsplit_once(')')?.1.trim_start().chars().next()
}

/// Sends `SIGSTOP` and waits until the kernel shows the process stopped.
pub fn freeze(p: &ChildGuard) {
    p.signal(libc::SIGSTOP);
    wait_for(
        &format!("{} to stop", p.name),
        STOPPING,
        || p.logs(),
        || (proc_state(p.pid()) == Some('T')).then_some(()),
    );
}

/// Waits for a `status.json` of the learner that satisfies `pred`; fails
/// early, with the learner's logs, if the learner exits first.
pub fn wait_status(
    run: &RunDir,
    learner: &mut ChildGuard,
    what: &str,
    timeout: Duration,
    mut pred: impl FnMut(&Value) -> bool,
) -> Value {
    let found = poll_until(timeout, || {
        if let Some(s) = run.status().filter(|s| pred(s)) {
            return Some(Ok(s));
        }
        learner.try_status().map(Err)
    });
    match found {
        Some(Ok(s)) => s,
        Some(Err(e)) => panic!(
            "waiting for {what}: the learner exited ({e})\nlast status: {:?}\n{}",
            run.status(),
            learner.logs()
        ),
        None => panic!(
            "timed out after {timeout:?} waiting for {what}\nlast status: {:?}\n{}",
            run.status(),
            learner.logs()
        ),
    }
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

/// Once the learner stops training (target or update limit), stops the
/// actors gracefully, waits up to `timeout` for the learner to drain,
/// evaluate and exit 0, and returns its `report.json`.
pub fn finish(
    run: &RunDir,
    learner: &mut ChildGuard,
    fleet: &mut Fleet,
    timeout: Duration,
) -> Value {
    let what = "training to end";
    wait_status(run, learner, what, timeout, stopped_training);
    fleet.stop();
    learner.wait_success(timeout);
    run.report().unwrap_or_else(|| {
        panic!(
            "no report.json after the learner exited\n{}",
            learner.logs()
        )
    })
}

/// `striker ARGS…`.
pub fn striker<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Command {
    let mut c = Command::new(super::BIN);
    c.args(args);
    c
}
