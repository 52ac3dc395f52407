//! Small jobs behind the `striker sim` commands, returning serialisable
//! reports: a standing check and the single-thread arena benchmark.

use serde::Serialize;
use std::time::Instant;
use striker_sim::arena::{Arena, ArenaConfig, ArenaError, Controller, StepTimings};
use striker_sim::robot::RobotModel;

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
    Record(#[from] striker_sim::record::RecordError),
    #[error("motion library has no clip `{0}`")]
    MissingClip(String),
    #[error("robot model has no joint `{0}`")]
    MissingJoint(String),
}

/// Result of a scripted demo bout.
#[derive(Clone, Debug, Serialize)]
pub struct DemoReport {
    pub seconds: f64,
    pub control_steps: u64,
    /// How the bout ended (`None` if it was still running at `seconds`).
    pub end: Option<striker_sim::arena::BoutEnd>,
    /// Result per robot: "win", "loss", "draw", or "running".
    pub results: Vec<String>,
    pub metrics: Vec<striker_sim::metrics::BoutMetrics>,
    pub hits: Vec<striker_sim::arena::Hit>,
}

/// Clip sequences of the demo: robot 0 orthodox, robot 1 the mirrored
/// (southpaw) versions of its own order. The stepping clips are left out:
/// lifting a foot needs a balance policy, which the scripted demo lacks.
pub const DEMO_SEQUENCES: [[&str; 6]; 2] = [
    ["guard", "jab", "cross", "hook", "uppercut", "slip"],
    ["guard", "slip", "cross", "jab", "uppercut", "hook"],
];

/// Root distance of the demo's robots, m: within punching reach.
pub const DEMO_DISTANCE: f64 = 0.7;

/// Ankle stabiliser of the scripted demo: the kinematic clips carry no
/// balance, so each ankle's pitch (roll) target is offset by this gain times
/// the base's pitch (roll) tilt, rad/rad (found by a sweep: 0 falls within
/// 2 s in guard, 2 holds it).
pub const DEMO_ANKLE_GAIN: f64 = 2.0;

/// Base pitch and roll from the projected gravity (base frame), rad.
fn tilt(state: &striker_sim::physics::RobotState) -> (f64, f64) {
    let g = striker_sim::metrics::projected_gravity(&state.root_quat);
    (g.x.atan2(-g.z), (-g.y).atan2(-g.z))
}

/// A scripted bout: two robots replay the built-in boxing clips as stiff PD
/// targets (robot 0 orthodox, robot 1 southpaw), with full bout rules and
/// metrics, optionally recorded to MCAP.
pub fn demo(
    model: &RobotModel,
    config: ArenaConfig,
    library: &striker_sim::motion::MotionLibrary,
    seconds: f64,
    seed: u64,
    mut recorder: Option<striker_sim::record::Recorder>,
) -> Result<DemoReport, JobError> {
    let mut arena = Arena::new(
        model,
        ArenaConfig {
            robots: 2,
            start_distance: DEMO_DISTANCE,
            ..config
        },
        seed,
    )?;
    let clip = |name: &str| {
        library
            .get(name)
            .ok_or_else(|| JobError::MissingClip(name.to_string()))
    };
    let seqs: Vec<Vec<&striker_sim::motion::MotionClip>> = vec![
        DEMO_SEQUENCES[0]
            .iter()
            .map(|n| clip(n))
            .collect::<Result<_, _>>()?,
        DEMO_SEQUENCES[1]
            .iter()
            .map(|n| clip(&striker_sim::motion::mirror_name(n)))
            .collect::<Result<_, _>>()?,
    ];
    // Start both robots in their first clip's stance at their spawn spots.
    let mut states: Vec<striker_sim::physics::RobotState> =
        (0..2).map(|r| arena.state(r).clone()).collect();
    for (r, s) in states.iter_mut().enumerate() {
        let f = &seqs[r][0].frames[0];
        s.root_pos.z = f.root_pos.z;
        s.joint_pos.clone_from(&f.joints);
    }
    arena.reset_to(&states);
    for r in 0..2 {
        arena.set_controller(r, Controller::Stiff);
    }
    let joint = |n: &str| {
        model
            .joint_index(n)
            .ok_or_else(|| JobError::MissingJoint(n.to_string()))
    };
    let ankles = [
        (
            joint("left_ankle_pitch_joint")?,
            joint("left_ankle_roll_joint")?,
        ),
        (
            joint("right_ankle_pitch_joint")?,
            joint("right_ankle_roll_joint")?,
        ),
    ];
    let mut cursor = [(0usize, 0.0f64); 2];
    let mut hits = Vec::new();
    let steps = (seconds / arena.control_dt()).round() as u64;
    let mut end = None;
    for _ in 0..steps {
        let mut targets = [Vec::new(), Vec::new()];
        for r in 0..2 {
            let (i, t) = &mut cursor[r];
            let c = seqs[r][*i % seqs[r].len()];
            targets[r] = c.sample(*t).joints;
            let (pitch, roll) = tilt(arena.state(r));
            for &(p, q) in &ankles {
                targets[r][p] += DEMO_ANKLE_GAIN * pitch;
                targets[r][q] += DEMO_ANKLE_GAIN * roll;
            }
            *t += arena.control_dt();
            if *t > c.duration() {
                *i += 1;
                *t = 0.0;
            }
        }
        let info = arena.step(&[&targets[0], &targets[1]])?;
        if let Some(rec) = recorder.as_mut() {
            let time = arena.time();
            rec.write_frame(time, &[arena.link_poses(0), arena.link_poses(1)])?;
            let contacts = arena.contacts().len();
            let metrics: Vec<_> = (0..2).map(|r| arena.metrics(r)).collect();
            rec.write_metrics(
                time,
                &serde_json::json!({ "contacts": contacts, "robots": metrics }),
            )?;
            for h in &info.hits {
                let fist = &model.links[h.fist_link].name;
                rec.write_event(
                    time,
                    &format!(
                        "hit: robot {} {fist} → robot {} ({:.0} N)",
                        h.attacker,
                        1 - h.attacker,
                        h.force
                    ),
                )?;
            }
            if let Some(e) = &info.end {
                rec.write_event(
                    time,
                    &format!(
                        "bout end: {:?}, winner {:?}, down {:?}",
                        e.reason, e.winner, e.fallen
                    ),
                )?;
            }
        }
        hits.extend(info.hits);
        if info.end.is_some() {
            end = info.end;
            break;
        }
    }
    if let Some(rec) = recorder {
        rec.finish()?;
    }
    let results = (0..2)
        .map(|r| match &end {
            Some(e) => format!("{:?}", e.result(r)).to_lowercase(),
            None => "running".into(),
        })
        .collect();
    Ok(DemoReport {
        seconds,
        control_steps: arena.steps(),
        end,
        results,
        metrics: (0..2).map(|r| arena.metrics(r)).collect(),
        hits,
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
