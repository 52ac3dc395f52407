//! Any input: `decode_heartbeat` satisfies the shared round-trip oracle
//! (`oracle.rs`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use striker_proto::codec::{Message, decode_heartbeat};

mod oracle;

fuzz_target!(|data: &[u8]| {
    oracle::round_trip(data, decode_heartbeat(data), Message::Heartbeat, |m| {
        matches!(m, Message::Heartbeat(_))
    });
});
