//! Round trips: `decode(encode(x)) == x` for every message, the buffer
//! consumed exactly, the encoding canonical and 8-byte padded, and the
//! zero-copy chunk view equal to the owned decode.

mod common;

use striker_proto::codec::{
    ChunkView, DecodeErrorKind, Encode, HEADER_LEN, MAGIC, Message, MessageHeader, decode,
    decode_chunk, decode_heartbeat, decode_hello, decode_match, decode_policy, decode_samples,
    peek_kind, view_chunk,
};
use striker_proto::{MatchResult, MessageKind, ReservoirSamples, SCHEMA_VERSION};

/// Bytes copied to `shift` bytes past an 8-aligned address.
fn at_alignment(bytes: &[u8], shift: usize) -> (Vec<u64>, usize) {
    let mut store = vec![0u64; (bytes.len() + shift).div_ceil(8) + 1];
    bytemuck::cast_slice_mut::<u64, u8>(&mut store)[shift..shift + bytes.len()]
        .copy_from_slice(bytes);
    (store, shift)
}

fn slice(store: &[u64], shift: usize, len: usize) -> &[u8] {
    &bytemuck::cast_slice::<u64, u8>(store)[shift..shift + len]
}

fn all_messages() -> Vec<Message> {
    vec![
        Message::Chunk(common::chunk()),
        Message::Chunk(common::categorical_chunk()),
        Message::Chunk(common::chunk_of(1, &[5], 1, 1, 1)),
        Message::Chunk(common::chunk_of(4, &[1, 2, 3, 4, 5, 6, 7], 3, 3, 6)),
        Message::Policy(common::policy()),
        Message::Policy(common::empty_policy()),
        Message::Hello(common::hello()),
        Message::Hello(Default::default()),
        Message::Heartbeat(common::heartbeat()),
        Message::Heartbeat(Default::default()),
        Message::Match(MatchResult {
            agent: "a".into(),
            opponent: "br-5".into(),
            episodes: 3,
            score: 0.5,
            figures: vec![("hits".into(), [2.0, 1.0])],
            ..Default::default()
        }),
        Message::Match(MatchResult {
            episodes: 1,
            ..Default::default()
        }),
        Message::Samples(ReservoirSamples {
            agent: "a".into(),
            obs_dim: 3,
            action_dim: 1,
            obs: vec![0.5; 6],
            actions: vec![-1.0; 2],
            ..Default::default()
        }),
    ]
}

#[test]
fn every_message_round_trips_through_its_decoder_and_decode() {
    for msg in all_messages() {
        let bytes = msg.encode_to_vec();
        assert_eq!(bytes.len(), msg.encoded_len(), "{:?}", msg.kind());
        assert_eq!(bytes.len() % 8, 0, "{:?} not padded to 8", msg.kind());
        let header: MessageHeader = bytemuck::pod_read_unaligned(&bytes[..HEADER_LEN]);
        assert_eq!(header.magic, MAGIC);
        assert_eq!(header.schema_version, SCHEMA_VERSION);
        assert_eq!(header.kind, msg.kind() as u16);
        assert_eq!(header.body_len as usize, bytes.len() - HEADER_LEN);
        assert_eq!(peek_kind(&bytes).unwrap(), msg.kind());
        assert_eq!(decode(&bytes).unwrap(), msg);
        let own = match &msg {
            Message::Chunk(c) => decode_chunk(&bytes).unwrap() == *c,
            Message::Policy(p) => decode_policy(&bytes).unwrap() == *p,
            Message::Hello(h) => decode_hello(&bytes).unwrap() == *h,
            Message::Heartbeat(h) => decode_heartbeat(&bytes).unwrap() == *h,
            Message::Match(m) => decode_match(&bytes).unwrap() == *m,
            Message::Samples(s) => decode_samples(&bytes).unwrap() == *s,
        };
        assert!(own, "{:?}: its own decoder disagrees", msg.kind());
        // Canonical: what decodes re-encodes to the same bytes.
        assert_eq!(decode(&bytes).unwrap().encode_to_vec(), bytes);
    }
}

#[test]
fn round_trip_keeps_float_bits() {
    let mut c = common::chunk();
    c.obs[0] = -0.0;
    c.obs[1] = f32::MIN_POSITIVE / 8.0;
    c.rewards[2] = f32::MAX;
    c.values[3] = f32::MIN;
    let back = decode_chunk(&c.encode_to_vec()).unwrap();
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&back.obs), bits(&c.obs));
    assert_eq!(bits(&back.rewards), bits(&c.rewards));
    assert_eq!(bits(&back.values), bits(&c.values));
}

#[test]
fn encode_into_a_dirty_buffer_zeroes_the_padding() {
    for msg in all_messages() {
        let mut buf = vec![0xAB; msg.encoded_len()];
        msg.encode_into(&mut buf);
        assert_eq!(buf, msg.encode_to_vec(), "{:?}", msg.kind());
    }
}

#[test]
#[should_panic(expected = "buffer of 8 bytes")]
fn encode_into_a_buffer_of_the_wrong_length_panics() {
    common::heartbeat().encode_into(&mut [0; 8]);
}

#[test]
#[should_panic(expected = "TrajectoryChunk::obs has 44 elements, its shape says 45")]
fn encoding_a_chunk_whose_arrays_disagree_with_its_shape_panics() {
    let mut c = common::chunk();
    c.obs.pop();
    c.encode_to_vec();
}

#[test]
fn chunk_view_borrows_the_arrays_and_equals_the_owned_decode() {
    let c = common::chunk();
    let bytes = c.encode_to_vec();
    for shift in [0, 4] {
        let (store, shift) = at_alignment(&bytes, shift);
        let input = slice(&store, shift, bytes.len());
        let view: ChunkView<'_> = view_chunk(input).unwrap();
        assert_eq!(view.to_owned(), c);
        assert_eq!((view.num_envs(), view.samples()), (3, 9));
        assert_eq!(view.obs, &c.obs[..]);
        assert_eq!(view.episodes[1].episode_return, -3.25);
        assert_eq!(view.episodes[1].length, 7);
        // In place: the slices point into the input.
        let range = input.as_ptr_range();
        assert!(range.contains(&(view.obs.as_ptr() as *const u8)));
        assert!(range.contains(&(view.last_values.as_ptr() as *const u8)));
    }
}

#[test]
fn misaligned_input_is_refused_by_the_view_and_decoded_by_the_owned_decoder() {
    let c = common::chunk();
    let bytes = c.encode_to_vec();
    for shift in [1, 2, 3, 5, 6, 7] {
        let (store, shift) = at_alignment(&bytes, shift);
        let input = slice(&store, shift, bytes.len());
        let err = view_chunk(input).unwrap_err();
        assert!(
            matches!(err.kind, DecodeErrorKind::Misaligned { required: 4, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("use the owned decoder"), "{err}");
        assert_eq!(decode_chunk(input).unwrap(), c);
        assert_eq!(decode(input).unwrap(), Message::Chunk(c.clone()));
    }
}

#[test]
fn peek_kind_reads_the_header_only() {
    let bytes = common::chunk().encode_to_vec();
    assert_eq!(
        peek_kind(&bytes[..HEADER_LEN]).unwrap(),
        MessageKind::TrajectoryChunk
    );
    let mut league = bytes[..HEADER_LEN].to_vec();
    league[6..8].copy_from_slice(&(MessageKind::MatchResult as u16).to_le_bytes());
    assert_eq!(peek_kind(&league).unwrap(), MessageKind::MatchResult);
}
