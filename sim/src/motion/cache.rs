//! A compact binary cache of a [`MotionLibrary`], for fast loading.
//!
//! Layout (little endian):
//!
//! ```text
//! magic        6 bytes  "STKMOT"
//! version      u32      CACHE_VERSION
//! clip_count   u32
//! clip_count × {
//!   name_len   u32, name: name_len bytes of UTF-8
//!   fps        f64
//!   frames     u32 (≥ 1)
//!   joints     u32
//!   data       frames × (3 + 4 + joints + 3 + 3 + joints) f32:
//!              root_pos xyz, root_quat wxyz, joints, root_lin_vel xyz,
//!              root_ang_vel xyz, joint_vel
//! }
//! checksum     u64      FNV-1a 64 of every byte before it
//! ```
//!
//! Reading never trusts a claimed length: each one is checked against the
//! bytes that remain before anything is allocated. Values come back with
//! f32 precision; quaternions are renormalised.

use super::clip::{MotionClip, MotionFrame};
use super::error::MotionError;
use super::library::MotionLibrary;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::path::Path;

/// First bytes of every cache file.
pub const CACHE_MAGIC: &[u8; 6] = b"STKMOT";
/// Format version written and accepted.
pub const CACHE_VERSION: u32 = 1;
/// Accepted `|‖q‖ − 1|` of a stored quaternion (f32 rounding is ~1e-7).
const CACHE_QUAT_TOLERANCE: f64 = 1e-3;
/// f32 values per frame besides the joints: root position (3), quaternion
/// (4), linear (3) and angular (3) velocity.
const FIXED_FLOATS: usize = 13;
/// Size of the trailing checksum, bytes.
const CHECKSUM_BYTES: usize = 8;

/// FNV-1a 64-bit hash.
fn fnv1a(bytes: &[u8]) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    bytes
        .iter()
        .fold(OFFSET, |h, b| (h ^ u64::from(*b)).wrapping_mul(PRIME))
}

/// Encodes a library in the cache format.
pub fn encode_cache(lib: &MotionLibrary) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(CACHE_MAGIC);
    out.extend_from_slice(&CACHE_VERSION.to_le_bytes());
    out.extend_from_slice(&(lib.clips.len() as u32).to_le_bytes());
    for clip in &lib.clips {
        out.extend_from_slice(&(clip.name.len() as u32).to_le_bytes());
        out.extend_from_slice(clip.name.as_bytes());
        out.extend_from_slice(&clip.fps.to_le_bytes());
        out.extend_from_slice(&(clip.frames.len() as u32).to_le_bytes());
        let nj = clip.frames.first().map_or(0, |f| f.joints.len());
        out.extend_from_slice(&(nj as u32).to_le_bytes());
        for f in &clip.frames {
            let q = f.root_quat;
            let wxyz = [q.w, q.i, q.j, q.k];
            let head = f.root_pos.iter().chain(wxyz.iter());
            let tail = f.root_lin_vel.iter().chain(f.root_ang_vel.iter());
            for v in head.chain(&f.joints).chain(tail).chain(&f.joint_vel) {
                out.extend_from_slice(&(*v as f32).to_le_bytes());
            }
        }
    }
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// Writes a library to a cache file.
pub fn write_cache(lib: &MotionLibrary, path: &Path) -> Result<(), MotionError> {
    std::fs::write(path, encode_cache(lib)).map_err(|e| MotionError::io(path, e))
}

/// Reads a cache file.
pub fn read_cache(path: &Path) -> Result<MotionLibrary, MotionError> {
    let bytes = std::fs::read(path).map_err(|e| MotionError::io(path, e))?;
    decode_cache(&bytes, &path.display().to_string())
}

/// A cursor over the cache bytes that reports where it failed.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    path: &'a str,
}

impl<'a> Reader<'a> {
    fn corrupt(&self, what: String) -> MotionError {
        MotionError::CacheCorrupt {
            path: self.path.to_string(),
            offset: self.pos,
            what,
        }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], MotionError> {
        let left = self.bytes.len() - self.pos;
        if n > left {
            return Err(self.corrupt(format!("truncated: {what} needs {n} bytes, {left} left")));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn u32(&mut self, what: &str) -> Result<u32, MotionError> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn f64(&mut self, what: &str) -> Result<f64, MotionError> {
        let b = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }
}

/// Decodes cache bytes; `path` names the source in errors.
pub fn decode_cache(bytes: &[u8], path: &str) -> Result<MotionLibrary, MotionError> {
    if !bytes.starts_with(CACHE_MAGIC) {
        return Err(MotionError::CacheCorrupt {
            path: path.to_string(),
            offset: 0,
            what: "not a motion cache (magic bytes are not `STKMOT`)".into(),
        });
    }
    let body_len = bytes
        .len()
        .saturating_sub(CHECKSUM_BYTES)
        .max(CACHE_MAGIC.len());
    let mut r = Reader {
        bytes: &bytes[..body_len],
        pos: CACHE_MAGIC.len(),
        path,
    };
    let version = r.u32("format version")?;
    if version != CACHE_VERSION {
        return Err(MotionError::CacheVersion {
            path: path.to_string(),
            found: version,
            expected: CACHE_VERSION,
        });
    }
    let count = r.u32("clip count")? as usize;
    let mut clips = Vec::new();
    for c in 0..count {
        let name_len = r.u32("clip name length")? as usize;
        let name = std::str::from_utf8(r.take(name_len, "clip name")?)
            .map_err(|_| r.corrupt(format!("clip {c}: name is not UTF-8")))?
            .to_string();
        let fps = r.f64("fps")?;
        if !(fps.is_finite() && fps > 0.0) {
            return Err(r.corrupt(format!("clip `{name}`: fps {fps}")));
        }
        let frames = r.u32("frame count")? as usize;
        let nj = r.u32("joint count")? as usize;
        if frames == 0 {
            return Err(r.corrupt(format!("clip `{name}`: zero frames")));
        }
        let per_frame = FIXED_FLOATS + 2 * nj;
        let data = frames
            .checked_mul(per_frame)
            .and_then(|n| n.checked_mul(4))
            .ok_or_else(|| {
                r.corrupt(format!(
                    "clip `{name}`: absurd size {frames} frames × {nj} joints"
                ))
            })?;
        let start = r.pos;
        let raw = r.take(data, &format!("clip `{name}` frame data"))?;
        let mut vals = raw
            .chunks_exact(4)
            .map(|b| f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])));
        let mut frame_list = Vec::with_capacity(frames);
        for i in 0..frames {
            let mut next = |k: usize| -> Vec<f64> { vals.by_ref().take(k).collect() };
            let (p, q, j, lv, av, jv) = (next(3), next(4), next(nj), next(3), next(3), next(nj));
            let all = p
                .iter()
                .chain(&q)
                .chain(&j)
                .chain(&lv)
                .chain(&av)
                .chain(&jv);
            if all.clone().any(|v| !v.is_finite()) {
                r.pos = start + i * per_frame * 4;
                return Err(r.corrupt(format!("clip `{name}` frame {i}: non-finite value")));
            }
            let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
            if (quat.norm() - 1.0).abs() > CACHE_QUAT_TOLERANCE {
                r.pos = start + i * per_frame * 4;
                return Err(r.corrupt(format!(
                    "clip `{name}` frame {i}: quaternion norm {}",
                    quat.norm()
                )));
            }
            frame_list.push(MotionFrame {
                root_pos: Vector3::new(p[0], p[1], p[2]),
                root_quat: UnitQuaternion::from_quaternion(quat),
                joints: j,
                root_lin_vel: Vector3::new(lv[0], lv[1], lv[2]),
                root_ang_vel: Vector3::new(av[0], av[1], av[2]),
                joint_vel: jv,
            });
        }
        clips.push(MotionClip {
            name,
            fps,
            frames: frame_list,
        });
    }
    if r.pos != body_len {
        return Err(r.corrupt(format!(
            "{} unexpected bytes after the last clip",
            body_len - r.pos
        )));
    }
    let stored = bytes.get(body_len..).filter(|s| s.len() == CHECKSUM_BYTES);
    let stored = stored
        .map(|s| u64::from_le_bytes([s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7]]))
        .ok_or_else(|| r.corrupt("truncated: missing checksum".into()))?;
    if stored != fnv1a(&bytes[..body_len]) {
        return Err(r.corrupt("checksum mismatch (file damaged)".into()));
    }
    Ok(MotionLibrary { clips })
}
