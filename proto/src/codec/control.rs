//! The control messages: [`Hello`] (a fixed part then three strings) and
//! [`Heartbeat`] (fixed size). Layout tables in [`crate::codec`].

use bytemuck::{Pod, Zeroable};

use super::error::{DecodeError, DecodeErrorKind};
use super::header::{DecodeLimits, HEADER_LEN, check_header};
use super::wire::{Encode, Reader, Writer, check_finite, check_zero, pad8};
use crate::messages::{Heartbeat, Hello, MessageKind};

/// The fixed part of a hello's body (message offsets 16..56); the task,
/// hostname and software strings follow, each padded to 8.
#[repr(C)]
#[derive(Pod, Zeroable, Clone, Copy, Debug, PartialEq, Eq)]
pub struct HelloHeader {
    pub actor_id: u32,
    pub envs: u32,
    pub run_id: u64,
    pub threads: u32,
    pub task_len: u32,
    pub hostname_len: u32,
    pub software_len: u32,
    /// [`Hello::task_hash`].
    pub task_hash: u64,
}

/// A heartbeat's whole body (message offsets 16..72).
#[repr(C)]
#[derive(Pod, Zeroable, Clone, Copy, Debug, PartialEq)]
pub struct HeartbeatBody {
    pub actor_id: u32,
    /// Finite.
    pub steps_per_s: f32,
    pub run_id: u64,
    pub chunks_sent: u64,
    pub env_steps: u64,
    pub policy_version: u64,
    pub rss_bytes: u64,
    /// 0 or 1.
    pub last: u32,
    /// Must be 0.
    pub reserved: u32,
}

const _: () = assert!(size_of::<HelloHeader>() == 40 && size_of::<HeartbeatBody>() == 56);

fn str_len(s: &str, field: &str) -> u32 {
    u32::try_from(s.len()).unwrap_or_else(|_| panic!("Hello::{field} exceeds u32 bytes"))
}

impl Encode for Hello {
    fn encoded_len(&self) -> usize {
        let strings = [&self.task, &self.hostname, &self.software];
        HEADER_LEN + size_of::<HelloHeader>() + strings.iter().map(|s| pad8(s.len())).sum::<usize>()
    }

    fn encode_into(&self, buf: &mut [u8]) {
        let mut w = Writer::new(buf, MessageKind::Hello, self.encoded_len());
        w.pod(&HelloHeader {
            actor_id: self.actor_id,
            envs: self.envs,
            run_id: self.run_id,
            threads: self.threads,
            task_len: str_len(&self.task, "task"),
            hostname_len: str_len(&self.hostname, "hostname"),
            software_len: str_len(&self.software, "software"),
            task_hash: self.task_hash,
        });
        for s in [&self.task, &self.hostname, &self.software] {
            w.padded(s.as_bytes());
        }
        w.finish();
    }
}

impl Encode for Heartbeat {
    fn encoded_len(&self) -> usize {
        HEADER_LEN + size_of::<HeartbeatBody>()
    }

    fn encode_into(&self, buf: &mut [u8]) {
        let mut w = Writer::new(buf, MessageKind::Heartbeat, self.encoded_len());
        w.pod(&HeartbeatBody {
            actor_id: self.actor_id,
            steps_per_s: self.steps_per_s,
            run_id: self.run_id,
            chunks_sent: self.chunks_sent,
            env_steps: self.env_steps,
            policy_version: self.policy_version,
            rss_bytes: self.rss_bytes,
            last: self.last as u32,
            reserved: 0,
        });
        w.finish();
    }
}

/// Decodes a hello under [`DecodeLimits::default`].
pub fn decode_hello(bytes: &[u8]) -> Result<Hello, DecodeError> {
    decode_hello_with(bytes, &DecodeLimits::default())
}

/// Decodes a hello under `limits` (each string at most
/// `max_string_bytes`, UTF-8).
pub fn decode_hello_with(bytes: &[u8], limits: &DecodeLimits) -> Result<Hello, DecodeError> {
    check_header(bytes, MessageKind::Hello, limits)?;
    let mut r = Reader::new(bytes, MessageKind::Hello);
    let h: HelloHeader = r.pod("hello_header")?;
    let lens = [
        ("task", 36, h.task_len),
        ("hostname", 40, h.hostname_len),
        ("software", 44, h.software_len),
    ];
    for (field, offset, len) in lens {
        if len > limits.max_string_bytes {
            let kind = DecodeErrorKind::AbsurdLength {
                claimed: len as u64,
                limit: limits.max_string_bytes as u64,
            };
            return Err(r.err(kind, field, offset));
        }
    }
    let least = lens.iter().map(|&(_, _, len)| len as u64).sum::<u64>();
    if least > r.remaining() {
        return Err(r.truncated(least, "hello_header"));
    }
    let mut strings = [const { String::new() }; 3];
    for (out, (field, _, len)) in strings.iter_mut().zip(lens) {
        *out = r.string(len, field)?.to_owned();
    }
    r.finish()?;
    let [task, hostname, software] = strings;
    Ok(Hello {
        actor_id: h.actor_id,
        run_id: h.run_id,
        envs: h.envs,
        threads: h.threads,
        task,
        task_hash: h.task_hash,
        hostname,
        software,
    })
}

/// Decodes a heartbeat under [`DecodeLimits::default`].
pub fn decode_heartbeat(bytes: &[u8]) -> Result<Heartbeat, DecodeError> {
    decode_heartbeat_with(bytes, &DecodeLimits::default())
}

/// Decodes a heartbeat under `limits` (finite `steps_per_s`, `last` 0/1).
pub fn decode_heartbeat_with(
    bytes: &[u8],
    limits: &DecodeLimits,
) -> Result<Heartbeat, DecodeError> {
    check_header(bytes, MessageKind::Heartbeat, limits)?;
    let mut r = Reader::new(bytes, MessageKind::Heartbeat);
    let b: HeartbeatBody = r.pod("heartbeat")?;
    r.finish()?;
    check_finite(&r, &b.steps_per_s.to_ne_bytes(), 4, "steps_per_s", 20)?;
    if b.last > 1 {
        let kind = DecodeErrorKind::InvalidFlag { value: b.last };
        return Err(r.err(kind, "last", 64));
    }
    check_zero(&r, &b.reserved.to_ne_bytes(), "reserved", 68)?;
    Ok(Heartbeat {
        actor_id: b.actor_id,
        run_id: b.run_id,
        chunks_sent: b.chunks_sent,
        env_steps: b.env_steps,
        policy_version: b.policy_version,
        rss_bytes: b.rss_bytes,
        steps_per_s: b.steps_per_s,
        last: b.last == 1,
    })
}
