//! Small jobs behind the `striker sim` commands, returning serialisable
//! reports: a standing check and the single-thread arena benchmark.

use crate::arena::{Arena, ArenaConfig, ArenaError, Controller, StepTimings};
use crate::robot::RobotModel;
use serde::Serialize;
use std::time::Instant;

/// Pelvis heights once per simulated second under the standing controller.
#[derive(Clone, Debug, Serialize)]
pub struct StandReport {
    pub robots: usize,
    pub seconds: f64,
    /// `heights[r][s]`: robot r's pelvis height at the end of second s+1, m.
    pub pelvis_heights: Vec<Vec<f64>>,
    /// Every robot stayed above 0.6 m at every sample and no bout ended.
    pub upright: bool,
    /// FNV-1a digest of the bits of every robot's final state: equal across
    /// runs and processes for the same binary, seed and config.
    pub state_digest: String,
}

/// FNV-1a over the bit patterns of robot states.
pub fn state_digest<'a>(
    states: impl IntoIterator<Item = &'a crate::physics::RobotState>,
) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for s in states {
        let values = s
            .root_pos
            .iter()
            .chain(s.root_quat.coords.iter())
            .chain(s.root_lin_vel.iter())
            .chain(s.root_ang_vel.iter());
        for v in values.chain(&s.joint_pos).chain(&s.joint_vel) {
            for b in v.to_bits().to_le_bytes() {
                h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    format!("{h:016x}")
}

/// Holds every robot with the standing controller for `seconds`.
pub fn stand(
    model: &RobotModel,
    config: ArenaConfig,
    seconds: f64,
    seed: u64,
) -> Result<StandReport, ArenaError> {
    let robots = config.robots;
    let mut arena = Arena::new(model, config, seed)?;
    let per_second = (1.0 / arena.control_dt()).round() as usize;
    let none: Vec<&[f64]> = vec![&[]; robots];
    let mut heights = vec![Vec::new(); robots];
    let mut ended = false;
    for _ in 0..seconds.round() as usize {
        for _ in 0..per_second {
            ended |= arena
                .step(&none)?
                .end
                .is_some_and(|e| e.reason != crate::arena::EndReason::Timeout);
        }
        for (r, h) in heights.iter_mut().enumerate() {
            h.push(arena.state(r).root_pos.z);
        }
    }
    let upright = !ended && heights.iter().flatten().all(|z| *z > 0.6);
    let state_digest = state_digest((0..robots).map(|r| arena.state(r)));
    Ok(StandReport {
        robots,
        seconds,
        pelvis_heights: heights,
        upright,
        state_digest,
    })
}

/// Single-thread arena throughput.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    pub robots: usize,
    pub seconds: f64,
    pub physics_dt: f64,
    pub control_dt: f64,
    pub physics_steps: u64,
    pub control_steps: u64,
    pub wall_s: f64,
    pub physics_steps_per_s: f64,
    pub control_steps_per_s: f64,
    /// Pelvis height of each robot at the end, m.
    pub pelvis_heights: Vec<f64>,
    /// Wall time split, s: physics, engine read-back, rules + metrics, observations.
    pub profile: BenchProfile,
}

#[derive(Clone, Debug, Serialize)]
pub struct BenchProfile {
    #[serde(flatten)]
    pub step: StepTimings,
    pub observations_s: f64,
}

/// Steps the arena for `seconds` of simulated time with the standing
/// controller, computing every robot's observation each control step (as a
/// policy would), contacts, rules and metrics included. Bouts that end are
/// restarted.
pub fn bench(
    model: &RobotModel,
    config: ArenaConfig,
    seconds: f64,
    seed: u64,
) -> Result<BenchReport, ArenaError> {
    let robots = config.robots;
    let mut arena = Arena::new(model, config, seed)?;
    for r in 0..robots {
        arena.set_controller(r, Controller::Standing);
    }
    let steps = (seconds / arena.control_dt()).round() as u64;
    let none: Vec<&[f64]> = vec![&[]; robots];
    let prev = vec![0.0; model.num_joints()];
    let mut obs = Vec::with_capacity(256);
    let mut obs_s = 0.0;
    let start = Instant::now();
    for _ in 0..steps {
        if arena.step(&none)?.end.is_some() {
            arena.reset();
        }
        let t = Instant::now();
        for r in 0..robots {
            obs.clear();
            arena.observe(r, &prev, &mut obs);
        }
        obs_s += t.elapsed().as_secs_f64();
        std::hint::black_box(&obs);
    }
    let wall_s = start.elapsed().as_secs_f64();
    let decimation = arena.config().decimation as u64;
    Ok(BenchReport {
        robots,
        seconds,
        physics_dt: arena.config().physics_dt,
        control_dt: arena.control_dt(),
        physics_steps: steps * decimation,
        control_steps: steps,
        wall_s,
        physics_steps_per_s: (steps * decimation) as f64 / wall_s,
        control_steps_per_s: steps as f64 / wall_s,
        pelvis_heights: (0..robots).map(|r| arena.state(r).root_pos.z).collect(),
        profile: BenchProfile {
            step: arena.timings().clone(),
            observations_s: obs_s,
        },
    })
}
