//! [`Supervisor`]: child processes kept running, crash-only: a child that
//! exits while the supervisor is not stopping is started again (after
//! [`RESTART_BACKOFF`]) and counted. Each child has a thread that spawns it
//! and waits for it.
//!
//! Children start in their own process group (a terminal's Ctrl-C reaches
//! only the supervisor, which stops them in order) and get SIGTERM if the
//! supervising thread dies (`PR_SET_PDEATHSIG`: a supervisor killed with
//! `kill -9` leaves no orphans). [`Supervisor::stopper`] sends SIGTERM to every
//! child, [`Supervisor::finish`] waits for them, then SIGKILLs stragglers.
//!
//! The roster (`actors.json` in the run folder) is rewritten on every
//! start and exit: `[{actor_id, pid, starts, restarts, last_exit}]`, `pid`
//! null while the child is down.

use serde::Serialize;
use std::ffi::OsString;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use striker_proto::Shutdown;

/// Pause before restarting a child that exited (a crash loop stays slow).
pub const RESTART_BACKOFF: Duration = Duration::from_millis(500);

/// One child: an actor id and its command line.
#[derive(Clone, Debug)]
pub struct ChildSpec {
    pub actor_id: u32,
    pub program: PathBuf,
    pub args: Vec<OsString>,
    /// stdout and stderr are appended here.
    pub log: PathBuf,
}

/// One child's life so far (a roster line).
#[derive(Clone, Debug, Default, Serialize)]
pub struct ChildState {
    pub actor_id: u32,
    /// The running process (`None` while down).
    pub pid: Option<u32>,
    /// Processes started, and how many of them were restarts.
    pub starts: u64,
    pub restarts: u64,
    /// How the last process ended (`exit status: 0`, `signal: 9 (SIGKILL)`),
    /// or why it could not start.
    pub last_exit: Option<String>,
    /// Set once the supervisor stops: no more restarts.
    #[serde(skip)]
    stopping: bool,
}

/// What the supervisor did, for the report.
#[derive(Clone, Debug, Serialize)]
pub struct SupervisorReport {
    /// Σ restarts.
    pub restarts: u64,
    /// Children still running at the end of the grace period, killed.
    pub killed_at_stop: u64,
    pub actors: Vec<ChildState>,
}

struct Shared {
    children: Mutex<Vec<ChildState>>,
    /// Notified when a child thread ends.
    ended: Condvar,
    running_threads: Mutex<usize>,
    roster: PathBuf,
    /// Also stops restarts (the service's own shutdown).
    shutdown: Shutdown,
    on_event: Box<dyn Fn(String) + Send + Sync>,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Vec<ChildState>> {
        self.children.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Rewrites the roster (temp file + rename) from a locked view.
    fn write_roster(&self, children: &[ChildState]) {
        let tmp = self.roster.with_extension("json.tmp");
        let text = serde_json::to_string_pretty(children).expect("plain data serialises");
        if std::fs::write(&tmp, text)
            .and_then(|()| std::fs::rename(&tmp, &self.roster))
            .is_err()
        {
            (self.on_event)(format!(
                "warning: could not write {}",
                self.roster.display()
            ));
        }
    }
}

/// Keeps children running until stopped (see the module doc).
pub struct Supervisor {
    shared: Arc<Shared>,
    threads: Vec<JoinHandle<()>>,
    report: Option<SupervisorReport>,
}

impl Supervisor {
    /// Starts every child. `shutdown` (the service's) stops restarts too;
    /// `on_event` gets a line per exit and restart.
    pub fn start(
        specs: Vec<ChildSpec>,
        roster: &Path,
        shutdown: &Shutdown,
        on_event: Box<dyn Fn(String) + Send + Sync>,
    ) -> std::io::Result<Self> {
        let shared = Arc::new(Shared {
            children: Mutex::new(
                specs
                    .iter()
                    .map(|s| ChildState {
                        actor_id: s.actor_id,
                        ..ChildState::default()
                    })
                    .collect(),
            ),
            ended: Condvar::new(),
            running_threads: Mutex::new(specs.len()),
            roster: roster.to_path_buf(),
            shutdown: shutdown.clone(),
            on_event,
        });
        let mut threads = Vec::new();
        for (index, spec) in specs.into_iter().enumerate() {
            let shared = shared.clone();
            threads.push(
                std::thread::Builder::new()
                    .name(format!("supervise-{}", spec.actor_id))
                    .spawn(move || {
                        keep_running(&shared, index, &spec);
                        let mut n = shared
                            .running_threads
                            .lock()
                            .unwrap_or_else(|e| e.into_inner());
                        *n -= 1;
                        shared.ended.notify_all();
                    })?,
            );
        }
        Ok(Supervisor {
            shared,
            threads,
            report: None,
        })
    }

    /// A copy of every child's state.
    pub fn children(&self) -> Vec<ChildState> {
        self.shared.lock().clone()
    }

    /// A handle for another thread: no more restarts, SIGTERM to every
    /// running child; returns at once.
    pub fn stopper(&self) -> impl FnOnce() + Send + 'static {
        let shared = self.shared.clone();
        move || stop_all(&shared)
    }

    /// Stops, waits up to `grace` for the children to exit, SIGKILLs the
    /// rest and joins the threads. Idempotent.
    pub fn finish(&mut self, grace: Duration) -> SupervisorReport {
        if let Some(r) = &self.report {
            return r.clone();
        }
        stop_all(&self.shared);
        let deadline = Instant::now() + grace;
        let mut n = self
            .shared
            .running_threads
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        while *n > 0 {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            n = self
                .shared
                .ended
                .wait_timeout(n, left)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        drop(n);
        let mut killed = 0;
        for c in self.shared.lock().iter() {
            if let Some(pid) = c.pid
                && crate::signals::send(pid, libc::SIGKILL).is_ok()
            {
                killed += 1;
            }
        }
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        let actors = self.children();
        let report = SupervisorReport {
            restarts: actors.iter().map(|c| c.restarts).sum(),
            killed_at_stop: killed,
            actors,
        };
        self.report = Some(report.clone());
        report
    }
}

impl Drop for Supervisor {
    /// Never leaves children behind.
    fn drop(&mut self) {
        self.finish(Duration::from_secs(10));
    }
}

fn stop_all(shared: &Shared) {
    let mut children = shared.lock();
    for c in children.iter_mut() {
        c.stopping = true;
        if let Some(pid) = c.pid {
            let _ = crate::signals::send(pid, libc::SIGTERM);
        }
    }
}

/// Child `index`'s thread: start, wait, restart until stopping.
fn keep_running(shared: &Shared, index: usize, spec: &ChildSpec) {
    loop {
        let mut children = shared.lock();
        if children[index].stopping || shared.shutdown.is_triggered() {
            return;
        }
        let mut child = match spawn(spec) {
            Ok(c) => c,
            Err(e) => {
                children[index].last_exit = Some(format!("could not start: {e}"));
                shared.write_roster(&children);
                drop(children);
                (shared.on_event)(format!("actor {}: could not start: {e}", spec.actor_id));
                if shared.shutdown.wait_timeout(RESTART_BACKOFF) {
                    return;
                }
                continue;
            }
        };
        let state = &mut children[index];
        state.pid = Some(child.id());
        state.starts += 1;
        if state.starts > 1 {
            state.restarts += 1;
        }
        shared.write_roster(&children);
        drop(children);
        let status = child.wait();
        let mut children = shared.lock();
        let state = &mut children[index];
        state.pid = None;
        let how = match status {
            Ok(s) => describe(s),
            Err(e) => format!("wait failed: {e}"),
        };
        state.last_exit = Some(how.clone());
        let stopping = state.stopping || shared.shutdown.is_triggered();
        shared.write_roster(&children);
        drop(children);
        if stopping {
            return;
        }
        (shared.on_event)(format!(
            "actor {} exited ({how}); restarting",
            spec.actor_id
        ));
        if shared.shutdown.wait_timeout(RESTART_BACKOFF) {
            return;
        }
    }
}

fn spawn(spec: &ChildSpec) -> std::io::Result<std::process::Child> {
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&spec.log)?;
    let mut cmd = Command::new(&spec.program);
    cmd.args(&spec.args)
        .stdin(Stdio::null())
        .stdout(log.try_clone()?)
        .stderr(log)
        .process_group(0);
    // SAFETY: prctl(2) is async-signal-safe; the closure touches no memory
    // of the parent.
    unsafe {
        cmd.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    cmd.spawn()
}

fn describe(s: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (s.code(), s.signal()) {
        (Some(code), _) => format!("exit status {code}"),
        (None, Some(sig)) => format!("signal {sig}"),
        _ => s.to_string(),
    }
}
