//! Converts an MJCF robot into Striker's TOML robot description and prints it.
//!
//! `cargo run -p striker-sim --example mjcf_to_toml -- robot.xml > robot.toml`

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: mjcf_to_toml FILE.xml");
    match striker_sim::robot::import_mjcf(std::path::Path::new(&path)) {
        Ok(model) => print!("{}", model.to_toml_string()),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
