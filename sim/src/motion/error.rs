//! The motion library's error type. Every variant names the file (or clip)
//! and, for CSV input, the 1-based line and column plus the offending value.

/// Errors from importing, caching, slicing or mirroring motion clips.
#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    /// A file or directory could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// The file holds no frames.
    #[error("{file}: empty motion file (no frames)")]
    Empty { file: String },
    /// A CSV row has the wrong number of columns.
    #[error("{file}:{line}: expected {expected} columns, found {found}")]
    ColumnCount {
        file: String,
        line: usize,
        expected: usize,
        found: usize,
    },
    /// A CSV cell is not a number.
    #[error("{file}:{line}:{column}: `{value}` is not a number")]
    NotANumber {
        file: String,
        line: usize,
        column: usize,
        value: String,
    },
    /// A CSV cell is NaN or infinite.
    #[error("{file}:{line}:{column}: `{value}` is not finite")]
    NonFinite {
        file: String,
        line: usize,
        column: usize,
        value: String,
    },
    /// The root quaternion (columns 4–7) is not unit length.
    #[error("{file}:{line}:{column}: root quaternion has norm {norm} (|norm - 1| > {tolerance})")]
    NonUnitQuaternion {
        file: String,
        line: usize,
        column: usize,
        norm: f64,
        tolerance: f64,
    },
    /// A joint angle lies outside the model's range by more than the
    /// import tolerance.
    #[error(
        "{file}:{line}:{column}: joint `{joint}` = {value} rad is outside its range [{lower}, {upper}] by more than {tolerance} rad"
    )]
    JointLimit {
        file: String,
        line: usize,
        column: usize,
        joint: String,
        value: f64,
        lower: f64,
        upper: f64,
        tolerance: f64,
    },
    /// The robot model does not have the joint count the format needs.
    #[error("{file}: the format carries {expected} joints but robot `{robot}` has {found}")]
    ModelMismatch {
        file: String,
        robot: String,
        expected: usize,
        found: usize,
    },
    /// Chained clips whose joint angles jump at a seam.
    #[error(
        "cannot chain `{next}` after `{prev}`: joint {joint} jumps {jump:.3} rad at the seam (limit {limit} rad)"
    )]
    Seam {
        prev: String,
        next: String,
        joint: usize,
        jump: f64,
        limit: f64,
    },
    /// A slice request outside the clip or with `start >= end`.
    #[error("clip `{clip}`: cannot slice [{start}, {end}] s from a clip of {duration} s")]
    BadSlice {
        clip: String,
        start: f64,
        end: f64,
        duration: f64,
    },
    /// The cache file is from another format version.
    #[error("{path}: motion cache format version {found}, this build reads version {expected}")]
    CacheVersion {
        path: String,
        found: u32,
        expected: u32,
    },
    /// The cache file is truncated, corrupt, or not a cache at all.
    #[error("{path}: corrupt motion cache at byte {offset}: {what}")]
    CacheCorrupt {
        path: String,
        offset: usize,
        what: String,
    },
    /// The model has no consistent left-right pairing for mirroring.
    #[error("robot `{robot}`: cannot mirror: {message}")]
    NotMirrorable { robot: String, message: String },
    /// A built-in clip cannot be generated for this model (missing links
    /// or joints, or an unreachable foot target).
    #[error("built-in clip `{clip}`: {message}")]
    Builtin { clip: String, message: String },
    /// A path that is neither a `.csv`, a directory of them, nor a cache.
    #[error("{path}: not a motion file ({what})")]
    UnknownFormat { path: String, what: String },
}

impl MotionError {
    /// Wraps an I/O error with the path it concerns.
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        MotionError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}
