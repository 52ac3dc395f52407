//! The real G1's low-level interface: Unitree's messages and CRC
//! ([`msg`]), and the robot, motion capture and a fake robot over DDS
//! ([`dds`], RustDDS).

pub mod dds;
pub mod msg;

pub use dds::{FakeStats, G1Robot, G1Stats, MocapPose, MocapSource, run_fake_g1};
