//! # striker-proto
//!
//! The wire contract between Striker's services: versioned message types
//! ([`messages`]), plain data kept apart from how they are laid out in
//! bytes.

pub mod messages;

pub use messages::*;
pub mod transport;
