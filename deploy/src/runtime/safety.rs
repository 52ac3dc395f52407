//! The runtime's safety settings and the command envelope.
//!
//! Every cycle's command passes [`Envelope::apply`] before it is sent:
//!
//! 1. torque: the PD torque at this cycle's reading, `kp (q* − q) − kd q̇`,
//!    within ± the joint's torque limit, i.e. `q* ∈ q + [(−τ_max + kd q̇),
//!    (τ_max + kd q̇)] / kp`;
//! 2. joint limits: `q* ∈ [lo, hi]`, the model's range;
//! 3. rate: `|q* − q*_prev| ≤ max_target_step` per cycle.
//!
//! Each clamp is counted per kind. Limits 2 and 3 always hold (the last
//! target is inside the range, so the rate clamp keeps it there): a
//! target never leaves the range and never jumps. The torque bound is
//! met unless a limit after it moves the target away (a joint pushed past
//! its range, a bound farther than one step), where the motor driver's own
//! torque clamp covers the rest.

use serde::{Deserialize, Serialize};
use striker_sim::robot::RobotModel;

/// Runtime settings; every field documents its default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RuntimeConfig {
    /// Control period, s. Default 0.02 (50 Hz); the gate refuses a model
    /// trained at another.
    pub control_dt: f64,
    /// PD natural frequency ω/2π, Hz, and damping ratio ζ of the gains the
    /// runtime expects a model to carry (`kp = I ω²`, `kd = 2 I ζ ω`).
    /// Defaults 10 and 2 (the paper's).
    pub natural_frequency_hz: f64,
    pub damping_ratio: f64,
    /// The standing controller's frequency factor (kp ×f², kd ×f).
    /// Default 3 (the arena's standing controller).
    pub standing_frequency_factor: f64,
    /// Soft start: the standing controller alone, s. Default 1.
    pub stand_s: f64,
    /// Then the interpolation to the policy (targets and gains), s.
    /// Default 2; at least 2 is required.
    pub blend_s: f64,
    /// A tracker: the policy, in full control, holds its clip's first
    /// frame this long before the clip's clock starts, s. Default 1.
    pub settle_s: f64,
    /// A reading older than this many periods: hold the last target and
    /// damp. Default 2.
    pub hold_after_periods: f64,
    /// Older than this many: damping only (latched). Default 5.
    pub damp_after_periods: f64,
    /// Damping-only and hold gains: kd × this factor (the standing
    /// controller's kd at the default). Default 3.
    pub damping_kd_factor: f64,
    /// The most a joint target may move in one cycle, rad. Default 0.3
    /// (15 rad/s at 50 Hz).
    pub max_target_step: f64,
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        RuntimeConfig {
            control_dt: 0.02,
            natural_frequency_hz: 10.0,
            damping_ratio: 2.0,
            standing_frequency_factor: 3.0,
            stand_s: 1.0,
            blend_s: 2.0,
            settle_s: 1.0,
            hold_after_periods: 2.0,
            damp_after_periods: 5.0,
            damping_kd_factor: 3.0,
            max_target_step: 0.3,
        }
    }
}

/// Why a runtime configuration is refused.
#[derive(Debug, thiserror::Error)]
#[error("runtime config: {0}")]
pub struct RuntimeConfigError(pub String);

impl RuntimeConfig {
    pub fn validate(&self) -> Result<(), RuntimeConfigError> {
        let bad = |s: String| Err(RuntimeConfigError(s));
        for (k, v) in [
            ("control_dt", self.control_dt),
            ("natural_frequency_hz", self.natural_frequency_hz),
            ("damping_ratio", self.damping_ratio),
            ("standing_frequency_factor", self.standing_frequency_factor),
            ("hold_after_periods", self.hold_after_periods),
            ("damping_kd_factor", self.damping_kd_factor),
            ("max_target_step", self.max_target_step),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return bad(format!("{k} = {v}: must be positive"));
            }
        }
        for (k, v) in [("stand_s", self.stand_s), ("settle_s", self.settle_s)] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(format!("{k} = {v}"));
            }
        }
        if !(self.blend_s >= 2.0 && self.blend_s.is_finite()) {
            return bad(format!("blend_s = {}: at least 2 s", self.blend_s));
        }
        if !(self.damp_after_periods > self.hold_after_periods
            && self.damp_after_periods.is_finite())
        {
            return bad(format!(
                "damp_after_periods = {} must exceed hold_after_periods = {}",
                self.damp_after_periods, self.hold_after_periods
            ));
        }
        Ok(())
    }
}

/// Clamps counted by [`Envelope::apply`].
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Clamps {
    pub joint_limit: u64,
    pub rate: u64,
    pub torque: u64,
}

/// The command envelope of one robot.
#[derive(Clone, Debug)]
pub struct Envelope {
    lo: Vec<f64>,
    hi: Vec<f64>,
    tau_max: Vec<f64>,
    max_step: f64,
    pub clamps: Clamps,
}

impl Envelope {
    pub fn new(model: &RobotModel, max_step: f64) -> Self {
        Envelope {
            lo: model.joints().map(|j| j.range[0]).collect(),
            hi: model.joints().map(|j| j.range[1]).collect(),
            tau_max: model.joints().map(|j| j.torque_limit).collect(),
            max_step,
            clamps: Clamps::default(),
        }
    }

    /// Clamps `target` in place (module docs), given the last sent target,
    /// the reading `q`, `dq` and the gains about to be sent.
    pub fn apply(
        &mut self,
        target: &mut [f64],
        prev: &[f64],
        q: &[f64],
        dq: &[f64],
        kp: &[f64],
        kd: &[f64],
    ) {
        for j in 0..target.len() {
            let mut t = target[j];
            if kp[j] > 0.0 {
                let lo = q[j] + (-self.tau_max[j] + kd[j] * dq[j]) / kp[j];
                let hi = q[j] + (self.tau_max[j] + kd[j] * dq[j]) / kp[j];
                if t < lo || t > hi {
                    t = t.clamp(lo, hi);
                    self.clamps.torque += 1;
                }
            }
            if t < self.lo[j] || t > self.hi[j] {
                t = t.clamp(self.lo[j], self.hi[j]);
                self.clamps.joint_limit += 1;
            }
            let (a, b) = (prev[j] - self.max_step, prev[j] + self.max_step);
            if t < a || t > b {
                t = t.clamp(a, b);
                self.clamps.rate += 1;
            }
            target[j] = t;
        }
    }
}
