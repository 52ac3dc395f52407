//! Helpers shared by the multi-process tests: `striker` child processes
//! that are killed when the test ends (however it ends), bounded waits
//! for files, JSON and exits, free TCP ports, unique iceoryx2 prefixes.
//!
//! Every wait takes a timeout and panics naming what it waited for (with
//! the children's logs), so a broken run fails instead of hanging; a
//! panic drops the guards, which SIGKILL their processes. Children also
//! get SIGKILL if the test thread dies (`PR_SET_PDEATHSIG`).

#![allow(dead_code)] // each test file uses its own subset

pub mod league;

use serde_json::Value;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How often a wait re-checks its condition (files, exits). Only the
/// polling granularity: every wait also has its own deadline.
pub const POLL: Duration = Duration::from_millis(50);

/// A `striker` child process; SIGKILLed and reaped on drop.
pub struct ChildGuard {
    pub name: String,
    child: Option<Child>,
    /// Its stdout (`name.out`) and stderr (`name.err`).
    pub stdout: PathBuf,
    pub stderr: PathBuf,
}

/// Starts `striker args...` with stdout/stderr in `dir/<name>.out|.err`.
pub fn spawn_striker(dir: &Path, name: &str, args: &[&str]) -> ChildGuard {
    spawn_command(
        dir,
        name,
        Command::new(env!("CARGO_BIN_EXE_striker")).args(args),
    )
}

/// Starts `cmd` (e.g. `ip netns exec ... striker ...`) the same way.
pub fn spawn_command(dir: &Path, name: &str, cmd: &mut Command) -> ChildGuard {
    let stdout = dir.join(format!("{name}.out"));
    let stderr = dir.join(format!("{name}.err"));
    let out = std::fs::File::create(&stdout).expect("create a log file");
    let err = std::fs::File::create(&stderr).expect("create a log file");
    cmd.stdin(Stdio::null()).stdout(out).stderr(err);
    // SAFETY: prctl(2) is async-signal-safe and touches no parent memory.
    unsafe {
        cmd.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let child = cmd
        .spawn()
        .unwrap_or_else(|e| panic!("starting {name} ({cmd:?}): {e}"));
    ChildGuard {
        name: name.to_string(),
        child: Some(child),
        stdout,
        stderr,
    }
}

impl ChildGuard {
    pub fn pid(&self) -> u32 {
        self.child.as_ref().expect("not yet reaped").id()
    }

    /// Sends `signal` (libc::SIGTERM, SIGKILL, SIGSTOP, SIGCONT, ...).
    pub fn signal(&self, signal: libc::c_int) {
        let pid = self.pid() as libc::pid_t;
        // SAFETY: kill(2) takes plain integers.
        let rc = unsafe { libc::kill(pid, signal) };
        assert_eq!(rc, 0, "kill({pid}, {signal}) for {}", self.name);
    }

    /// Has it exited? (Reaps it if so.)
    pub fn try_status(&mut self) -> Option<ExitStatus> {
        self.child
            .as_mut()
            .expect("not yet reaped")
            .try_wait()
            .expect("try_wait")
    }

    /// Waits up to `timeout` for the exit; panics with the logs otherwise.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = self.try_status() {
                return s;
            }
            if Instant::now() >= deadline {
                panic!(
                    "{} did not exit within {timeout:?}\n{}",
                    self.name,
                    self.logs()
                );
            }
            std::thread::sleep(POLL);
        }
    }

    /// Waits for a successful exit; panics with the logs otherwise.
    pub fn wait_success(&mut self, timeout: Duration) {
        let s = self.wait(timeout);
        assert!(
            s.success(),
            "{} exited with {s}\n{}",
            self.name,
            self.logs()
        );
    }

    /// SIGKILL and reap now (a crash, as `kill -9`).
    pub fn kill9(&mut self) -> ExitStatus {
        self.signal(libc::SIGKILL);
        self.wait(Duration::from_secs(10))
    }

    pub fn stdout_text(&self) -> String {
        std::fs::read_to_string(&self.stdout).unwrap_or_default()
    }

    /// Its stdout as JSON; panics with the logs if it is not.
    pub fn stdout_json(&self) -> Value {
        let text = self.stdout_text();
        serde_json::from_str(&text)
            .unwrap_or_else(|e| panic!("{}: stdout is not JSON ({e})\n{}", self.name, self.logs()))
    }

    /// Both logs, for failure messages.
    pub fn logs(&self) -> String {
        let err = std::fs::read_to_string(&self.stderr).unwrap_or_default();
        let out = self.stdout_text();
        let tail = |s: &str| {
            let lines: Vec<&str> = s.lines().collect();
            lines[lines.len().saturating_sub(40)..].join("\n")
        };
        // The process state (`Z`: exited, not yet reaped) from /proc.
        let state = std::fs::read_to_string(format!("/proc/{}/stat", self.pid()))
            .ok()
            .and_then(|s| {
                s.rsplit(')')
                    .next()
                    .map(|r| r.trim().chars().take(1).collect())
            })
            .unwrap_or_else(|| "gone".to_string());
        format!(
            "--- {} (state {state}) stderr (tail) ---\n{}\n--- {} stdout (tail) ---\n{}",
            self.name,
            tail(&err),
            self.name,
            tail(&out)
        )
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            if c.try_wait().ok().flatten().is_none() {
                let _ = c.kill();
            }
            let _ = c.wait();
        }
    }
}

/// Polls `f` until it returns `Some` or `timeout` passes; panics naming
/// `what` (and `context()`, e.g. the children's logs) on timeout.
pub fn wait_for<T>(
    what: &str,
    timeout: Duration,
    context: impl Fn() -> String,
    mut f: impl FnMut() -> Option<T>,
) -> T {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(v) = f() {
            return v;
        }
        if Instant::now() >= deadline {
            panic!(
                "timed out after {timeout:?} waiting for {what}\n{}",
                context()
            );
        }
        std::thread::sleep(POLL);
    }
}

/// The JSON in `path`, or `None` if it is missing or not (yet) valid.
pub fn read_json(path: &Path) -> Option<Value> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

/// Waits until `path` holds JSON for which `pred` holds; returns it.
pub fn wait_json(
    path: &Path,
    timeout: Duration,
    context: impl Fn() -> String,
    pred: impl Fn(&Value) -> bool,
) -> Value {
    // On a timeout, say what the file held last.
    let context = || {
        let last = std::fs::read_to_string(path).unwrap_or_else(|e| format!("({e})"));
        format!("last content: {last}\n{}", context())
    };
    wait_for(&format!("{}", path.display()), timeout, context, || {
        read_json(path).filter(|v| pred(v))
    })
}

/// The learner's status.json phase.
pub fn phase(status: &Value) -> &str {
    status["phase"].as_str().unwrap_or("")
}

/// Training has stopped (the learner drains, evaluates or is done).
pub fn stopped_training(status: &Value) -> bool {
    matches!(phase(status), "draining" | "evaluating" | "done")
}

/// A TCP port free on 127.0.0.1 right now (bound to :0, then released).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("bind 127.0.0.1:0")
        .port()
}

/// An iceoryx2 prefix (and Zenoh key prefix) unique to this test process
/// and `name`: letters, digits and '-'.
pub fn unique_prefix(name: &str) -> String {
    format!("{name}-{}", std::process::id())
}

/// Logs of several children, for failure messages.
pub fn all_logs(children: &[&ChildGuard]) -> String {
    children
        .iter()
        .map(|c| c.logs())
        .collect::<Vec<_>>()
        .join("\n")
}
