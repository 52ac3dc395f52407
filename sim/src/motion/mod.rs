//! The motion library: reference clips for imitation rewards and resets.
//!
//! A [`MotionClip`] is a sequence of [`MotionFrame`]s (root pose, 29 joint
//! angles and their velocities) at a fixed rate; everything the library
//! hands out is at [`CONTROL_FPS`] = 50 Hz. Sources:
//!
//! - LAFAN-style G1 CSV files ([`load_lafan_csv`]: 30 Hz in, resampled to
//!   50 Hz, every cell validated with line/column errors);
//! - the built-in boxing set ([`MotionLibrary::builtin`]: guard, jab,
//!   cross, hook, uppercut, slip, step_in, step_out, generated from
//!   keyframes with leg IK keeping the feet planted, plus `_mirror`
//!   southpaw versions; [`HELD_OUT_CLIPS`] and their mirrors are the
//!   held-out split, [`MotionLibrary::builtin_split`]);
//! - a binary cache ([`write_cache`] / [`read_cache`], magic `STKMOT`).
//!
//! Mirroring ([`MotionClip::mirrored`], [`MirrorTable`]) reflects across
//! the x-z plane with a swap/sign table derived from the model.
//!
//! ```
//! use striker_sim::motion::{MotionLibrary, inspect};
//! let model = striker_sim::robot::g1();
//! let lib = MotionLibrary::builtin(&model);
//! let jab = lib.get("jab").unwrap();
//! assert_eq!(jab.fps, 50.0);
//! let summary = inspect(jab, &model);
//! assert_eq!(summary.frames, jab.frames.len());
//! ```

mod builtin;
mod cache;
mod clip;
mod csv;
mod error;
mod ik;
mod keys;
mod library;
mod mirror;

pub use builtin::{
    BuiltinClip, BuiltinSplit, FOOT_LINKS, HELD_OUT_CLIPS, builtin_clip, builtin_names,
    guard_stance, is_held_out,
};
pub use cache::{CACHE_MAGIC, CACHE_VERSION, decode_cache, encode_cache, read_cache, write_cache};
pub use clip::{
    CONTROL_FPS, MotionClip, MotionFrame, SEAM_LIMIT_RAD, fix_quaternion_signs, ground_pose,
};
pub use csv::{
    JOINT_LIMIT_TOLERANCE, LAFAN_FPS, QUAT_NORM_TOLERANCE, load_lafan_csv, parse_lafan_csv,
};
pub use error::MotionError;
pub use ik::{IK_TOLERANCE, LegIk};
pub use library::{ClipSummary, JointRange, MotionLibrary, NEAR_LIMIT_MARGIN, inspect};
pub use mirror::{
    MIRROR_SUFFIX, MIRROR_TOLERANCE, MirrorTable, mirror_axial, mirror_name, mirror_point,
    mirror_quat,
};
