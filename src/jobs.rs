//! Small jobs behind the `striker sim` commands, returning serialisable
//! reports: a standing check, the single-thread arena benchmark, the demo
//! bout and clip playback.

use serde::Serialize;
use std::time::Instant;
use striker_sim::arena::{Arena, ArenaConfig, ArenaError, StepTimings};
use striker_sim::robot::RobotModel;
use striker_tasks::bout::{clip_opponent, play_bout};
use striker_tasks::boxing::{BoxingConfig, BoxingEnv, BoxingError, Corner};
use striker_tasks::{ScriptError, SeatController};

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
    states: impl IntoIterator<Item = &'a striker_sim::physics::RobotState>,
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

/// The arena scene as MJCF (what the MuJoCo engine compiles), robots at
/// their spawn states (keyframe `spawn`) with the standing controller's
/// gains, so that the file alone reproduces `sim stand` / `sim bench`.
pub fn arena_mjcf(model: &RobotModel, config: &ArenaConfig) -> Result<String, ArenaError> {
    let (z, q) = striker_sim::arena::spawn_pose(model, config)?;
    let states = striker_sim::arena::spawn_states(config, z, &q);
    let p = &config.pd;
    let g = striker_sim::arena::Gains::from_armature(
        model,
        p.natural_frequency_hz,
        p.damping_ratio,
        p.standing_frequency_factor,
    );
    let scene = striker_sim::physics::arena_mjcf(
        model,
        &config.mujoco,
        config.physics_dt,
        config.ground_friction,
        &states,
        &g.kp,
        &g.kd,
    );
    Ok(scene.xml)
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
                .is_some_and(|e| e.reason != striker_sim::arena::EndReason::Timeout);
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
    /// "rapier" or "mujoco".
    pub engine: String,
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
    // Robots start under the standing controller.
    let mut arena = Arena::new(model, config, seed)?;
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
        engine: arena.config().engine.to_string(),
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

/// Errors of the demo and playback jobs.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    #[error(transparent)]
    Arena(#[from] ArenaError),
    #[error(transparent)]
    Boxing(#[from] BoxingError),
    #[error(transparent)]
    Record(#[from] striker_sim::record::RecordError),
    #[error(transparent)]
    Script(#[from] ScriptError),
}

/// One corner of a bout: how it is driven and what drives it.
pub struct CornerSpec {
    pub corner: Corner,
    pub controller: Box<dyn SeatController>,
    pub name: String,
}

/// Result of a demo bout.
#[derive(Clone, Debug, Serialize)]
pub struct DemoReport {
    pub seconds: f64,
    pub control_steps: u64,
    /// What drove each corner.
    pub corners: [String; 2],
    /// How the bout ended (the clock, at `seconds`, if nothing else).
    pub end: striker_sim::arena::BoutEnd,
    /// Result per robot: "win", "loss" or "draw".
    pub results: Vec<String>,
    pub metrics: [striker_sim::metrics::BoutMetrics; 2],
    pub hits: Vec<striker_sim::arena::Hit>,
}

/// Clip sequences of the scripted boxer: robot 0 orthodox, robot 1 the
/// mirrored (southpaw) versions of its own order. The stepping clips are
/// left out: lifting a foot needs a balance policy, which the script lacks.
pub const DEMO_SEQUENCES: [[&str; 6]; 2] = [
    ["guard", "jab", "cross", "hook", "uppercut", "slip"],
    ["guard", "slip", "cross", "jab", "uppercut", "hook"],
];

/// Root distance of the demo's robots, m: within punching reach.
pub const DEMO_DISTANCE: f64 = 0.7;

/// The scripted boxer in corner `seat` (its [`DEMO_SEQUENCES`] entry; blue
/// plays the mirrored clips).
pub fn scripted_boxer(
    model: &RobotModel,
    boxing: &BoxingConfig,
    library: &striker_sim::motion::MotionLibrary,
    seat: usize,
) -> Result<CornerSpec, JobError> {
    let names: Vec<String> = DEMO_SEQUENCES[seat]
        .iter()
        .map(|n| match seat {
            0 => n.to_string(),
            _ => format!("{n}{}", striker_sim::motion::MIRROR_SUFFIX),
        })
        .collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let (corner, replayer) = clip_opponent(model, boxing, library, &names)?;
    Ok(CornerSpec {
        corner,
        name: replayer.describe(),
        controller: Box::new(replayer),
    })
}

/// A demo bout of `seconds` between two corners, facing each other at
/// [`DEMO_DISTANCE`], with the full bout rules and metrics, optionally
/// recorded to MCAP.
pub fn demo(
    model: &RobotModel,
    mut boxing: BoxingConfig,
    corners: [CornerSpec; 2],
    seconds: f64,
    seed: u64,
    mut recorder: Option<striker_sim::record::Recorder>,
) -> Result<DemoReport, JobError> {
    boxing.spawn_distance = [DEMO_DISTANCE; 2];
    boxing.spawn_heading_deg = 0.0;
    boxing.arena.bout.max_seconds = seconds;
    boxing.arena.randomization.enabled = false;
    let [mut red, mut blue] = corners;
    let mut env = BoxingEnv::new(
        model,
        boxing,
        [red.corner.clone(), blue.corner.clone()],
        seed,
    )?;
    let bout = play_bout(
        &mut env,
        [red.controller.as_mut(), blue.controller.as_mut()],
        recorder.as_mut(),
    )?;
    if let Some(rec) = recorder {
        rec.finish()?;
    }
    Ok(DemoReport {
        seconds,
        control_steps: env.arena().steps(),
        corners: [red.name, blue.name],
        results: (0..2)
            .map(|r| format!("{:?}", bout.end.result(r)).to_lowercase())
            .collect(),
        end: bout.end,
        metrics: bout.metrics,
        hits: bout.hits,
    })
}

/// Kinematic playback of a clip into a recording (FK per frame).
pub fn play(
    model: &RobotModel,
    clip: &striker_sim::motion::MotionClip,
    mut recorder: striker_sim::record::Recorder,
) -> Result<usize, JobError> {
    let kin = striker_sim::robot::Kinematics::new(model);
    let mut links = Vec::new();
    for i in 0..clip.frames.len() {
        kin.forward_into(&clip.pose(i), &mut links);
        let t = i as f64 / clip.fps;
        recorder.write_frame(t, &[&links])?;
        let f = &clip.frames[i];
        recorder.write_metrics(t, &serde_json::json!({ "frame": i, "root_height": f.root_pos.z, "root_speed": f.root_lin_vel.norm() }))?;
    }
    recorder.finish()?;
    Ok(clip.frames.len())
}
