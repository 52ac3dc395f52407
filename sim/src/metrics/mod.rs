//! Bout and tracking metrics, as RoboStriker defines them.
//!
//! Per robot, over the control steps of a bout:
//! - outcome: win / loss / draw ([`crate::arena::BoutOutcome`]);
//! - offensive landing rate `η_hit = landed attempts / attempts`, where an
//!   *offensive attempt* (left open by the paper) is defined here as a fist
//!   whose closing speed toward the opponent's torso rises above
//!   `bout.attempt_speed` (1 m/s) while within `bout.attempt_range` (0.8 m)
//!   of it; the attempt lasts until the closing speed falls below half that
//!   threshold, and it *lands* if that fist registers a hit meanwhile;
//! - engagement rate `ER`: fraction of steps with root distance in
//!   `[0.5, 1.2]` m and facing cosine > 0.9 (heading · direction to the
//!   opponent, both horizontal);
//! - base orientation stability `BOS = E[exp(−‖g_base − g_world‖²)]` with
//!   `g_base` the unit gravity direction in the base frame and
//!   `g_world = (0, 0, −1)`;
//! - torque smoothness `TS_τ = E[‖τ_t − τ_{t−1}‖]` over consecutive control
//!   steps, `τ_t` the joint torques averaged over the step's physics steps;
//! - tracking: `MPKPE`, mean per-link position error to a reference, mm.

mod attempts;
mod bout;

pub use attempts::AttemptTracker;
pub use bout::{BoutMetrics, MetricsAccumulator, StepSample};

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

/// Unit gravity direction expressed in the base frame.
pub fn projected_gravity(base: &UnitQuaternion<f64>) -> Vector3<f64> {
    base.inverse_transform_vector(&Vector3::new(0.0, 0.0, -1.0))
}

/// One term of BOS: `exp(−‖g_base − g_world‖²)`.
pub fn base_stability(base: &UnitQuaternion<f64>) -> f64 {
    (-(projected_gravity(base) - Vector3::new(0.0, 0.0, -1.0)).norm_squared()).exp()
}

/// Horizontal heading (the base x axis projected on the ground), unit.
pub fn heading(base: &UnitQuaternion<f64>) -> Vector3<f64> {
    let x = base * Vector3::x();
    let h = Vector3::new(x.x, x.y, 0.0);
    if h.norm() > 1e-9 {
        h.normalize()
    } else {
        Vector3::x()
    }
}

/// Horizontal root distance and facing cosine of `ego` toward `opp`.
pub fn distance_and_facing(ego: &Isometry3<f64>, opp: &Isometry3<f64>) -> (f64, f64) {
    let mut d = opp.translation.vector - ego.translation.vector;
    d.z = 0.0;
    let dist = d.norm();
    let cos = if dist > 1e-9 {
        heading(&ego.rotation).dot(&(d / dist))
    } else {
        1.0
    };
    (dist, cos)
}

/// Whether `ego` is engaged with `opp` under the given thresholds.
pub fn engaged(ego: &Isometry3<f64>, opp: &Isometry3<f64>, range: [f64; 2], min_cos: f64) -> bool {
    let (d, c) = distance_and_facing(ego, opp);
    d >= range[0] && d <= range[1] && c > min_cos
}

/// Mean of `‖τ_t − τ_{t−1}‖` over a torque trace (rows are control steps).
/// Returns 0 for fewer than two rows.
pub fn torque_smoothness(trace: &[Vec<f64>]) -> f64 {
    if trace.len() < 2 {
        return 0.0;
    }
    let sum: f64 = trace.windows(2).map(|w| l2_diff(&w[1], &w[0])).sum();
    sum / (trace.len() - 1) as f64
}

/// Euclidean distance between two equal-length vectors.
pub fn l2_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Mean per-keypoint position error between two sets of points, in mm.
pub fn mpkpe(sim: &[Vector3<f64>], reference: &[Vector3<f64>]) -> f64 {
    assert_eq!(sim.len(), reference.len(), "keypoint counts differ");
    if sim.is_empty() {
        return 0.0;
    }
    1000.0
        * sim
            .iter()
            .zip(reference)
            .map(|(a, b)| (a - b).norm())
            .sum::<f64>()
        / sim.len() as f64
}
