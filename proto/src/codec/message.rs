//! [`Message`]: any message with a layout, and [`decode`], which reads the
//! header's kind and dispatches to that kind's decoder.

use super::chunk_decode::decode_chunk_with;
use super::control::{decode_heartbeat_with, decode_hello_with};
use super::error::DecodeError;
use super::header::{DecodeLimits, peek_kind};
use super::league::{decode_match_with, decode_samples_with};
use super::policy::decode_policy_with;
use super::wire::Encode;
use crate::messages::{
    Heartbeat, Hello, MatchResult, MessageKind, PolicySnapshot, ReservoirSamples, TrajectoryChunk,
};

/// One decoded message of any kind.
// A chunk's 360 bytes of Vec headers are moved once per decode; boxing
// would add an allocation to every decode for no gain.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Message {
    Chunk(TrajectoryChunk),
    Policy(PolicySnapshot),
    Hello(Hello),
    Heartbeat(Heartbeat),
    Match(MatchResult),
    Samples(ReservoirSamples),
}

impl Message {
    pub fn kind(&self) -> MessageKind {
        match self {
            Message::Chunk(_) => MessageKind::TrajectoryChunk,
            Message::Policy(_) => MessageKind::PolicySnapshot,
            Message::Hello(_) => MessageKind::Hello,
            Message::Heartbeat(_) => MessageKind::Heartbeat,
            Message::Match(_) => MessageKind::MatchResult,
            Message::Samples(_) => MessageKind::ReservoirSamples,
        }
    }

    fn inner(&self) -> &dyn Encode {
        match self {
            Message::Chunk(m) => m,
            Message::Policy(m) => m,
            Message::Hello(m) => m,
            Message::Heartbeat(m) => m,
            Message::Match(m) => m,
            Message::Samples(m) => m,
        }
    }
}

impl Encode for Message {
    fn encoded_len(&self) -> usize {
        self.inner().encoded_len()
    }

    fn encode_into(&self, buf: &mut [u8]) {
        self.inner().encode_into(buf)
    }
}

/// Decodes a message of any kind under [`DecodeLimits::default`].
pub fn decode(bytes: &[u8]) -> Result<Message, DecodeError> {
    decode_with(bytes, &DecodeLimits::default())
}

/// Decodes a message of any kind under `limits`.
pub fn decode_with(bytes: &[u8], limits: &DecodeLimits) -> Result<Message, DecodeError> {
    Ok(match peek_kind(bytes)? {
        MessageKind::TrajectoryChunk => Message::Chunk(decode_chunk_with(bytes, limits)?),
        MessageKind::PolicySnapshot => Message::Policy(decode_policy_with(bytes, limits)?),
        MessageKind::Hello => Message::Hello(decode_hello_with(bytes, limits)?),
        MessageKind::Heartbeat => Message::Heartbeat(decode_heartbeat_with(bytes, limits)?),
        MessageKind::MatchResult => Message::Match(decode_match_with(bytes, limits)?),
        MessageKind::ReservoirSamples => Message::Samples(decode_samples_with(bytes, limits)?),
    })
}
