//! Writes valid encodings of every message as seed corpora for the cargo
//! fuzz targets: `<dir>/decode_<kind>/<name>.bin`, `dir` the first
//! argument (default `proto/fuzz/corpus`).
//!
//! `cargo run --example codec_seeds -- proto/fuzz/corpus`

#[path = "../tests/common/mod.rs"]
mod common;

use std::path::PathBuf;

use striker_proto::codec::Encode;

fn main() -> std::io::Result<()> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or("proto/fuzz/corpus".into()),
    );
    let seeds: [(&str, &str, &dyn Encode); 8] = [
        ("decode_chunk", "gaussian", &common::chunk()),
        ("decode_chunk", "categorical", &common::categorical_chunk()),
        (
            "decode_chunk",
            "one_sample",
            &common::chunk_of(1, &[5], 1, 1, 1),
        ),
        ("decode_policy", "four_tensors", &common::policy()),
        ("decode_policy", "empty", &common::empty_policy()),
        ("decode_hello", "hello", &common::hello()),
        ("decode_heartbeat", "heartbeat", &common::heartbeat()),
        (
            "decode_heartbeat",
            "zero",
            &striker_proto::Heartbeat::default(),
        ),
    ];
    for (target, name, msg) in seeds {
        let path = dir.join(target).join(format!("{name}.bin"));
        std::fs::create_dir_all(path.parent().expect("a target folder"))?;
        std::fs::write(&path, msg.encode_to_vec())?;
        println!("{} ({} bytes)", path.display(), msg.encoded_len());
    }
    Ok(())
}
