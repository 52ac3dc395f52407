//! Decoders never allocate what the input merely claims: small inputs
//! whose headers claim gigabytes fail having allocated nothing (or, for
//! snapshots, a bounded multiple of the input). A counting global
//! allocator measures this thread's allocations during each decode.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use striker_proto::codec::{
    DecodeLimits, Encode, decode, decode_chunk_with, decode_hello, decode_policy_with, view_chunk,
};

struct Counting;

thread_local! {
    static ALLOCATED: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; only counts the bytes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATED.try_with(|a| a.set(a.get() + layout.size()));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Bytes this thread allocated while running `f`.
fn allocated_by<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = ALLOCATED.with(Cell::get);
    let r = f();
    (ALLOCATED.with(Cell::get) - before, r)
}

fn put_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

/// Limits that bound nothing but the 64-bit arithmetic.
fn open() -> DecodeLimits {
    DecodeLimits {
        max_message_bytes: u64::MAX,
        max_envs: u32::MAX,
        max_steps: u32::MAX,
        max_dims: u32::MAX,
        max_entries: u32::MAX,
        max_string_bytes: u32::MAX,
        max_rank: u32::MAX,
    }
}

#[test]
fn a_header_claiming_a_terabyte_allocates_nothing() {
    let mut b = common::heartbeat().encode_to_vec()[..40].to_vec();
    b[8..16].copy_from_slice(&(1u64 << 40).to_le_bytes());
    let (bytes, r) = allocated_by(|| decode(&b));
    assert!(r.is_err());
    assert_eq!(bytes, 0);
}

#[test]
fn a_chunk_claiming_2_pow_60_floats_allocates_nothing() {
    // 2^20 steps × 2^20 envs × 2^20 obs in a message of a few hundred bytes.
    let mut b = common::chunk().encode_to_vec();
    for at in [20, 48, 52] {
        put_u32(&mut b, at, 1 << 20);
    }
    let (bytes, r) = allocated_by(|| decode_chunk_with(&b, &open()));
    assert!(r.is_err());
    assert_eq!(bytes, 0);
    // Misaligned, the owned decoder's aligned copy is made only for input
    // that validates.
    let shifted = [&[0u8][..], &b].concat();
    let (bytes, r) = allocated_by(|| decode_chunk_with(&shifted[1..], &open()));
    assert!(r.is_err());
    assert_eq!(bytes, 0);
    let mut aligned = vec![0u64; b.len() / 8];
    bytemuck::cast_slice_mut(&mut aligned).copy_from_slice(&b);
    let (bytes, r) = allocated_by(|| view_chunk(bytemuck::cast_slice(&aligned)));
    assert!(r.is_err());
    assert_eq!(bytes, 0);
}

#[test]
fn a_snapshot_claiming_billions_of_entries_allocates_a_bounded_multiple_of_its_size() {
    let valid = common::policy().encode_to_vec();
    let claims: [(usize, u32); 4] = [
        (40, u32::MAX), // metadata entries
        (44, u32::MAX), // tensors
        (36, u32::MAX), // weights (high word of num_weights)
        (32, u32::MAX), // weights (low word)
    ];
    for (at, v) in claims {
        let mut b = valid.clone();
        put_u32(&mut b, at, v);
        let (bytes, r) = allocated_by(|| decode_policy_with(&b, &open()));
        assert!(r.is_err(), "claim at {at}");
        assert!(
            bytes < 8 * b.len(),
            "claim at {at}: {bytes} bytes allocated for {}",
            b.len()
        );
    }
}

#[test]
fn a_hello_claiming_4_gib_strings_allocates_nothing() {
    let mut b = common::hello().encode_to_vec();
    put_u32(&mut b, 44, u32::MAX);
    let (bytes, r) = allocated_by(|| decode_hello(&b));
    assert!(r.is_err());
    assert_eq!(bytes, 0);
}

#[test]
fn a_valid_decode_allocates_about_its_size() {
    let p = common::policy();
    let b = p.encode_to_vec();
    let (bytes, r) = allocated_by(|| decode_policy_with(&b, &open()));
    assert_eq!(r.unwrap(), p);
    assert!(
        bytes < 8 * b.len(),
        "{bytes} bytes for a {}-byte snapshot",
        b.len()
    );
}
