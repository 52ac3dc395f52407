//! [`NetnsPair`]: two network namespaces, "host A" and "host B", joined by
//! a veth pair and nothing else:
//!
//! ```text
//!   ns A: lo (127.0.0.1), vkPIDNa 10.253.N.1/24  ══ veth ══  vkPIDNb 10.253.N.2/24, lo (127.0.0.1) :ns B
//! ```
//!
//! Each namespace has its own loopback, so `127.0.0.1` in B is B's own and
//! never reaches a process of A; A's address is reachable from B only over
//! the veth. The addresses exist only inside the two namespaces, so pairs
//! of concurrent tests never collide even with the same subnet; names carry
//! the test process's pid and a counter. A pair left behind by a test
//! process that was itself killed is deleted by the next [`NetnsPair::create`].
//! Needs root and iproute2 (`ip netns`).

use std::net::Ipv4Addr;
use std::os::fd::AsRawFd;
use std::process::Command;
use std::sync::atomic::{AtomicU32, Ordering};

/// What every namespace and veth of this harness is named after.
const STEM: &str = "stk";

static NEXT: AtomicU32 = AtomicU32::new(0);

/// Two namespaces and the veth between them; both namespaces (and with
/// them the veth and anything bound in them) are deleted on drop, also
/// when the test panics. Processes started in them must be killed first
/// (declare the [`NetnsPair`] before them, so it drops after).
pub struct NetnsPair {
    pub a: String,
    pub b: String,
    /// A's end of the veth, in A.
    pub addr_a: Ipv4Addr,
    /// B's end of the veth, in B.
    pub addr_b: Ipv4Addr,
    veth_a: String,
}

/// Runs `ip ARGS`; the error quotes the command and its stderr.
fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("`ip {}`: {e} (is iproute2 installed?)", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "`ip {}`: {}: {}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

/// Deletes namespaces `stkPID[ab]N` whose test process `PID` is gone.
fn remove_orphans() {
    let Ok(out) = Command::new("ip").args(["netns", "list"]).output() else {
        return;
    };
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let Some(name) = line.split_whitespace().next() else {
            continue;
        };
        let Some(rest) = name.strip_prefix(STEM) else {
            continue;
        };
        let Some(pid) = rest.split(['a', 'b']).next() else {
            continue;
        };
        if !pid.is_empty()
            && pid.bytes().all(|b| b.is_ascii_digit())
            && !std::path::Path::new(&format!("/proc/{pid}")).exists()
        {
            let _ = ip(&["netns", "del", name]);
        }
    }
}

impl NetnsPair {
    /// Creates both namespaces with loopback up, the veth pair with one end
    /// in each, addressed and up. Fails (having removed what it made) if
    /// not root or without iproute2.
    pub fn create() -> Result<NetnsPair, String> {
        // SAFETY: plain syscall.
        if unsafe { libc::geteuid() } != 0 {
            return Err("network namespaces need root".into());
        }
        remove_orphans();
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let pid = std::process::id();
        let subnet = 1 + (n % 250) as u8;
        // Interface names stop at 15 bytes: "vk" + pid (≤ 7) + n + a/b.
        let pair = NetnsPair {
            a: format!("{STEM}{pid}a{n}"),
            b: format!("{STEM}{pid}b{n}"),
            addr_a: Ipv4Addr::new(10, 253, subnet, 1),
            addr_b: Ipv4Addr::new(10, 253, subnet, 2),
            veth_a: format!("vk{pid}{n}a"),
        };
        let veth_b = format!("vk{pid}{n}b");
        let (a, b, va, vb) = (&pair.a, &pair.b, &pair.veth_a, &veth_b);
        let cidr_a = format!("{}/24", pair.addr_a);
        let cidr_b = format!("{}/24", pair.addr_b);
        ip(&["netns", "add", a])?;
        ip(&["netns", "add", b])?;
        ip(&["link", "add", va, "type", "veth", "peer", "name", vb])?;
        ip(&["link", "set", va, "netns", a])?;
        ip(&["link", "set", vb, "netns", b])?;
        ip(&["-n", a, "addr", "add", &cidr_a, "dev", va])?;
        ip(&["-n", b, "addr", "add", &cidr_b, "dev", vb])?;
        for (ns, dev) in [(a, va), (b, vb)] {
            ip(&["-n", ns, "link", "set", dev, "up"])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        Ok(pair)
    }

    /// `ip netns exec NS PROGRAM`: add the program's arguments.
    pub fn command(&self, ns: &str, program: &str) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", ns, program]);
        c
    }
}

impl Drop for NetnsPair {
    fn drop(&mut self) {
        let _ = ip(&["netns", "del", &self.a]);
        let _ = ip(&["netns", "del", &self.b]);
        // Still in the root namespace if creation failed before moving it.
        let _ = ip(&["link", "del", &self.veth_a]);
    }
}

/// Runs `f` on a thread that joined network namespace `ns` (a thread's
/// namespace is its own: the rest of the test process stays where it is).
pub fn in_netns<T: Send>(ns: &str, f: impl FnOnce() -> T + Send) -> T {
    let path = format!("/run/netns/{ns}");
    let file = std::fs::File::open(&path).unwrap_or_else(|e| panic!("opening {path}: {e}"));
    std::thread::scope(|s| {
        s.spawn(|| {
            // SAFETY: plain syscall on an open namespace file; it changes
            // only this (scoped, short-lived) thread.
            let rc = unsafe { libc::setns(file.as_raw_fd(), libc::CLONE_NEWNET) };
            assert_eq!(rc, 0, "setns({path}): {}", std::io::Error::last_os_error());
            f()
        })
        .join()
        .expect("the thread in the namespace panicked")
    })
}
