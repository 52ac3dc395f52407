//! Seeded random mutations of valid encodings (byte flips, overwritten
//! words, truncation, extension): every decoder returns Ok or Err, never
//! panics, and whatever it accepts re-encodes to exactly the input and
//! decodes equal again.

mod common;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use striker_proto::codec::{
    DecodeError, Encode, Message, decode, decode_chunk, decode_heartbeat, decode_hello,
    decode_policy, view_chunk,
};

const ROUNDS: usize = 10_000;

fn mutate(rng: &mut ChaCha8Rng, valid: &[u8]) -> Vec<u8> {
    let mut b = valid.to_vec();
    for _ in 0..rng.random_range(1..=3) {
        match rng.random_range(0..6) {
            // Flip bits of one byte.
            0 | 1 if !b.is_empty() => {
                let i = rng.random_range(0..b.len());
                b[i] ^= 1 << rng.random_range(0..8);
            }
            // Overwrite an aligned word (a length, a count) with an edge value.
            2 if b.len() >= 8 => {
                let at = rng.random_range(0..b.len() / 4) * 4;
                let v: u32 =
                    [0, 1, 2, 7, 8, u32::MAX, 1 << 20, rng.random()][rng.random_range(0..8)];
                b[at..at + 4].copy_from_slice(&v.to_le_bytes());
            }
            3 => b.truncate(rng.random_range(0..=b.len())),
            4 => {
                let n = rng.random_range(1..=16);
                b.extend((0..n).map(|_| rng.random::<u8>()));
            }
            _ if !b.is_empty() => {
                let i = rng.random_range(0..b.len());
                b[i] = rng.random();
            }
            _ => {}
        }
    }
    b
}

/// Mutates `valid` ROUNDS times; returns how many mutants decoded.
fn fuzz(seed: u64, valid: &[u8], dec: fn(&[u8]) -> Result<Message, DecodeError>) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let own = dec(valid).expect("a valid seed").kind();
    let mut accepted = 0;
    for round in 0..ROUNDS {
        let input = mutate(&mut rng, valid);
        let generic = decode(&input);
        match dec(&input) {
            Ok(msg) => {
                accepted += 1;
                let again = msg.encode_to_vec();
                assert_eq!(
                    again, input,
                    "round {round}: accepted a non-canonical encoding"
                );
                assert_eq!(dec(&again).unwrap(), msg, "round {round}");
                assert_eq!(generic.unwrap(), msg, "round {round}");
            }
            Err(err) => {
                // `decode` may accept another kind, never this decoder's.
                let kind = generic.map(|m| m.kind());
                assert_ne!(
                    kind,
                    Ok(own),
                    "round {round}: decode accepted what {err} refused"
                );
                assert!(!err.to_string().is_empty());
            }
        }
    }
    eprintln!("seed {seed}: {accepted}/{ROUNDS} mutants accepted");
    accepted
}

#[test]
fn mutated_chunks_never_panic_and_accepted_ones_round_trip() {
    let valid = common::chunk().encode_to_vec();
    let accepted = fuzz(1, &valid, |b| {
        let owned = decode_chunk(b)?;
        let mut aligned = vec![0u32; b.len().div_ceil(4)];
        bytemuck::cast_slice_mut::<u32, u8>(&mut aligned)[..b.len()].copy_from_slice(b);
        let view = view_chunk(&bytemuck::cast_slice(&aligned)[..b.len()])
            .expect("view refused what decode accepted");
        assert_eq!(view.to_owned(), owned);
        Ok(Message::Chunk(owned))
    });
    assert!(accepted > 0 && accepted < ROUNDS, "{accepted} accepted");
}

#[test]
fn mutated_policies_never_panic_and_accepted_ones_round_trip() {
    let valid = common::policy().encode_to_vec();
    let accepted = fuzz(2, &valid, |b| decode_policy(b).map(Message::Policy));
    assert!(accepted > 0 && accepted < ROUNDS, "{accepted} accepted");
}

#[test]
fn mutated_hellos_never_panic_and_accepted_ones_round_trip() {
    let valid = common::hello().encode_to_vec();
    let accepted = fuzz(3, &valid, |b| decode_hello(b).map(Message::Hello));
    assert!(accepted > 0 && accepted < ROUNDS, "{accepted} accepted");
}

#[test]
fn mutated_heartbeats_never_panic_and_accepted_ones_round_trip() {
    let valid = common::heartbeat().encode_to_vec();
    let accepted = fuzz(4, &valid, |b| decode_heartbeat(b).map(Message::Heartbeat));
    assert!(accepted > 0 && accepted < ROUNDS, "{accepted} accepted");
}
