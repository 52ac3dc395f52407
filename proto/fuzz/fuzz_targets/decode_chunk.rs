//! Any input: `decode_chunk` returns Ok or Err without panicking; what it
//! accepts re-encodes to exactly the input, `decode` agrees, and the
//! zero-copy view of an aligned copy equals the owned decode.
#![no_main]

use libfuzzer_sys::fuzz_target;
use striker_proto::codec::{Encode, Message, decode, decode_chunk, view_chunk};

fuzz_target!(|data: &[u8]| {
    let mut aligned = vec![0u32; data.len().div_ceil(4)];
    bytemuck::cast_slice_mut::<u32, u8>(&mut aligned)[..data.len()].copy_from_slice(data);
    let view = view_chunk(&bytemuck::cast_slice::<u32, u8>(&aligned)[..data.len()]);
    match decode_chunk(data) {
        Ok(chunk) => {
            assert_eq!(
                chunk.encode_to_vec(),
                data,
                "accepted a non-canonical encoding"
            );
            let view = view.expect("view refused what decode_chunk accepted");
            assert_eq!(view.to_owned(), chunk);
            assert_eq!(
                decode(data).expect("decode refused a chunk"),
                Message::Chunk(chunk)
            );
        }
        Err(_) => {
            assert!(view.is_err(), "view accepted what decode_chunk refused");
            assert!(!matches!(decode(data), Ok(Message::Chunk(_))));
        }
    }
});
