//! SIGTERM / SIGINT → a graceful [`Shutdown`], and signals to child
//! processes.
//!
//! [`stop_on_signals`] blocks both signals in the calling thread, which
//! every thread spawned afterwards inherits, and waits for them on one
//! thread with `sigwait(2)`: the first triggers the shutdown (an ordinary
//! thread may lock and notify; a signal handler may not), a second one
//! exits at once with 128 + the signal number. It must run before the
//! process starts any other thread (transports, rayon, progress bars), or
//! a signal may land on a thread that does not block it and kill the
//! process the default way. Children spawned by `std::process::Command`
//! start with an empty signal mask.

use std::io;
use striker_learner::service::Shutdown;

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

/// Triggers `shutdown` on the first SIGTERM/SIGINT; exits on the second.
/// `who` names the service in the message printed on stderr.
pub fn stop_on_signals(shutdown: &Shutdown, who: &'static str) -> io::Result<()> {
    let set = stop_set();
    // SAFETY: `set` is initialised; the old mask is not asked for.
    let rc = unsafe { libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) };
    if rc != 0 {
        return Err(io::Error::from_raw_os_error(rc));
    }
    let shutdown = shutdown.clone();
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            let mut seen = 0;
            loop {
                let mut sig: libc::c_int = 0;
                // SAFETY: both pointers are to live locals.
                if unsafe { libc::sigwait(&set, &mut sig) } != 0 {
                    continue;
                }
                seen += 1;
                let name = if sig == libc::SIGINT {
                    "SIGINT"
                } else {
                    "SIGTERM"
                };
                if seen == 1 {
                    eprintln!("{who}: {name}: stopping gracefully (again to exit now)");
                    shutdown.trigger();
                } else {
                    eprintln!("{who}: {name} again: exiting");
                    std::process::exit(128 + sig);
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
