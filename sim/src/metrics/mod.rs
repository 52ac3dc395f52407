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
//! - engagement rate `ER`: fraction of steps with horizontal root distance
//!   in `bout.engage_distance` (`[0.5, 1.2]` m) and facing cosine above
//!   `bout.engage_facing_cos` (0.9): [`heading`] · unit horizontal direction
//!   to the opponent's root. The heading is the base x axis projected onto
//!   the ground plane, with a tie-break for a vertical x axis that depends
//!   only on the robot's own orientation (see [`heading`]);
//! - base orientation stability `BOS = E[exp(−‖g_base − g_world‖²)]` with
//!   `g_base` the unit gravity direction in the base frame and
//!   `g_world = (0, 0, −1)`;
//! - torque smoothness `TS_τ = E[‖τ_t − τ_{t−1}‖]` over consecutive control
//!   steps, `τ_t` the joint torques the engine applied, averaged over the
//!   step's physics steps ([`crate::physics::PhysicsEngine::torques`]:
//!   MuJoCo's `actuator_force`; on rapier the impulse / dt of the solver's
//!   implicit-PD motor row, from the step's start angle and end velocity,
//!   see the rapier engine's docs);
//! - hits (for `η_hit` and the hit count): a fist–target contact whose
//!   force, the **normal** force summed over the contact points between the
//!   fist link and the opponent's target link (N, the largest over the
//!   control step's physics steps), exceeds `bout.hit_force` (10 N); the
//!   same definition on both engines ([`crate::physics::ContactForce`]);
//! - tracking: `MPKPE`, mean per-link position error to a reference, mm.
//!
//! The bout metrics are frozen when the bout ends: the step on which the
//! result is decided (knockdown, fall, time limit) is the last one counted;
//! stepping the arena further changes no accumulated metric.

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

/// Below this length the base x axis projected on the ground is taken as
/// degenerate (the x axis within 0.1 mrad of vertical) and [`heading`]
/// uses the tie-break. Well above the f32 rounding of rapier's poses (~1e-7).
pub const HEADING_MIN_PROJECTION: f64 = 1e-4;

/// Horizontal heading of a base, unit, world frame: the base x axis
/// projected onto the ground plane and normalised.
///
/// Tie-break, when that projection is shorter than
/// [`HEADING_MIN_PROJECTION`] (x axis near vertical: the robot lies on its
/// front or back): the base y axis projected onto the ground and turned by
/// −90° about z, i.e. `(y_y, −y_x, 0)` normalised. The y axis is then
/// horizontal (it is orthogonal to x), and for an upright base this is the
/// x axis itself, so the rule is one function of the robot's own
/// orientation: it depends on no world direction, and rotating the whole
/// scene about z rotates every heading alike (both robots are treated the
/// same). Earlier code fell back to the world +x axis, which is robot 0's
/// spawn direction.
pub fn heading(base: &UnitQuaternion<f64>) -> Vector3<f64> {
    let x = base * Vector3::x();
    let h = Vector3::new(x.x, x.y, 0.0);
    if h.norm() >= HEADING_MIN_PROJECTION {
        return h.normalize();
    }
    let y = base * Vector3::y();
    // |y_xy|² = 1 − y_z² ≥ 1 − |x_xy|² here (x ⟂ y, both unit): never degenerate.
    Vector3::new(y.y, -y.x, 0.0).normalize()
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
