//! The two ends of a measured hand-off, over any [`Transport`]:
//!
//! - the learner end subscribes to the trajectory channel, validates every
//!   chunk in place ([`view_chunk`]; a chunk whose bytes do not start on a
//!   4-byte boundary is first copied to an aligned buffer and counted as
//!   realigned) and answers on the control channel;
//! - the actor end publishes chunks (encoding each into the transport's
//!   buffer) and runs the schedule: hello, then per size a ping-pong
//!   latency phase and a streaming phase, then stop.
//!
//! Every message either way is a real [`striker_proto::TrajectoryChunk`]; its
//! `policy_version` field carries the op (hello, ping, stream, stream end,
//! stop), its `actor_id` the size's
//! index, its `seq` the round trip's number. A ping is answered by a chunk
//! of the same size on the control channel, reliable like the trajectory
//! channel, so a round trip is two equal chunk hand-offs and one-way
//! latency is half of it. (The policy channel is not used: its
//! latest-value delivery differs, and a Zenoh policy `recv` adds a
//! freshness query per snapshot.) The learner end publishes on the control
//! channel and the actor end subscribes to it, the reverse of a service's
//! use; the transports do not care which end is which. A stream is as many
//! chunks as the actor can publish in the phase's time, then a
//! `StreamEnd`, answered with the count the learner validated; throughput
//! is the chunks over the time from the first publish to that answer.

use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use super::payload::{ChunkShape, Op, Tagged};
use super::stats::{AlignedBuf, LatencyStats};
use super::{BenchError, Throughput};
use striker_proto::codec::{VIEW_ALIGN, view_chunk};
use striker_proto::transport::{Channel, Publisher, Subscriber, Transport, TransportError};

/// Longest single wait of a receive loop between checks of the deadline
/// and of the peer being alive.
const POLL: Duration = Duration::from_millis(100);
/// How long the actor waits for the answer to one hello before sending
/// another.
const HELLO_RETRY: Duration = Duration::from_millis(200);

/// What the actor end does: the sizes and how long to measure each.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Plan {
    pub(crate) shapes: Vec<ChunkShape>,
    pub(crate) seconds: f64,
    pub(crate) min_round_trips: usize,
    pub(crate) warmup: usize,
    pub(crate) timeout_ms: u64,
}

impl Plan {
    fn timeout(&self) -> Duration {
        Duration::from_millis(self.timeout_ms)
    }
}

/// Messages one end validated and realigned, per size.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Counts {
    pub(crate) validated: u64,
    pub(crate) realigned: u64,
}

/// The actor end's measurements, per size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct SizeFigures {
    /// Round trip / 2.
    pub(crate) one_way: LatencyStats,
    pub(crate) stream: Throughput,
    pub(crate) counts: Counts,
}

/// A received chunk's protocol fields.
#[derive(Clone, Copy, Debug)]
struct Msg {
    op: Op,
    size_index: u32,
    seq: u64,
    len: usize,
}

/// The receiving half shared by both ends.
struct Receiver {
    name: &'static str,
    sub: Box<dyn Subscriber>,
    scratch: AlignedBuf,
}

impl Receiver {
    /// One validated chunk within `wait`, counted in `counts` by its size
    /// index (hellos and stops are not counted).
    fn recv(&mut self, wait: Duration, counts: &mut [Counts]) -> Result<Option<Msg>, BenchError> {
        let name = self.name;
        let scratch = &mut self.scratch;
        let mut got: Option<Result<(Msg, bool), BenchError>> = None;
        let arrived = self
            .sub
            .recv(wait, &mut |r| {
                let aligned = (r.bytes.as_ptr() as usize).is_multiple_of(VIEW_ALIGN);
                let bytes = if aligned {
                    r.bytes
                } else {
                    let copy = scratch.bytes_mut(r.bytes.len());
                    copy.copy_from_slice(r.bytes);
                    copy
                };
                got = Some(match view_chunk(bytes) {
                    Ok(v) => match Op::from_u64(v.policy_version) {
                        Some(op) => Ok((
                            Msg {
                                op,
                                size_index: v.actor_id,
                                seq: v.seq,
                                len: bytes.len(),
                            },
                            !aligned,
                        )),
                        None => Err(invalid(name, format!("unknown op {}", v.policy_version))),
                    },
                    Err(e) => Err(invalid(name, e.to_string())),
                });
            })
            .map_err(|e| transport_error(name, "receive", e))?;
        if !arrived {
            return Ok(None);
        }
        let (msg, realigned) = got.expect("recv reported a message")?;
        if matches!(msg.op, Op::Ping | Op::Stream | Op::StreamEnd) {
            let c = counts
                .get_mut(msg.size_index as usize)
                .ok_or_else(|| invalid(name, format!("size index {}", msg.size_index)))?;
            c.validated += 1;
            c.realigned += u64::from(realigned);
        }
        Ok(Some(msg))
    }

    /// Waits until `deadline` for a chunk with `op` (and `seq`, if given),
    /// skipping any other (stale answers of an earlier retry).
    fn expect(
        &mut self,
        op: Op,
        seq: Option<u64>,
        deadline: Instant,
        counts: &mut [Counts],
    ) -> Result<Msg, BenchError> {
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(BenchError::Timeout {
                    transport: self.name,
                    what: format!("{op:?} answer (seq {seq:?})"),
                });
            }
            if let Some(m) = self.recv(left.min(POLL), counts)?
                && m.op == op
                && seq.is_none_or(|s| s == m.seq)
            {
                return Ok(m);
            }
        }
    }
}

fn invalid(transport: &'static str, reason: String) -> BenchError {
    BenchError::Invalid { transport, reason }
}

fn transport_error(transport: &'static str, what: &str, source: TransportError) -> BenchError {
    BenchError::Transport {
        transport,
        what: what.to_string(),
        source,
    }
}

/// Publishes `msg`, retrying while the receiver applies backpressure, until
/// `deadline`.
fn send(
    name: &'static str,
    publisher: &mut dyn Publisher,
    msg: &Tagged,
    deadline: Instant,
) -> Result<(), BenchError> {
    loop {
        match publisher.publish(msg.len(), &mut |b| msg.encode_into(b)) {
            Ok(()) => return Ok(()),
            Err(TransportError::Backpressure { .. }) if Instant::now() < deadline => {}
            Err(e) => return Err(transport_error(name, "publish", e)),
        }
    }
}

/// The learner end, opened before the actor starts (so that the actor's
/// first chunks find its subscriber).
pub(crate) struct Learner {
    rx: Receiver,
    publisher: Box<dyn Publisher>,
    /// One answer per size, then the small one.
    pongs: Vec<Tagged>,
    small: Tagged,
    counts: Vec<Counts>,
    timeout: Duration,
}

impl Learner {
    pub(crate) fn open(
        name: &'static str,
        transport: &dyn Transport,
        shapes: &[ChunkShape],
        timeout: Duration,
    ) -> Result<Learner, BenchError> {
        let sub = transport
            .subscriber(Channel::Trajectory)
            .map_err(|e| transport_error(name, "trajectory subscriber", e))?;
        let publisher = transport
            .publisher(Channel::Control, Some(0))
            .map_err(|e| transport_error(name, "control publisher (the answers)", e))?;
        let largest = shapes.iter().map(|s| s.encoded_len()).max().unwrap_or(0);
        Ok(Learner {
            rx: Receiver {
                name,
                sub,
                scratch: AlignedBuf::new(largest),
            },
            publisher,
            pongs: shapes.iter().map(|&s| Tagged::new(s)).collect(),
            small: Tagged::new(ChunkShape::for_bytes(0)),
            counts: vec![Counts::default(); shapes.len()],
            timeout,
        })
    }

    /// Answers the actor until it sends `Stop`; fails when nothing arrives
    /// for the timeout or `alive` says the actor has gone.
    pub(crate) fn serve(
        &mut self,
        alive: &mut dyn FnMut() -> bool,
    ) -> Result<Vec<Counts>, BenchError> {
        let name = self.rx.name;
        let mut last = Instant::now();
        let mut streamed = 0u64;
        loop {
            let Some(m) = self.rx.recv(POLL, &mut self.counts)? else {
                if !alive() {
                    return Err(BenchError::PeerGone { transport: name });
                }
                if last.elapsed() > self.timeout {
                    return Err(BenchError::Timeout {
                        transport: name,
                        what: "chunk from the actor".into(),
                    });
                }
                continue;
            };
            last = Instant::now();
            let deadline = last + self.timeout;
            let answer = match m.op {
                Op::Hello | Op::Stop => {
                    self.small.tag(m.op, 0, m.seq);
                    &self.small
                }
                Op::Ping => {
                    let pong = &mut self.pongs[m.size_index as usize];
                    if pong.len() != m.len {
                        return Err(invalid(
                            name,
                            format!("ping of {} bytes for a size of {}", m.len, pong.len()),
                        ));
                    }
                    pong.tag(Op::Ping, m.size_index, m.seq);
                    pong
                }
                Op::Stream => {
                    streamed += 1;
                    continue;
                }
                Op::StreamEnd => {
                    self.small.tag(Op::StreamEnd, m.size_index, streamed);
                    streamed = 0;
                    &self.small
                }
            };
            send(name, &mut *self.publisher, answer, deadline)?;
            if m.op == Op::Stop {
                return Ok(std::mem::take(&mut self.counts));
            }
        }
    }
}

/// Runs `plan` as the actor end on `transport`.
pub(crate) fn run_actor(
    name: &'static str,
    transport: &dyn Transport,
    plan: &Plan,
) -> Result<Vec<SizeFigures>, BenchError> {
    let timeout = plan.timeout();
    // The answers' subscriber first, so no answer can miss it.
    let sub = transport
        .subscriber(Channel::Control)
        .map_err(|e| transport_error(name, "control subscriber (the answers)", e))?;
    let mut publisher = transport
        .publisher(Channel::Trajectory, Some(0))
        .map_err(|e| transport_error(name, "trajectory publisher", e))?;
    let largest = plan
        .shapes
        .iter()
        .map(|s| s.encoded_len())
        .max()
        .unwrap_or(0);
    let mut rx = Receiver {
        name,
        sub,
        scratch: AlignedBuf::new(largest),
    };
    let mut counts = vec![Counts::default(); plan.shapes.len()];
    let mut seq = 0u64;
    let mut small = Tagged::new(ChunkShape::for_bytes(0));

    // Hello until answered: a hello sent before the learner end's
    // subscriber was connected may be lost (iceoryx2 reaches only the
    // subscribers it knows of).
    let deadline = Instant::now() + timeout;
    loop {
        seq += 1;
        small.tag(Op::Hello, 0, seq);
        send(name, &mut *publisher, &small, deadline)?;
        let retry = (Instant::now() + HELLO_RETRY).min(deadline);
        match rx.expect(Op::Hello, Some(seq), retry, &mut counts) {
            Ok(_) => break,
            Err(BenchError::Timeout { .. }) if Instant::now() < deadline => {}
            Err(e) => return Err(e),
        }
    }

    let mut figures = Vec::new();
    for (index, &shape) in plan.shapes.iter().enumerate() {
        let index32 = index as u32;
        let mut chunk = Tagged::new(shape);
        let mut round_trip = |seq: u64, rx: &mut Receiver, counts: &mut [Counts]| {
            chunk.tag(Op::Ping, index32, seq);
            let start = Instant::now();
            send(name, &mut *publisher, &chunk, start + timeout)?;
            let m = rx.expect(Op::Ping, Some(seq), start + timeout, counts)?;
            let took = start.elapsed();
            if m.len != chunk.len() {
                return Err(invalid(
                    name,
                    format!("pong of {} bytes for a ping of {}", m.len, chunk.len()),
                ));
            }
            Ok::<_, BenchError>(took)
        };
        for _ in 0..plan.warmup {
            seq += 1;
            round_trip(seq, &mut rx, &mut counts)?;
        }
        let budget = Duration::from_secs_f64(plan.seconds);
        let mut halves = Vec::new();
        let start = Instant::now();
        while halves.len() < plan.min_round_trips || start.elapsed() < budget {
            seq += 1;
            halves.push(round_trip(seq, &mut rx, &mut counts)? / 2);
        }
        let one_way = LatencyStats::of(&mut halves).expect("at least one round trip");

        let start = Instant::now();
        let mut sent = 0u64;
        while sent < plan.min_round_trips as u64 || start.elapsed() < budget {
            chunk.tag(Op::Stream, index32, sent);
            send(name, &mut *publisher, &chunk, Instant::now() + timeout)?;
            sent += 1;
        }
        small.tag(Op::StreamEnd, index32, sent);
        send(name, &mut *publisher, &small, Instant::now() + timeout)?;
        let end = rx.expect(Op::StreamEnd, None, Instant::now() + timeout, &mut counts)?;
        let seconds = start.elapsed().as_secs_f64();
        if end.seq != sent {
            return Err(BenchError::Lost {
                transport: name,
                bytes: chunk.len(),
                sent,
                validated: end.seq,
            });
        }
        figures.push(SizeFigures {
            one_way,
            stream: Throughput::of(sent, chunk.len(), seconds),
            counts: Counts::default(),
        });
    }

    // Stop, answered, so the learner has it before this end closes.
    seq += 1;
    small.tag(Op::Stop, 0, seq);
    let deadline = Instant::now() + timeout;
    send(name, &mut *publisher, &small, deadline)?;
    rx.expect(Op::Stop, Some(seq), deadline, &mut counts)?;
    for (f, c) in figures.iter_mut().zip(counts) {
        f.counts = c;
    }
    Ok(figures)
}
