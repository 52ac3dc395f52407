//! NaN and ±Inf in any float field fail the decode, naming the field, the
//! element and its byte offset (and the view refuses them the same way).

mod common;

use striker_proto::TrajectoryChunk;
use striker_proto::codec::{
    DecodeError, DecodeErrorKind, Encode, decode_chunk, decode_heartbeat, decode_policy, view_chunk,
};

const BAD: [f32; 3] = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];

/// Checks `err` is a non-finite `bad` at element `index` of `field`, and that
/// its offset points at that float in `bytes`.
fn assert_non_finite(err: &DecodeError, bytes: &[u8], field: &str, index: usize, bad: f32) {
    let DecodeErrorKind::NonFinite { index: i, value } = err.kind else {
        panic!("{field}: expected NonFinite, got {err}");
    };
    assert_eq!((err.field, i), (field, index), "{err}");
    assert_eq!(value.to_bits(), bad.to_bits());
    let at = &bytes[err.offset..err.offset + 4];
    assert_eq!(
        f32::from_le_bytes(at.try_into().unwrap()).to_bits(),
        bad.to_bits()
    );
    assert!(err.to_string().contains(field), "{err}");
}

type Field = (&'static str, fn(&mut TrajectoryChunk) -> &mut [f32]);

#[test]
fn every_chunk_float_array_is_checked() {
    let fields: [Field; 9] = [
        ("obs", |c| &mut c.obs),
        ("actions", |c| &mut c.actions),
        ("dist", |c| &mut c.dist),
        ("log_std", |c| &mut c.log_std),
        ("log_probs", |c| &mut c.log_probs),
        ("values", |c| &mut c.values),
        ("rewards", |c| &mut c.rewards),
        ("truncation_values", |c| &mut c.truncation_values),
        ("last_values", |c| &mut c.last_values),
    ];
    for (field, get) in fields {
        for bad in BAD {
            let mut c = common::chunk();
            let v = get(&mut c);
            let index = v.len() - 1;
            v[index] = bad;
            let bytes = c.encode_to_vec();
            assert_non_finite(
                &decode_chunk(&bytes).unwrap_err(),
                &bytes,
                field,
                index,
                bad,
            );
            let mut aligned = vec![0u32; bytes.len() / 4];
            bytemuck::cast_slice_mut(&mut aligned).copy_from_slice(&bytes);
            let err = view_chunk(bytemuck::cast_slice(&aligned)).unwrap_err();
            assert_non_finite(&err, &bytes, field, index, bad);
        }
    }
}

#[test]
fn episode_returns_are_checked() {
    for bad in BAD {
        let mut c = common::chunk();
        c.episodes[1].0 = bad;
        let bytes = c.encode_to_vec();
        assert_non_finite(
            &decode_chunk(&bytes).unwrap_err(),
            &bytes,
            "episodes",
            1,
            bad,
        );
    }
}

#[test]
fn policy_weights_and_heartbeat_rate_are_checked() {
    for bad in BAD {
        let mut p = common::policy();
        p.weights[7] = bad;
        let bytes = p.encode_to_vec();
        assert_non_finite(
            &decode_policy(&bytes).unwrap_err(),
            &bytes,
            "weights",
            7,
            bad,
        );
        let mut h = common::heartbeat();
        h.steps_per_s = bad;
        let bytes = h.encode_to_vec();
        let err = decode_heartbeat(&bytes).unwrap_err();
        assert_non_finite(&err, &bytes, "steps_per_s", 0, bad);
    }
}

#[test]
fn a_nan_payload_with_any_bits_is_caught() {
    let mut c = common::chunk();
    c.rewards[4] = f32::from_bits(0x7FC0_1234);
    let bytes = c.encode_to_vec();
    let err = decode_chunk(&bytes).unwrap_err();
    assert_non_finite(&err, &bytes, "rewards", 4, f32::from_bits(0x7FC0_1234));
    assert!(
        err.to_string()
            .starts_with("TrajectoryChunk: field rewards at byte "),
        "{err}"
    );
    assert!(
        err.to_string().ends_with("element 4 is not finite (NaN)"),
        "{err}"
    );
}
