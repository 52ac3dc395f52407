//! Any input: `decode_hello` satisfies the shared round-trip oracle
//! (`oracle.rs`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use striker_proto::codec::{Message, decode_hello};

mod oracle;

fuzz_target!(|data: &[u8]| {
    oracle::round_trip(data, decode_hello(data), Message::Hello, |m| {
        matches!(m, Message::Hello(_))
    });
});
