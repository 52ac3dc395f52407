//! The round-trip oracle shared by the fuzz targets: a kind's decoder
//! returns Ok or Err without panicking; what it accepts re-encodes to
//! exactly the input and `decode` returns the same message; what it refuses
//! `decode` may accept as another kind, never as this one.

use std::fmt::Debug;
use striker_proto::codec::{DecodeError, Encode, Message, decode};

/// Checks `decoded` (this kind's decoder on `data`): `wrap` makes the
/// `Message` that `decode` must return, `is_kind` tells this kind's
/// messages from the others.
pub fn round_trip<T: Encode + Debug>(
    data: &[u8],
    decoded: Result<T, DecodeError>,
    wrap: fn(T) -> Message,
    is_kind: fn(&Message) -> bool,
) {
    match decoded {
        Ok(msg) => {
            assert_eq!(
                msg.encode_to_vec(),
                data,
                "accepted a non-canonical encoding"
            );
            let decoded = decode(data).expect("decode refused what the kind's decoder accepted");
            assert_eq!(decoded, wrap(msg));
        }
        Err(_) => assert!(!decode(data).is_ok_and(|m| is_kind(&m))),
    }
}
