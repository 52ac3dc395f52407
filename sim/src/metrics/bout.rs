//! Online accumulation of one robot's bout metrics.

use super::{AttemptTracker, base_stability, engaged, l2_diff};
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

/// A robot's metrics for one bout (see the module docs for definitions).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BoutMetrics {
    /// Control steps observed.
    pub steps: u64,
    /// Hits landed (rising edges of fist → target contact above the force threshold).
    pub hits: u32,
    /// Offensive attempts (both fists).
    pub attempts: u32,
    /// Attempts that landed.
    pub landed: u32,
    /// `η_hit = landed / attempts` (0 with no attempts).
    pub landing_rate: f64,
    /// `ER`, fraction of steps engaged.
    pub engagement_rate: f64,
    /// `BOS = E[exp(−‖g_base − g_world‖²)]`.
    pub base_stability: f64,
    /// `TS_τ = E[‖τ_t − τ_{t−1}‖]`, N·m.
    pub torque_smoothness: f64,
    /// Largest hit force, N.
    pub max_hit_force: f64,
}

/// Accumulates [`BoutMetrics`] step by step.
#[derive(Clone, Debug, Default)]
pub struct MetricsAccumulator {
    steps: u64,
    engaged_steps: u64,
    bos_sum: f64,
    ts_sum: f64,
    ts_count: u64,
    prev_torque: Option<Vec<f64>>,
    hits: u32,
    max_hit_force: f64,
    /// One tracker per fist.
    pub fists: Vec<AttemptTracker>,
}

/// One control step as seen by one robot.
pub struct StepSample<'a> {
    pub root: &'a Isometry3<f64>,
    /// Opponent root, if there is an opponent.
    pub opponent_root: Option<&'a Isometry3<f64>>,
    /// Joint torques averaged over the control step.
    pub torque: &'a [f64],
    /// Per fist: closing speed (m/s), distance to the opponent torso (m), hit force this step if a hit started (N).
    pub fists: &'a [(f64, f64, Option<f64>)],
}

impl MetricsAccumulator {
    pub fn new(num_fists: usize) -> Self {
        MetricsAccumulator {
            fists: vec![AttemptTracker::default(); num_fists],
            ..Default::default()
        }
    }

    /// Adds one step.
    pub fn push(&mut self, s: &StepSample, cfg: &crate::arena::BoutConfig) {
        self.steps += 1;
        self.bos_sum += base_stability(&s.root.rotation);
        if let Some(opp) = s.opponent_root {
            if engaged(s.root, opp, cfg.engage_distance, cfg.engage_facing_cos) {
                self.engaged_steps += 1;
            }
        }
        if let Some(prev) = &self.prev_torque {
            self.ts_sum += l2_diff(s.torque, prev);
            self.ts_count += 1;
        }
        match &mut self.prev_torque {
            Some(p) => p.copy_from_slice(s.torque),
            None => self.prev_torque = Some(s.torque.to_vec()),
        }
        for (tracker, &(speed, dist, hit)) in self.fists.iter_mut().zip(s.fists) {
            if let Some(f) = hit {
                self.hits += 1;
                self.max_hit_force = self.max_hit_force.max(f);
            }
            tracker.update(
                speed,
                dist,
                hit.is_some(),
                cfg.attempt_speed,
                cfg.attempt_range,
            );
        }
    }

    /// The metrics so far.
    pub fn summary(&self) -> BoutMetrics {
        let n = self.steps.max(1) as f64;
        let attempts = self.fists.iter().map(|f| f.attempts).sum::<u32>();
        let landed = self.fists.iter().map(|f| f.landed).sum::<u32>();
        BoutMetrics {
            steps: self.steps,
            hits: self.hits,
            attempts,
            landed,
            landing_rate: if attempts == 0 {
                0.0
            } else {
                landed as f64 / attempts as f64
            },
            engagement_rate: self.engaged_steps as f64 / n,
            base_stability: if self.steps == 0 {
                0.0
            } else {
                self.bos_sum / n
            },
            torque_smoothness: if self.ts_count == 0 {
                0.0
            } else {
                self.ts_sum / self.ts_count as f64
            },
            max_hit_force: self.max_hit_force,
        }
    }
}
