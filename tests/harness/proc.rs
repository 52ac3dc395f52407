//! [`Proc`]: a `striker` child process tied to its test, and [`wait_for`].

use std::fs::File;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How often [`wait_for`] and [`Proc::wait`] look again.
const POLL: Duration = Duration::from_millis(50);
/// The bound on reaping a process that was sent `SIGKILL`.
const REAP: Duration = Duration::from_secs(10);
/// Bytes of each log quoted in a failure message.
const TAIL: usize = 3000;

/// The signals the tests send.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    Kill,
    Term,
    Stop,
    Cont,
}

impl Signal {
    fn raw(self) -> libc::c_int {
        match self {
            Signal::Kill => libc::SIGKILL,
            Signal::Term => libc::SIGTERM,
            Signal::Stop => libc::SIGSTOP,
            Signal::Cont => libc::SIGCONT,
        }
    }
}

/// A child process that dies with its test. Dropped unreaped, it gets
/// `SIGCONT` (in case it was stopped) and `SIGKILL` and is reaped; if the
/// thread that started it dies (the test process killed), the kernel sends
/// it `SIGKILL` (`PR_SET_PDEATHSIG`). Its stdout and stderr are in
/// `DIR/NAME.out` and `DIR/NAME.err`.
pub struct Proc {
    name: String,
    child: Child,
    out: PathBuf,
    err: PathBuf,
    /// `Some` once reaped; from then on no signal is sent (the pid may be
    /// reused).
    status: Option<ExitStatus>,
}

impl Proc {
    /// Starts `cmd` with stdin closed and its output in `dir`.
    pub fn spawn(name: &str, mut cmd: Command, dir: &Path) -> Proc {
        let out = dir.join(format!("{name}.out"));
        let err = dir.join(format!("{name}.err"));
        let file = |p: &Path| File::create(p).unwrap_or_else(|e| panic!("creating {p:?}: {e}"));
        cmd.stdin(Stdio::null())
            .stdout(file(&out))
            .stderr(file(&err));
        // A test process that is itself killed takes its children along.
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
        Proc {
            name: name.to_string(),
            child,
            out,
            err,
            status: None,
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Sends `sig`; panics once the process was reaped.
    pub fn signal(&self, sig: Signal) {
        assert!(
            self.status.is_none(),
            "{}: already reaped, not sending {sig:?}",
            self.name
        );
        // SAFETY: plain syscall; the pid is our unreaped child's, so it
        // cannot have been reused.
        let rc = unsafe { libc::kill(self.pid() as libc::pid_t, sig.raw()) };
        assert_eq!(
            rc,
            0,
            "{}: kill({}, {sig:?}): {}",
            self.name,
            self.pid(),
            std::io::Error::last_os_error()
        );
    }

    /// The process's state letter from `/proc/PID/stat` (`R`, `S`, `T`
    /// stopped, `Z`, …); `None` once reaped.
    pub fn state(&self) -> Option<char> {
        if self.status.is_some() {
            return None;
        }
        let stat = std::fs::read_to_string(format!("/proc/{}/stat", self.pid())).ok()?;
        // `PID (COMM) STATE …`; COMM may hold spaces and parentheses.
        stat.rsplit_once(')')?.1.trim_start().chars().next()
    }

    /// Sends `SIGSTOP` and waits until the kernel shows the process stopped.
    pub fn freeze(&self) {
        self.signal(Signal::Stop);
        wait_for(
            &format!("{} to stop", self.name),
            REAP,
            || (self.state() == Some('T')).then_some(()),
            || self.logs(),
        );
    }

    /// Reaps the process if it has exited; its status then.
    pub fn exited(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            self.status = self
                .child
                .try_wait()
                .unwrap_or_else(|e| panic!("{}: waitpid: {e}", self.name));
        }
        self.status
    }

    /// Waits up to `timeout` for the process to exit.
    pub fn wait_timeout(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = self.exited() {
                return Some(s);
            }
            if Instant::now() >= deadline {
                return None;
            }
            std::thread::sleep(POLL);
        }
    }

    /// Waits up to `timeout` for the process to exit; panics (quoting its
    /// logs) if it does not.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        self.wait_timeout(timeout).unwrap_or_else(|| {
            panic!(
                "{} still running after {timeout:?}\n{}",
                self.name,
                self.logs()
            )
        })
    }

    /// `kill -9` and reap.
    pub fn kill9(&mut self) -> ExitStatus {
        self.signal(Signal::Kill);
        self.wait(REAP)
    }

    /// `SIGTERM`, then waits up to `timeout` for the (graceful) exit.
    pub fn terminate(&mut self, timeout: Duration) -> ExitStatus {
        if self.exited().is_none() {
            self.signal(Signal::Term);
        }
        self.wait(timeout)
    }

    pub fn stdout(&self) -> String {
        std::fs::read_to_string(&self.out).unwrap_or_default()
    }

    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.err).unwrap_or_default()
    }

    /// The tails of stdout and stderr, for failure messages.
    pub fn logs(&self) -> String {
        fn tail(s: &str) -> &str {
            let mut start = s.len().saturating_sub(TAIL);
            while !s.is_char_boundary(start) {
                start += 1;
            }
            &s[start..]
        }
        format!(
            "--- {} stdout ({:?}) ---\n{}\n--- {} stderr ({:?}) ---\n{}",
            self.name,
            self.out,
            tail(&self.stdout()),
            self.name,
            self.err,
            tail(&self.stderr())
        )
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if self.exited().is_some() {
            return;
        }
        // SAFETY: as in `signal`; errors (already exited) do not matter.
        unsafe {
            libc::kill(self.pid() as libc::pid_t, libc::SIGCONT);
            libc::kill(self.pid() as libc::pid_t, libc::SIGKILL);
        }
        let _ = self.wait_timeout(REAP);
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

/// [`poll_until`] that panics naming `what` (and `context()`, e.g. logs)
/// after the deadline.
pub fn wait_for<T>(
    what: &str,
    timeout: Duration,
    poll: impl FnMut() -> Option<T>,
    context: impl FnOnce() -> String,
) -> T {
    poll_until(timeout, poll).unwrap_or_else(|| {
        panic!(
            "timed out after {timeout:?} waiting for {what}\n{}",
            context()
        )
    })
}
