//! Import of LAFAN-style G1 CSV motion files.
//!
//! Format: no header, one frame per line at [`LAFAN_FPS`] Hz, 36 columns:
//! root position `x y z` (m, world, z up), root orientation quaternion
//! `x y z w`, then the 29 joint angles (rad) in model order. Blank lines
//! are skipped; line and column numbers in errors are 1-based.
//!
//! Every value is checked: numbers only, finite, unit quaternion within
//! [`QUAT_NORM_TOLERANCE`], joints within the model's range widened by
//! [`JOINT_LIMIT_TOLERANCE`]. Nothing is clamped: bad data is an error.

use super::clip::{CONTROL_FPS, MotionClip};
use super::error::MotionError;
use crate::robot::{RobotModel, RobotPose};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::path::Path;

/// Frame rate of LAFAN-style CSV files, Hz.
pub const LAFAN_FPS: f64 = 30.0;

/// Joint columns of the format (the G1 29-DoF order).
pub const LAFAN_JOINTS: usize = 29;

/// Columns before the joints: root position (3) and quaternion (4).
const ROOT_COLUMNS: usize = 7;

/// Accepted `| ‖q‖ − 1 |` for the root quaternion. The CSVs print six
/// decimals, so a rounded unit quaternion is off by at most ~2e-6; 1e-3
/// rejects genuinely wrong data (e.g. a `w x y z` column swap of a
/// non-unit vector, or a zeroed row) while accepting any printed precision.
pub const QUAT_NORM_TOLERANCE: f64 = 1e-3;

/// How far, rad, a joint may lie outside the model's range and still be
/// accepted (the value is kept as is, not clamped). Retargeting solvers
/// enforce limits softly and print rounded values, so a small excursion is
/// normal; 0.05 rad (≈ 3°) still flags any file written for another joint
/// order or robot. Measured (test `real_lafan_files_stay_within_joint_limits`):
/// both LAFAN1 G1 files in `shared/motions` are strictly within the G1
/// ranges, so they load with any tolerance ≥ 0.
pub const JOINT_LIMIT_TOLERANCE: f64 = 0.05;

/// Parses a CSV text into a raw clip at [`LAFAN_FPS`]; `file` names the
/// source in errors and becomes the clip name (its file stem).
pub fn parse_lafan_csv(
    text: &str,
    file: &str,
    model: &RobotModel,
) -> Result<MotionClip, MotionError> {
    let joints: Vec<_> = model.joints().collect();
    let expected = ROOT_COLUMNS + joints.len();
    if joints.len() != LAFAN_JOINTS {
        return Err(MotionError::ModelMismatch {
            file: file.to_string(),
            robot: model.name.clone(),
            expected: LAFAN_JOINTS,
            found: joints.len(),
        });
    }
    let mut poses = Vec::new();
    let mut values = Vec::with_capacity(expected);
    for (index, raw) in text.lines().enumerate() {
        let line = index + 1;
        let raw = raw.trim();
        if raw.is_empty() {
            continue;
        }
        values.clear();
        for (c, cell) in raw.split(',').enumerate() {
            let column = c + 1;
            let cell = cell.trim();
            if column > expected {
                break;
            }
            let v: f64 = cell.parse().map_err(|_| MotionError::NotANumber {
                file: file.to_string(),
                line,
                column,
                value: cell.to_string(),
            })?;
            if !v.is_finite() {
                return Err(MotionError::NonFinite {
                    file: file.to_string(),
                    line,
                    column,
                    value: cell.to_string(),
                });
            }
            values.push(v);
        }
        let found = raw.split(',').count();
        if found != expected {
            return Err(MotionError::ColumnCount {
                file: file.to_string(),
                line,
                expected,
                found,
            });
        }
        let q = Quaternion::new(values[6], values[3], values[4], values[5]);
        let norm = q.norm();
        if (norm - 1.0).abs() > QUAT_NORM_TOLERANCE {
            return Err(MotionError::NonUnitQuaternion {
                file: file.to_string(),
                line,
                column: 4,
                norm,
                tolerance: QUAT_NORM_TOLERANCE,
            });
        }
        for (j, joint) in joints.iter().enumerate() {
            let v = values[ROOT_COLUMNS + j];
            let [lower, upper] = joint.range;
            if v < lower - JOINT_LIMIT_TOLERANCE || v > upper + JOINT_LIMIT_TOLERANCE {
                return Err(MotionError::JointLimit {
                    file: file.to_string(),
                    line,
                    column: ROOT_COLUMNS + j + 1,
                    joint: joint.name.clone(),
                    value: v,
                    lower,
                    upper,
                    tolerance: JOINT_LIMIT_TOLERANCE,
                });
            }
        }
        poses.push(RobotPose {
            root_pos: Vector3::new(values[0], values[1], values[2]),
            root_quat: UnitQuaternion::from_quaternion(q),
            joints: values[ROOT_COLUMNS..].to_vec(),
        });
    }
    if poses.is_empty() {
        return Err(MotionError::Empty {
            file: file.to_string(),
        });
    }
    Ok(MotionClip::from_poses(clip_name(file), LAFAN_FPS, poses))
}

/// Reads a CSV file and returns it resampled to the control rate
/// ([`CONTROL_FPS`], 50 Hz).
pub fn load_lafan_csv(path: &Path, model: &RobotModel) -> Result<MotionClip, MotionError> {
    let text = std::fs::read_to_string(path).map_err(|e| MotionError::io(path, e))?;
    let raw = parse_lafan_csv(&text, &path.display().to_string(), model)?;
    Ok(raw.resample(CONTROL_FPS))
}

/// The clip name for a source path: its file stem.
fn clip_name(file: &str) -> String {
    Path::new(file)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| file.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::g1;

    fn row(q: [f64; 4], joint0: &str) -> String {
        let mut cells = vec!["0".to_string(), "0".into(), "0.79".into()];
        cells.extend(q.iter().map(|v| v.to_string()));
        cells.push(joint0.to_string());
        cells.extend(std::iter::repeat_n("0".to_string(), 28));
        cells.join(",")
    }

    #[test]
    fn good_rows_parse_and_keep_the_stem_as_name() {
        let text = format!(
            "{}\n\n{}\n",
            row([0., 0., 0., 1.], "0.1"),
            row([0., 0., 0., 1.], "0.2")
        );
        let clip = parse_lafan_csv(&text, "dir/two.csv", &g1()).expect("parses");
        assert_eq!((clip.name.as_str(), clip.frames.len()), ("two", 2));
        assert!((clip.frames[0].joint_vel[0] - 3.0).abs() < 1e-9);
    }

    #[test]
    fn each_bad_cell_is_named_by_line_and_column() {
        let m = g1();
        let bad = |text: String| parse_lafan_csv(&text, "x.csv", &m).unwrap_err().to_string();
        let ok = row([0., 0., 0., 1.], "0");
        assert!(
            bad(format!("{ok}\n{}", row([0., 0., 0., 1.], "abc"))).starts_with("x.csv:2:8: `abc`")
        );
        assert!(bad(row([0., 0., 0., 1.], "NaN")).starts_with("x.csv:1:8: `NaN` is not finite"));
        assert!(bad(row([0., 0., 0., 1.], "inf")).contains("not finite"));
        assert!(
            bad(row([0., 0., 0., 1.1], "0")).starts_with("x.csv:1:4: root quaternion has norm")
        );
        assert!(bad(row([0., 0., 0., 1.], "-2.6")).contains("left_hip_pitch_joint"));
        assert!(bad(format!("{ok},0")).contains("expected 36 columns, found 37"));
        assert!(bad("1,2,3".into()).contains("x.csv:1: expected 36 columns, found 3"));
        assert!(bad("\n \n".into()).contains("empty motion file"));
    }
}
