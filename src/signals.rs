//! SIGTERM / SIGINT → a graceful [`Shutdown`], and signals to child
//! processes.
//!
//! [`stop_on_signals`] blocks both signals in the calling thread, which
//! every thread spawned afterwards inherits, and waits for them on one
//! thread with `sigwait(2)`: the first triggers the shutdown (an ordinary
//! thread may lock and notify; a signal handler may not), a second one
//! exits at once with 128 + the signal number. It must run before the
//! process starts any other thread (transports, rayon, progress bars).
//! A thread that unblocks signals for itself (a library's) could still
//! receive one and, by default, die with the whole process; so a handler
//! is installed as well, which only writes the signal number to a pipe
//! that a second thread reads, and both paths count towards the same
//! "first, second" rule. Children spawned by `std::process::Command` start
//! with an empty signal mask and default handlers.

use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering};
use striker_proto::Shutdown;

/// The write end of the handler's pipe (-1 until installed).
static PIPE_WRITE: AtomicI32 = AtomicI32::new(-1);

/// The handler: async-signal-safe, it only writes one byte.
extern "C" fn on_signal(sig: libc::c_int) {
    let fd = PIPE_WRITE.load(Ordering::Relaxed);
    if fd >= 0 {
        let byte = sig as u8;
        // SAFETY: write(2) is async-signal-safe; the buffer is a live local.
        unsafe { libc::write(fd, (&byte as *const u8).cast(), 1) };
    }
}

/// The signals that stop a service.
fn stop_set() -> libc::sigset_t {
    // SAFETY: sigemptyset initialises the set before sigaddset reads it;
    // both only write the local.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        set
    }
}

/// One received stop signal: the first stops gracefully, a second exits.
fn stop(sig: libc::c_int, seen: &AtomicUsize, shutdown: &Shutdown, who: &str) {
    let name = if sig == libc::SIGINT {
        "SIGINT"
    } else {
        "SIGTERM"
    };
    if seen.fetch_add(1, Ordering::SeqCst) == 0 {
        eprintln!("{who}: {name}: stopping gracefully (again to exit now)");
        shutdown.trigger();
    } else {
        eprintln!("{who}: {name} again: exiting");
        std::process::exit(128 + sig);
    }
}

/// Triggers `shutdown` on the first SIGTERM/SIGINT; exits on the second.
/// `who` names the service in the message printed on stderr.
pub fn stop_on_signals(shutdown: &Shutdown, who: &'static str) -> io::Result<()> {
    let set = stop_set();
    let mut fds = [0 as libc::c_int; 2];
    // SAFETY: `fds` has room for the two descriptors pipe2 writes.
    if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
        return Err(io::Error::last_os_error());
    }
    PIPE_WRITE.store(fds[1], Ordering::SeqCst);
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the action is zeroed, then its handler and empty mask set;
        // the old action is not asked for.
        let rc = unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            action.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, std::ptr::null_mut())
        };
        if rc != 0 {
            return Err(io::Error::last_os_error());
        }
    }
    // SAFETY: `set` is initialised; the old mask is not asked for.
    let rc = unsafe { libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) };
    if rc != 0 {
        return Err(io::Error::from_raw_os_error(rc));
    }
    let seen = Arc::new(AtomicUsize::new(0));
    let (sd, sn) = (shutdown.clone(), seen.clone());
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            loop {
                let mut sig: libc::c_int = 0;
                // SAFETY: both pointers are to live locals.
                if unsafe { libc::sigwait(&set, &mut sig) } == 0 {
                    stop(sig, &sn, &sd, who);
                }
            }
        })?;
    let (sd, read_fd) = (shutdown.clone(), fds[0]);
    std::thread::Builder::new()
        .name("signal-pipe".into())
        .spawn(move || {
            loop {
                let mut byte = 0u8;
                // SAFETY: reads one byte into a live local.
                let n = unsafe { libc::read(read_fd, (&mut byte as *mut u8).cast(), 1) };
                if n == 1 {
                    stop(byte as libc::c_int, &seen, &sd, who);
                } else if n < 0 && io::Error::last_os_error().kind() == io::ErrorKind::Interrupted {
                    continue;
                } else {
                    return;
                }
            }
        })?;
    Ok(())
}

/// Sends `signal` (e.g. `libc::SIGTERM`) to process `pid`.
pub fn send(pid: u32, signal: libc::c_int) -> io::Result<()> {
    let pid = libc::pid_t::try_from(pid)
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, format!("pid {pid}")))?;
    // SAFETY: kill(2) takes plain integers.
    if unsafe { libc::kill(pid, signal) } == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}
