//! Malformed inputs fail cleanly with an error naming the field: truncated
//! at every length, trailing bytes, wrong magic/version/kind, absurd and
//! overflowing lengths, bad flags, non-zero padding, bad UTF-8.

mod common;

use striker_proto::MessageKind;
use striker_proto::codec::{
    DecodeError, DecodeErrorKind as K, DecodeLimits, Encode, Message, decode, decode_chunk,
    decode_chunk_with, decode_heartbeat, decode_hello, decode_policy, decode_policy_with,
};

type Decoder = fn(&[u8]) -> Result<Message, DecodeError>;

/// Each decoder with a valid encoding of its message.
fn decoders() -> [(MessageKind, Vec<u8>, Decoder); 4] {
    [
        (
            MessageKind::TrajectoryChunk,
            common::chunk().encode_to_vec(),
            |b| decode_chunk(b).map(Message::Chunk),
        ),
        (
            MessageKind::PolicySnapshot,
            common::policy().encode_to_vec(),
            |b| decode_policy(b).map(Message::Policy),
        ),
        (MessageKind::Hello, common::hello().encode_to_vec(), |b| {
            decode_hello(b).map(Message::Hello)
        }),
        (
            MessageKind::Heartbeat,
            common::heartbeat().encode_to_vec(),
            |b| decode_heartbeat(b).map(Message::Heartbeat),
        ),
    ]
}

fn put_u16(b: &mut [u8], at: usize, v: u16) {
    b[at..at + 2].copy_from_slice(&v.to_le_bytes());
}
fn put_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}
fn put_u64(b: &mut [u8], at: usize, v: u64) {
    b[at..at + 8].copy_from_slice(&v.to_le_bytes());
}

#[test]
fn every_prefix_of_every_message_is_truncated() {
    for (kind, bytes, dec) in decoders() {
        for len in 0..bytes.len() {
            for result in [dec(&bytes[..len]), decode(&bytes[..len])] {
                let err = result.unwrap_err();
                assert!(
                    matches!(err.kind, K::Truncated { have, .. } if have == len as u64),
                    "{kind:?} cut to {len}: {err}"
                );
            }
        }
    }
}

#[test]
fn trailing_bytes_are_refused() {
    for (kind, mut bytes, dec) in decoders() {
        let len = bytes.len();
        bytes.extend([0; 8]);
        let err = dec(&bytes).unwrap_err();
        assert_eq!(err.kind, K::TrailingBytes { extra: 8 }, "{kind:?}");
        assert_eq!((err.field, err.offset), ("body", len));
        // Also when the header's body_len covers them.
        put_u64(&mut bytes, 8, (len + 8 - 16) as u64);
        let err = dec(&bytes).unwrap_err();
        assert_eq!(err.kind, K::TrailingBytes { extra: 8 }, "{kind:?}: {err}");
        assert_eq!(err.offset, len, "{kind:?}");
    }
}

#[test]
fn wrong_magic_version_and_kind_are_refused() {
    for (kind, bytes, dec) in decoders() {
        let mut b = bytes.clone();
        b[0] = b'X';
        assert_eq!(dec(&b).unwrap_err().kind, K::BadMagic { found: *b"XTRK" });
        let mut b = bytes.clone();
        put_u16(&mut b, 4, 1);
        let err = dec(&b).unwrap_err();
        assert_eq!(
            err.kind,
            K::WrongVersion {
                found: 1,
                expected: 3
            }
        );
        assert_eq!(
            err.to_string(),
            "message: field header.schema_version at byte 4: schema version 1, this decoder reads version 3"
        );
        let mut b = bytes.clone();
        put_u16(&mut b, 6, 99);
        assert_eq!(dec(&b).unwrap_err().kind, K::UnknownKind(99));
        assert_eq!(decode(&b).unwrap_err().kind, K::UnknownKind(99));
        for league in [MessageKind::MatchResult, MessageKind::ReservoirSamples] {
            put_u16(&mut b, 6, league as u16);
            // Read as that kind's layout, which a chunk's body is not.
            assert_eq!(decode(&b).unwrap_err().message, Some(league));
            let err = dec(&b).unwrap_err();
            let wrong = K::WrongKind {
                expected: kind,
                found: league,
            };
            assert_eq!((err.kind, err.field), (wrong, "header.kind"));
        }
    }
    // Each decoder refuses the others' messages.
    for (kind, _, dec) in decoders() {
        for (found, bytes, _) in decoders().into_iter().filter(|d| d.0 != kind) {
            let err = dec(&bytes).unwrap_err();
            assert_eq!(
                err.kind,
                K::WrongKind {
                    expected: kind,
                    found
                }
            );
        }
    }
}

#[test]
fn absurd_body_lengths_are_refused_before_reading() {
    for (_, bytes, dec) in decoders() {
        let mut b = bytes[..40].to_vec();
        put_u64(&mut b, 8, 1 << 40);
        let err = dec(&b).unwrap_err();
        let limit = DecodeLimits::default().max_message_bytes;
        assert_eq!(
            err.kind,
            K::AbsurdLength {
                claimed: (1 << 40) + 16,
                limit
            }
        );
        assert_eq!((err.field, err.offset), ("header.body_len", 8));
        put_u64(&mut b, 8, u64::MAX);
        let err = dec(&b).unwrap_err();
        assert_eq!(
            err.kind,
            K::AbsurdLength {
                claimed: u64::MAX,
                limit
            }
        );
    }
}

#[test]
fn chunk_header_claims_are_checked_against_limits_and_the_input() {
    let bytes = common::chunk().encode_to_vec();
    let with = |at: usize, v: u32| {
        let mut b = bytes.clone();
        put_u32(&mut b, at, v);
        decode_chunk(&b).unwrap_err()
    };
    let limits = DecodeLimits::default();
    // 2^20 steps of 2^20 envs fit the limits; the input does not hold them.
    let mut b = bytes.clone();
    put_u32(&mut b, 20, 1 << 20);
    put_u32(&mut b, 48, 1 << 20);
    let err = decode_chunk(&b).unwrap_err();
    assert!(
        matches!(err.kind, K::Truncated { needed, have } if needed > 1 << 42 && have == bytes.len() as u64),
        "{err}"
    );
    assert_eq!(
        with(20, (1 << 20) + 1).kind,
        K::AbsurdLength {
            claimed: (1 << 20) + 1,
            limit: limits.max_steps as u64
        }
    );
    assert_eq!(with(48, u32::MAX).field, "chunk_header.num_envs");
    assert_eq!(with(52, u32::MAX).field, "chunk_header.obs_dim");
    assert_eq!(with(20, 0).kind, K::Zero);
    assert_eq!(with(48, 0).field, "chunk_header.num_envs");
    let err = with(64, 1);
    assert_eq!(
        err.kind,
        K::ShapeMismatch {
            found: 1,
            expected: 2
        }
    );
    let err = with(68, 10);
    assert_eq!(
        err.kind,
        K::AbsurdLength {
            claimed: 10,
            limit: 9
        }
    );
    assert_eq!(with(72, 4).kind, K::InvalidFlag { value: 4 });
    assert_eq!(with(76, u32::MAX).field, "chunk_header.extras_dim");
    // One extra float a sample more than the arrays hold.
    assert!(matches!(with(76, 3).kind, K::Truncated { .. }));
    // Sizes beyond 64 bits under limits that allow anything.
    let open = DecodeLimits {
        max_envs: u32::MAX,
        max_steps: u32::MAX,
        max_dims: u32::MAX,
        ..Default::default()
    };
    let mut b = bytes.clone();
    for at in [20, 48, 52] {
        put_u32(&mut b, at, u32::MAX);
    }
    assert_eq!(decode_chunk_with(&b, &open).unwrap_err().kind, K::Overflow);
}

#[test]
fn zero_steps_or_envs_are_refused() {
    for chunk in [
        common::chunk_of(0, &[1, 2], 3, 1, 1),
        common::chunk_of(2, &[], 3, 1, 1),
    ] {
        let err = decode_chunk(&chunk.encode_to_vec()).unwrap_err();
        assert_eq!(err.kind, K::Zero, "{err}");
    }
}

/// The offset of the one byte where two encodings differ.
fn differing_byte(a: &[u8], b: &[u8]) -> usize {
    let diff: Vec<usize> = (0..a.len()).filter(|&i| a[i] != b[i]).collect();
    assert_eq!(diff.len(), 1);
    diff[0]
}

#[test]
fn flag_bytes_other_than_0_or_1_are_refused() {
    let base = common::chunk();
    for field in ["terminated", "truncated"] {
        let mut flipped = base.clone();
        let flags = if field == "terminated" {
            &mut flipped.terminated
        } else {
            &mut flipped.truncated
        };
        flags[6] = !flags[6];
        let mut b = base.encode_to_vec();
        let at = differing_byte(&b, &flipped.encode_to_vec());
        b[at] = 2;
        let err = decode_chunk(&b).unwrap_err();
        assert_eq!(
            (err.kind, err.field, err.offset),
            (K::InvalidFlag { value: 2 }, field, at)
        );
    }
    let mut b = common::heartbeat().encode_to_vec();
    put_u32(&mut b, 64, 7);
    let err = decode_heartbeat(&b).unwrap_err();
    assert_eq!((err.kind, err.field), (K::InvalidFlag { value: 7 }, "last"));
}

#[test]
fn non_zero_padding_is_refused() {
    // Chunk: env_ids (3 × u32) end at 92, padding to 96; the terminated
    // flags (9 bytes) are padded by 7.
    let mut b = common::chunk().encode_to_vec();
    b[93] = 0x5A;
    let err = decode_chunk(&b).unwrap_err();
    assert_eq!(
        (err.kind, err.field, err.offset),
        (K::NonZeroPadding { value: 0x5A }, "env_ids", 93)
    );
    // Policy: 15 weights from 48 end at 108, padding to 112.
    let mut b = common::policy().encode_to_vec();
    b[111] = 1;
    let err = decode_policy(&b).unwrap_err();
    assert_eq!((err.field, err.offset), ("weights", 111));
    // Hello: "cartpole" fills 56..64 exactly; the hostname (13 bytes) at 64 is padded from 77.
    let mut b = common::hello().encode_to_vec();
    b[78] = b' ';
    let err = decode_hello(&b).unwrap_err();
    assert_eq!(
        (err.kind, err.field, err.offset),
        (K::NonZeroPadding { value: b' ' }, "hostname", 78)
    );
    let mut b = common::heartbeat().encode_to_vec();
    b[71] = 1;
    assert_eq!(decode_heartbeat(&b).unwrap_err().field, "reserved");
}

#[test]
fn strings_must_be_utf8_and_within_limits() {
    let mut b = common::hello().encode_to_vec();
    b[58] = 0xFF; // "ca\xFFtpole"
    let err = decode_hello(&b).unwrap_err();
    assert_eq!(
        (err.kind, err.field, err.offset),
        (K::BadUtf8 { valid_up_to: 2 }, "task", 58)
    );
    let mut b = common::hello().encode_to_vec();
    put_u32(&mut b, 40, 60_000); // hostname claims 60 000 bytes of ~90
    assert!(matches!(
        decode_hello(&b).unwrap_err().kind,
        K::Truncated { .. }
    ));
    put_u32(&mut b, 40, u32::MAX);
    let err = decode_hello(&b).unwrap_err();
    assert_eq!(
        (err.kind, err.field),
        (
            K::AbsurdLength {
                claimed: u32::MAX as u64,
                limit: 1 << 16
            },
            "hostname"
        )
    );

    let p = common::policy();
    let mut named = p.clone();
    named.manifest[0].name = "x".into();
    let mut b = p.encode_to_vec();
    let at = differing_byte(&b, &named.encode_to_vec());
    b[at] = 0xC0;
    let err = decode_policy(&b).unwrap_err();
    assert_eq!(
        (err.kind, err.field, err.offset),
        (K::BadUtf8 { valid_up_to: 0 }, "manifest.name", at)
    );
}

#[test]
fn policy_counts_are_checked_before_allocating() {
    let b = common::policy().encode_to_vec();
    let with = |at: usize, v: u64, wide: bool| {
        let mut b = b.clone();
        if wide {
            put_u64(&mut b, at, v)
        } else {
            put_u32(&mut b, at, v as u32)
        }
        decode_policy(&b).unwrap_err()
    };
    assert_eq!(with(32, u64::MAX, true).kind, K::Overflow);
    assert!(matches!(with(32, 1 << 40, true).kind, K::Truncated { .. }));
    assert_eq!(
        with(40, 1 << 17, false).kind,
        K::AbsurdLength {
            claimed: 1 << 17,
            limit: 1 << 16
        }
    );
    assert!(matches!(with(44, 1 << 16, false).kind, K::Truncated { .. }));
    let open = DecodeLimits {
        max_entries: u32::MAX,
        ..Default::default()
    };
    let mut huge = b.clone();
    put_u32(&mut huge, 40, u32::MAX);
    assert!(matches!(
        decode_policy_with(&huge, &open).unwrap_err().kind,
        K::Truncated { .. }
    ));
}

#[test]
fn manifest_entries_must_lie_inside_the_weights_and_not_collide() {
    let check = |edit: &dyn Fn(&mut striker_proto::PolicySnapshot), want: K, field: &str| {
        let mut p = common::policy();
        edit(&mut p);
        let err = decode_policy(&p.encode_to_vec()).unwrap_err();
        assert_eq!((err.kind.clone(), err.field), (want, field), "{err}");
    };
    check(
        &|p| p.manifest[1].offset = 14,
        K::OutOfBounds {
            index: 1,
            start: 14,
            end: 16,
            len: 15,
        },
        "manifest.offset",
    );
    check(
        &|p| p.manifest[3].offset = u64::MAX,
        K::Overflow,
        "manifest.shape",
    );
    check(
        &|p| p.manifest[0].shape = vec![u32::MAX; 3],
        K::Overflow,
        "manifest.shape",
    );
    check(
        &|p| p.manifest[1].offset = 11,
        K::Overlap { index: 1, other: 0 },
        "manifest.offset",
    );
    check(
        &|p| p.manifest[3].name = "w".into(),
        K::DuplicateName { index: 3, other: 0 },
        "manifest.name",
    );
    check(
        &|p| p.manifest[2].shape = vec![1; 9],
        K::AbsurdLength {
            claimed: 9,
            limit: 8,
        },
        "manifest.rank",
    );
    // Empty tensors may sit anywhere, even at the end of the weights.
    let mut p = common::policy();
    p.manifest[2].offset = 15;
    assert_eq!(decode_policy(&p.encode_to_vec()).unwrap(), p);
}
