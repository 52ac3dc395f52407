//! Where the two ends of a hand-off run: two threads of this process, or
//! this process (the learner end) and a child process (the actor end)
//! that the caller's [`ChildLauncher`] starts and that calls [`run_child`].
//!
//! The child gets its `ActorSpec` as one JSON argument and prints its
//! figures as one JSON line on stdout; its stderr is the parent's.

use std::io::Read;
use std::net::TcpListener;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use super::pingpong::{Counts, Learner, Plan, SizeFigures, run_actor};
use super::{BenchError, BenchTransport, Placement};
use striker_proto::transport::zenoh::{ZenohConfig, ZenohTransport};
use striker_proto::transport::{Iceoryx2Config, Iceoryx2Transport, Transport, TransportError};

/// Builds the command that runs the actor end in a child process: given
/// the spec's JSON, a command whose program calls [`run_child`] with it
/// and prints the returned line (the `striker` binary:
/// `striker bench transport --child <spec>`).
pub type ChildLauncher<'a> = &'a dyn Fn(&str) -> Command;

/// The actor end's transport: its side of the learner's configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum ActorTransport {
    Iceoryx2(Iceoryx2Config),
    Zenoh(Box<ZenohConfig>),
}

impl ActorTransport {
    fn name(&self) -> &'static str {
        match self {
            ActorTransport::Iceoryx2(_) => BenchTransport::Iceoryx2.name(),
            ActorTransport::Zenoh(_) => BenchTransport::Zenoh.name(),
        }
    }

    fn open(&self) -> Result<Box<dyn Transport>, BenchError> {
        let opened: Result<Box<dyn Transport>, TransportError> = match self {
            ActorTransport::Iceoryx2(c) => {
                Iceoryx2Transport::open(c.clone()).map(|t| Box::new(t) as _)
            }
            ActorTransport::Zenoh(c) => {
                ZenohTransport::open((**c).clone()).map(|t| Box::new(t) as _)
            }
        };
        opened.map_err(|source| BenchError::Transport {
            transport: self.name(),
            what: "open the actor end".into(),
            source,
        })
    }
}

/// What the child process is told.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct ActorSpec {
    pub(crate) transport: ActorTransport,
    pub(crate) plan: Plan,
}

/// The actor end of a child process: parses `spec_json` (the actor spec
/// made by the parent), runs it, and returns the figures as the one JSON
/// line the child must print on stdout.
pub fn run_child(spec_json: &str) -> Result<String, BenchError> {
    let spec: ActorSpec = serde_json::from_str(spec_json).map_err(|e| BenchError::Child {
        transport: "?",
        reason: format!("child spec is not valid: {e}"),
    })?;
    let transport = spec.transport.open()?;
    let figures = run_actor(spec.transport.name(), &*transport, &spec.plan)?;
    drop(transport);
    serde_json::to_string(&figures).map_err(|e| BenchError::Child {
        transport: spec.transport.name(),
        reason: format!("figures to JSON: {e}"),
    })
}

/// Both ends' figures for one transport and placement, per size.
pub(crate) struct PairFigures {
    pub(crate) actor: Vec<SizeFigures>,
    pub(crate) learner: Vec<Counts>,
}

/// An iceoryx2 prefix no other run uses (process id, clock, counter).
fn unique_prefix() -> String {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    format!("bench-{}-{nanos}-{n}", std::process::id())
}

/// Opens the learner end of `transport`, returning it with the config the
/// actor end must use.
fn open_learner(
    transport: BenchTransport,
    largest: usize,
) -> Result<(Box<dyn Transport>, ActorTransport), BenchError> {
    let name = transport.name();
    let err = |what: &str, source| BenchError::Transport {
        transport: name,
        what: what.to_string(),
        source,
    };
    match transport {
        BenchTransport::Iceoryx2 => {
            let config = Iceoryx2Config {
                prefix: unique_prefix(),
                max_actors: 1,
                max_learners: 1,
                max_message_bytes: Iceoryx2Config::default().max_message_bytes.max(largest),
                ..Iceoryx2Config::default()
            };
            let t = Iceoryx2Transport::open(config.clone())
                .map_err(|e| err("open the learner end", e))?;
            Ok((Box::new(t), ActorTransport::Iceoryx2(config)))
        }
        BenchTransport::Zenoh => {
            let max_message_bytes = ZenohConfig::default().max_message_bytes.max(largest);
            // A port picked free can be taken before zenoh binds it: retry.
            let mut last = None;
            for _ in 0..5 {
                let port = TcpListener::bind("127.0.0.1:0")
                    .and_then(|l| l.local_addr())
                    .map(|a| a.port())
                    .map_err(|e| BenchError::Child {
                        transport: name,
                        reason: format!("no free loopback port: {e}"),
                    })?;
                let endpoint = format!("tcp/127.0.0.1:{port}");
                let learner = ZenohConfig {
                    listen: vec![endpoint.clone()],
                    max_message_bytes,
                    ..ZenohConfig::default()
                };
                match ZenohTransport::open(learner) {
                    Ok(t) => {
                        let actor = ZenohConfig {
                            connect: vec![endpoint],
                            max_message_bytes,
                            ..ZenohConfig::default()
                        };
                        return Ok((Box::new(t), ActorTransport::Zenoh(Box::new(actor))));
                    }
                    Err(e) => last = Some(e),
                }
            }
            Err(err(
                "open the learner end on a free loopback port",
                last.expect("five attempts"),
            ))
        }
    }
}

/// Measures `transport` with the actor end placed as `placement`.
pub(crate) fn run_pair(
    transport: BenchTransport,
    placement: Placement,
    plan: &Plan,
    launcher: Option<ChildLauncher<'_>>,
) -> Result<PairFigures, BenchError> {
    let name = transport.name();
    let largest = plan
        .shapes
        .iter()
        .map(|s| s.encoded_len())
        .max()
        .unwrap_or(0);
    let (learner_transport, actor_transport) = open_learner(transport, largest)?;
    let mut learner = Learner::open(name, &*learner_transport, &plan.shapes, plan_timeout(plan))?;
    let figures = match placement {
        Placement::Threads => std::thread::scope(|s| {
            let actor = s.spawn(|| {
                let t = actor_transport.open()?;
                run_actor(name, &*t, plan)
            });
            let served = learner.serve(&mut || !actor.is_finished());
            let acted = actor
                .join()
                .map_err(|_| BenchError::PeerGone { transport: name })?;
            // The actor's own error says more than the learner's timeout.
            let acted = acted?;
            Ok::<_, BenchError>(PairFigures {
                actor: acted,
                learner: served?,
            })
        })?,
        Placement::Processes => {
            let launcher = launcher.ok_or(BenchError::Config {
                key: "placements",
                value: "processes".into(),
                reason: "needs a child launcher (the striker binary provides one)",
            })?;
            let spec = ActorSpec {
                transport: actor_transport,
                plan: plan.clone(),
            };
            let json = serde_json::to_string(&spec).expect("the spec serialises");
            run_child_pair(name, launcher(&json), &mut learner, plan_timeout(plan))?
        }
    };
    drop(learner);
    drop(learner_transport);
    Ok(figures)
}

fn plan_timeout(plan: &Plan) -> Duration {
    Duration::from_millis(plan.timeout_ms)
}

/// Starts the child, serves it, and reads its figures.
fn run_child_pair(
    name: &'static str,
    mut command: Command,
    learner: &mut Learner,
    timeout: Duration,
) -> Result<PairFigures, BenchError> {
    let child_err = |reason: String| BenchError::Child {
        transport: name,
        reason,
    };
    let mut child = command
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| child_err(format!("spawn {command:?}: {e}")))?;
    let mut stdout = child.stdout.take().expect("piped");
    let done = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let reader_done = done.clone();
    std::thread::spawn(move || {
        let mut out = String::new();
        let read = stdout.read_to_string(&mut out).map(|_| out);
        reader_done.store(true, Ordering::Release);
        let _ = tx.send(read);
    });
    let kill = |child: &mut Child| {
        let _ = child.kill();
        let _ = child.wait();
    };
    let served = learner.serve(&mut || !done.load(Ordering::Acquire));
    let learner_counts = match served {
        Ok(c) => c,
        Err(e) => {
            // The child prints its own error, if it had one, on stderr.
            kill(&mut child);
            return Err(e);
        }
    };
    let out = match rx.recv_timeout(timeout) {
        Ok(Ok(out)) => out,
        Ok(Err(e)) => {
            kill(&mut child);
            return Err(child_err(format!("reading its output: {e}")));
        }
        Err(_) => {
            kill(&mut child);
            return Err(child_err(format!("no figures within {timeout:?}")));
        }
    };
    // Its stdout is closed: it has exited or is exiting.
    let status = child
        .wait()
        .map_err(|e| child_err(format!("waiting for it: {e}")))?;
    if !status.success() {
        return Err(child_err(format!(
            "exited with {status} (its stderr says why)"
        )));
    }
    let line = out
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("");
    let actor: Vec<SizeFigures> = serde_json::from_str(line)
        .map_err(|e| child_err(format!("figures are not JSON ({e}): {line:?}")))?;
    Ok(PairFigures {
        actor,
        learner: learner_counts,
    })
}
