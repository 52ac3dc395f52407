//! # striker-proto
//!
//! The wire contract between Striker's services:
//!
//! - [`messages`]: the versioned message types, plain data
//!   ([`TrajectoryChunk`], [`PolicySnapshot`], [`Hello`], [`Heartbeat`],
//!   league kinds reserved in [`MessageKind`]);
//! - [`codec`]: their byte layout (a `repr(C)` header then flat, 8-byte
//!   padded arrays), the same on iceoryx2 shared memory and on Zenoh, with
//!   decoders that validate every size, float and flag;
//! - [`transport`]: the channels that carry encoded messages;
//! - [`Shutdown`]: the explicit stop signal of the services built on them;
//!
//! The codec builds without the default `iceoryx2`/`zenoh` features.
//!
//! ```
//! use striker_proto::codec::{Encode, Message, decode, decode_heartbeat, peek_kind};
//! use striker_proto::{Heartbeat, MessageKind};
//!
//! let beat = Heartbeat { actor_id: 3, env_steps: 4096, steps_per_s: 812.5, ..Default::default() };
//! let bytes = beat.encode_to_vec();
//! assert_eq!(bytes.len(), beat.encoded_len());
//! assert_eq!(peek_kind(&bytes)?, MessageKind::Heartbeat);
//! assert_eq!(decode_heartbeat(&bytes)?, beat);
//! assert_eq!(decode(&bytes)?, Message::Heartbeat(beat));
//!
//! // A cut message is refused, naming what is missing.
//! let err = decode_heartbeat(&bytes[..40]).unwrap_err();
//! assert_eq!(
//!     err.to_string(),
//!     "Heartbeat: field body at byte 16: truncated: needs 72 bytes, the input has 40"
//! );
//! # Ok::<(), striker_proto::codec::DecodeError>(())
//! ```

pub mod codec;
pub mod messages;
mod shutdown;
pub mod transport;

pub use messages::*;
pub use shutdown::Shutdown;
