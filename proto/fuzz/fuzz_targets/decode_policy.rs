//! Any input: `decode_policy` satisfies the shared round-trip oracle
//! (`oracle.rs`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use striker_proto::codec::{Message, decode_policy};

mod oracle;

fuzz_target!(|data: &[u8]| {
    oracle::round_trip(data, decode_policy(data), Message::Policy, |m| {
        matches!(m, Message::Policy(_))
    });
});
