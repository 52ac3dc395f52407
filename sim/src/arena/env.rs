//! The arena: N robots in one physics world, stepped at the control rate.

use super::bout::{BoutEnd, BoutRules, Hit};
use super::config::{ArenaConfig, EngineKind};
use super::randomize::Randomizer;
use crate::metrics::{BoutMetrics, MetricsAccumulator, StepSample};
use crate::physics::{ContactForce, PhysicsEngine, RapierEngine, RobotState, WorldVariation};
use crate::robot::RobotModel;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// How a robot's actuators are driven.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Controller {
    /// PD at the nominal gains toward the targets passed to [`Arena::step`].
    Policy,
    /// The high-stiffness standing gains toward the targets passed to
    /// [`Arena::step`] (scripted motions).
    Stiff,
    /// The high-stiffness standing controller holding the spawn keyframe.
    Standing,
    /// Zero torque.
    Limp,
    /// PD toward the targets passed to [`Arena::step`] with the per-joint
    /// gains last given to [`Arena::set_command_gains`] (a deployment
    /// runtime's command: its own stiffness each cycle).
    Command,
}

/// What one control step produced.
#[derive(Clone, Debug, Default)]
pub struct StepInfo {
    /// Hits that started this step (still reported after the bout's end,
    /// as contacts, but no longer counted in the metrics).
    pub hits: Vec<Hit>,
    /// Set on the step the bout ended (and on every step after).
    pub end: Option<BoutEnd>,
}

/// Errors from stepping the arena.
#[derive(Debug, thiserror::Error)]
pub enum ArenaError {
    #[error("robot {robot}: action has {got} values, the model has {want} joints")]
    ActionLength {
        robot: usize,
        got: usize,
        want: usize,
    },
    #[error("robot {robot}: action value for joint {joint} (`{name}`) is {value}, not finite")]
    ActionNonFinite {
        robot: usize,
        joint: usize,
        name: String,
        value: f64,
    },
    #[error(
        "robot {robot}: physics state became non-finite at t = {time:.3} s (likely an unstable gain or dt)"
    )]
    StateNonFinite { robot: usize, time: f64 },
    #[error("expected actions for {want} robots, got {got}")]
    RobotCount { want: usize, got: usize },
    #[error("{0}")]
    Config(#[from] super::config::ConfigError),
    #[error("physics engine: {0}")]
    Engine(String),
    #[error("robot model has no keyframe `{0}`")]
    MissingKeyframe(String),
    #[error("robot model has no link `{0}` (named in the arena config)")]
    MissingLink(String),
}

/// PD gains for each joint.
#[derive(Clone, Debug)]
pub struct Gains {
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
}

impl Gains {
    /// `kp = I·ω²`, `kd = 2·I·ζ·ω` with `ω = 2π·f·factor`.
    pub fn from_armature(model: &RobotModel, natural_hz: f64, zeta: f64, factor: f64) -> Self {
        let w = 2.0 * std::f64::consts::PI * natural_hz * factor;
        Gains {
            kp: model.joints().map(|j| j.armature * w * w).collect(),
            kd: model
                .joints()
                .map(|j| 2.0 * j.armature * zeta * w)
                .collect(),
        }
    }
}

/// The boxing (or, with one robot, tracking) arena.
pub struct Arena {
    config: ArenaConfig,
    model: RobotModel,
    engine: Box<dyn PhysicsEngine>,
    rng: ChaCha8Rng,
    nominal: Gains,
    standing: Gains,
    command: Vec<Gains>,
    zero: Vec<f64>,
    default_q: Vec<f64>,
    spawn_z: f64,
    controllers: Vec<Controller>,
    states: Vec<RobotState>,
    links: Vec<Vec<Isometry3<f64>>>,
    torque: Vec<Vec<f64>>,
    contacts: Vec<ContactForce>,
    randomizer: Randomizer,
    rules: BoutRules,
    metrics: Vec<MetricsAccumulator>,
    end: Option<BoutEnd>,
    time: f64,
    steps: u64,
    invalid_actions: u64,
    targets: Vec<f64>,
    timings: StepTimings,
}

/// Where control-step time went since construction (wall clock).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct StepTimings {
    /// Inside the engine's physics steps, s.
    pub physics_s: f64,
    /// Reading states, poses, torques and contacts back from the engine, s.
    pub readback_s: f64,
    /// Bout rules and metrics, s.
    pub rules_s: f64,
}

impl Arena {
    /// Builds an arena with the engine `config.engine` names.
    pub fn new(model: &RobotModel, config: ArenaConfig, seed: u64) -> Result<Self, ArenaError> {
        let (spawn_z, default_q) = spawn_pose(model, &config)?;
        let states = spawn_states(&config, spawn_z, &default_q);
        let variation = WorldVariation {
            ground_friction: config.ground_friction,
            com_offsets: vec![],
        };
        let engine = new_engine(model, &config, &states, &variation)?;
        Self::with_engine(model, config, seed, engine)
    }

    /// Builds an arena around any engine holding `config.robots` robots.
    pub fn with_engine(
        model: &RobotModel,
        config: ArenaConfig,
        seed: u64,
        engine: Box<dyn PhysicsEngine>,
    ) -> Result<Self, ArenaError> {
        let (spawn_z, default_q) = spawn_pose(model, &config)?;
        let rules = BoutRules::new(model, &config.bout)?;
        let mut engine = engine;
        engine.set_contact_filter(&rules.contact_filter());
        let randomizer = Randomizer::new(model, &config)?;
        let n = model.num_joints();
        let p = &config.pd;
        let mut arena = Arena {
            nominal: Gains::from_armature(model, p.natural_frequency_hz, p.damping_ratio, 1.0),
            standing: Gains::from_armature(
                model,
                p.natural_frequency_hz,
                p.damping_ratio,
                p.standing_frequency_factor,
            ),
            command: vec![
                Gains {
                    kp: vec![0.0; n],
                    kd: vec![0.0; n],
                };
                config.robots
            ],
            zero: vec![0.0; n],
            controllers: vec![Controller::Standing; config.robots],
            states: Vec::new(),
            links: vec![Vec::new(); config.robots],
            torque: vec![vec![0.0; n]; config.robots],
            contacts: Vec::new(),
            metrics: Vec::new(),
            end: None,
            time: 0.0,
            steps: 0,
            invalid_actions: 0,
            targets: vec![0.0; n],
            timings: StepTimings::default(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            model: model.clone(),
            engine,
            default_q,
            spawn_z,
            randomizer,
            rules,
            config,
        };
        arena.reset();
        Ok(arena)
    }

    /// Starts a new bout from the spawn pose (facing each other at
    /// `start_distance`), sampling domain randomisation if enabled.
    pub fn reset(&mut self) {
        let states = spawn_states(&self.config, self.spawn_z, &self.default_q);
        self.reset_to(&states);
    }

    /// Starts a new episode from explicit states (reference state initialisation).
    pub fn reset_to(&mut self, states: &[RobotState]) {
        let variation = self
            .randomizer
            .sample(&mut self.rng, self.config.ground_friction);
        self.engine.reset(states, &variation);
        self.states = states.to_vec();
        self.refresh();
        for t in &mut self.torque {
            t.fill(0.0);
        }
        self.contacts.clear();
        self.restart_bout();
    }

    /// Clears the bout clock, rules and metrics.
    fn restart_bout(&mut self) {
        self.rules.reset(self.config.robots);
        self.metrics = (0..self.config.robots)
            .map(|_| MetricsAccumulator::new(self.rules.num_fists()))
            .collect();
        self.end = None;
        self.time = 0.0;
        self.steps = 0;
    }

    fn refresh(&mut self) {
        for r in 0..self.config.robots {
            self.engine.state(r, &mut self.states[r]);
            self.engine.link_poses(r, &mut self.links[r]);
        }
    }

    /// Sets how a robot is driven from the next step on.
    pub fn set_controller(&mut self, robot: usize, c: Controller) {
        self.controllers[robot] = c;
    }

    /// The gains of robot `robot`'s `Command` controller from the next step on.
    ///
    /// # Panics
    /// If `kp` or `kd` does not have one value per joint.
    pub fn set_command_gains(&mut self, robot: usize, kp: &[f64], kd: &[f64]) {
        let g = &mut self.command[robot];
        g.kp.copy_from_slice(kp);
        g.kd.copy_from_slice(kd);
    }

    /// One control step: `targets[r]` are robot r's joint-position targets
    /// (rad, model order; ignored unless its controller is `Policy`,
    /// `Stiff` or `Command`).
    pub fn step(&mut self, targets: &[&[f64]]) -> Result<StepInfo, ArenaError> {
        let n = self.model.num_joints();
        if targets.len() != self.config.robots {
            self.invalid_actions += 1;
            return Err(ArenaError::RobotCount {
                want: self.config.robots,
                got: targets.len(),
            });
        }
        for (r, t) in targets.iter().enumerate() {
            if !matches!(
                self.controllers[r],
                Controller::Policy | Controller::Stiff | Controller::Command
            ) {
                continue;
            }
            if t.len() != n {
                self.invalid_actions += 1;
                return Err(ArenaError::ActionLength {
                    robot: r,
                    got: t.len(),
                    want: n,
                });
            }
            if let Some(j) = t.iter().position(|v| !v.is_finite()) {
                self.invalid_actions += 1;
                let name = self
                    .model
                    .joints()
                    .nth(j)
                    .map(|j| j.name.clone())
                    .unwrap_or_default();
                return Err(ArenaError::ActionNonFinite {
                    robot: r,
                    joint: j,
                    name,
                    value: t[j],
                });
            }
        }
        for r in 0..self.config.robots {
            let bias = self.randomizer.joint_bias(r);
            let (base, gains): (&[f64], Option<&Gains>) = match self.controllers[r] {
                Controller::Policy => (targets[r], Some(&self.nominal)),
                Controller::Stiff => (targets[r], Some(&self.standing)),
                Controller::Standing => (&self.default_q, Some(&self.standing)),
                Controller::Limp => (&self.default_q, None),
                Controller::Command => (targets[r], Some(&self.command[r])),
            };
            for (k, t) in self.targets.iter_mut().enumerate() {
                *t = base[k] + bias.map_or(0.0, |b| b[k]);
            }
            match gains {
                Some(g) => self.engine.set_pd(r, &self.targets, &g.kp, &g.kd),
                None => self.engine.set_pd(r, &self.targets, &self.zero, &self.zero),
            }
        }
        for t in &mut self.torque {
            t.fill(0.0);
        }
        self.contacts.clear();
        let dt = self.engine.dt();
        for _ in 0..self.config.decimation {
            for r in 0..self.config.robots {
                if let Some(dv) = self.randomizer.push_due(r, self.time, &mut self.rng) {
                    self.engine.push(r, dv);
                }
            }
            let t0 = std::time::Instant::now();
            self.engine.step();
            let t1 = std::time::Instant::now();
            self.timings.physics_s += (t1 - t0).as_secs_f64();
            self.time += dt;
            for r in 0..self.config.robots {
                for (acc, t) in self.torque[r].iter_mut().zip(self.engine.torques(r)) {
                    *acc += t / self.config.decimation as f64;
                }
            }
            for c in self.engine.contacts() {
                match self.contacts.iter_mut().find(|m| m.a == c.a && m.b == c.b) {
                    Some(m) => m.force = m.force.max(c.force),
                    None => self.contacts.push(*c),
                }
            }
            self.timings.readback_s += t1.elapsed().as_secs_f64();
        }
        self.steps += 1;
        let t0 = std::time::Instant::now();
        self.refresh();
        let t1 = std::time::Instant::now();
        self.timings.readback_s += (t1 - t0).as_secs_f64();
        for r in 0..self.config.robots {
            if !self.states[r].is_finite() {
                return Err(ArenaError::StateNonFinite {
                    robot: r,
                    time: self.time,
                });
            }
        }
        let control_dt = dt * self.config.decimation as f64;
        let frame = self.rules.update(&self.links, &self.contacts, control_dt);
        // Metrics are frozen once the bout is decided: the deciding step is
        // the last one they count.
        if self.end.is_none() {
            for r in 0..self.config.robots {
                let opp = (self.config.robots == 2).then(|| &self.links[1 - r][0]);
                let sample = StepSample {
                    root: &self.links[r][0],
                    opponent_root: opp,
                    torque: &self.torque[r],
                    fists: &frame.fists[r],
                };
                self.metrics[r].push(&sample, &self.config.bout);
            }
            self.end = self
                .rules
                .judge(&frame, self.time, self.config.bout.max_seconds);
        }
        self.timings.rules_s += t1.elapsed().as_secs_f64();
        Ok(StepInfo {
            hits: frame.hits,
            end: self.end.clone(),
        })
    }

    /// Holds every robot with the standing controller for `seconds`
    /// (initialisation), then restores the controllers; bout clock and
    /// metrics restart afterwards.
    pub fn settle(&mut self, seconds: f64) -> Result<(), ArenaError> {
        let saved = std::mem::replace(
            &mut self.controllers,
            vec![Controller::Standing; self.config.robots],
        );
        let steps = (seconds / self.control_dt()).round() as usize;
        let none: Vec<&[f64]> = vec![&[]; self.config.robots];
        for _ in 0..steps {
            self.step(&none)?;
        }
        self.controllers = saved;
        self.restart_bout();
        Ok(())
    }

    pub fn model(&self) -> &RobotModel {
        &self.model
    }
    pub fn config(&self) -> &ArenaConfig {
        &self.config
    }
    pub fn num_robots(&self) -> usize {
        self.config.robots
    }
    /// Control period, s.
    pub fn control_dt(&self) -> f64 {
        self.config.physics_dt * self.config.decimation as f64
    }
    /// Bout time, s.
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Control steps since reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    pub fn state(&self, robot: usize) -> &RobotState {
        &self.states[robot]
    }
    /// World pose of every link of a robot.
    pub fn link_poses(&self, robot: usize) -> &[Isometry3<f64>] {
        &self.links[robot]
    }
    /// Joint torques averaged over the last control step, N·m.
    pub fn torques(&self, robot: usize) -> &[f64] {
        &self.torque[robot]
    }
    /// Contacts of the last control step (largest force over its physics
    /// steps), among those the bout rules read
    /// ([`BoutRules::contact_filter`]: fists against the opponent's targets,
    /// non-foot links against the ground).
    pub fn contacts(&self) -> &[ContactForce] {
        &self.contacts
    }
    /// The spawn keyframe's joint angles (the action offset for policies).
    pub fn default_joint_pos(&self) -> &[f64] {
        &self.default_q
    }
    /// How the bout ended, if it did.
    pub fn end(&self) -> Option<&BoutEnd> {
        self.end.as_ref()
    }
    /// Bout metrics of a robot so far; once the bout has ended, those up to
    /// and including the deciding step (further steps change nothing).
    pub fn metrics(&self, robot: usize) -> BoutMetrics {
        self.metrics[robot].summary()
    }
    /// Cumulative wall time per part of the control step.
    pub fn timings(&self) -> &StepTimings {
        &self.timings
    }
    /// Actions rejected as malformed since construction.
    pub fn invalid_actions(&self) -> u64 {
        self.invalid_actions
    }
    /// Appends robot `robot`'s proprioception and, with an opponent, the goal
    /// observation (layout in [`crate::obs`]).
    pub fn observe(&self, robot: usize, prev_action: &[f64], out: &mut Vec<f32>) {
        crate::obs::write_proprio(&self.states[robot], &self.default_q, prev_action, out);
        if self.config.robots == 2 {
            crate::obs::write_goal(&self.rules, &self.links[robot], &self.links[1 - robot], out);
        }
    }

    /// The bout rules (link indices of fists, targets, feet).
    pub fn rules(&self) -> &BoutRules {
        &self.rules
    }
}

/// Validates the config and looks up its spawn keyframe: root height and joint angles.
/// The physics engine `config.engine` names, holding one robot per state.
pub fn new_engine(
    model: &RobotModel,
    config: &ArenaConfig,
    states: &[RobotState],
    variation: &WorldVariation,
) -> Result<Box<dyn PhysicsEngine>, ArenaError> {
    Ok(match config.engine {
        EngineKind::Rapier => Box::new(RapierEngine::new(
            model,
            config.rapier.clone(),
            config.physics_dt,
            states,
            variation,
        )),
        #[cfg(feature = "mujoco")]
        EngineKind::Mujoco => Box::new(
            crate::physics::MujocoEngine::new(
                model,
                &config.mujoco,
                config.physics_dt,
                states,
                variation,
            )
            .map_err(|e| ArenaError::Engine(e.to_string()))?,
        ),
        #[cfg(not(feature = "mujoco"))]
        EngineKind::Mujoco => {
            return Err(ArenaError::Engine(
                "the mujoco engine is not in this build: rebuild with `--features mujoco` \
                 after `scripts/install-mujoco` (see README)"
                    .into(),
            ));
        }
    })
}

/// Validates the config and returns the spawn keyframe's root height and joints.
pub fn spawn_pose(model: &RobotModel, config: &ArenaConfig) -> Result<(f64, Vec<f64>), ArenaError> {
    config.validate()?;
    model
        .keyframe(&config.spawn_keyframe)
        .ok_or_else(|| ArenaError::MissingKeyframe(config.spawn_keyframe.clone()))
}

/// Spawn states: one robot at the origin facing +x, or two facing each other
/// along x at `start_distance` (robot 0 at −d/2 facing +x, robot 1 at +d/2
/// facing −x).
pub fn spawn_states(config: &ArenaConfig, z: f64, q: &[f64]) -> Vec<RobotState> {
    if config.robots == 1 {
        return vec![RobotState::at_rest(
            Vector3::new(0.0, 0.0, z),
            UnitQuaternion::identity(),
            q.to_vec(),
        )];
    }
    let h = config.start_distance / 2.0;
    vec![
        RobotState::at_rest(
            Vector3::new(-h, 0.0, z),
            UnitQuaternion::identity(),
            q.to_vec(),
        ),
        RobotState::at_rest(
            Vector3::new(h, 0.0, z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
            q.to_vec(),
        ),
    ]
}
