//! Any input: `decode_hello` returns Ok or Err without panicking; what it
//! accepts re-encodes to exactly the input, and `decode` agrees on
//! what is (and is not) this kind.
#![no_main]

use libfuzzer_sys::fuzz_target;
use striker_proto::codec::{Encode, Message, decode, decode_hello};

fuzz_target!(|data: &[u8]| {
    match decode_hello(data) {
        Ok(msg) => {
            assert_eq!(
                msg.encode_to_vec(),
                data,
                "accepted a non-canonical encoding"
            );
            assert_eq!(
                decode(data).expect("decode refused a Hello"),
                Message::Hello(msg)
            );
        }
        // `decode` may accept it as another kind, never as this one.
        Err(_) => assert!(!matches!(decode(data), Ok(Message::Hello(_)))),
    }
});
