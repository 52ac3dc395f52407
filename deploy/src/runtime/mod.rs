//! The 50 Hz deployment runtime: a [`DeployPolicy`] on a [`Robot`].
//!
//! Each cycle `k` (period T, robot clock):
//!
//! 1. read the state; its age `now − stamp` picks the mode: older than
//!    `hold_after_periods`·T → **hold** (the last target, damped gains);
//!    older than `damp_after_periods`·T, or not finite → **damp** (kp = 0,
//!    kd ×`damping_kd_factor`), latched until restart;
//! 2. otherwise build the observation ([`Observer`]) and run the policy;
//!    a NaN/Inf observation or output → damp;
//! 3. the **soft start** blends what is sent: the standing controller
//!    (kp ×f², kd ×f) holding the joint angles of the first reading (the
//!    robot frozen where it stands) for `stand_s`, then targets and
//!    gains interpolated linearly to the policy's over `blend_s` (≥ 2 s),
//!    then the policy at the model's gains (a tracker's clip starts
//!    `settle_s` later: until then the policy holds its first frame, and
//!    the clip is anchored on the ground where the robot stands);
//! 4. the [`Envelope`] clamps the target (joint limits, rate, torque);
//! 5. send, and check the deadline: a command sent after the cycle's end
//!    `t₀ + (k+1)T` is **late** (counted and logged); the loop then waits
//!    for the next period boundary, counting the periods it skipped.
//!
//! The gate ([`Runtime::new`]) refuses a model whose metadata does not
//! match the robot (name, joint order, keyframe) or the runtime (period,
//! gains `kp = I ω²`, `kd = 2 I ζ ω`, observation layout, task kind).

mod observe;
mod robot;
mod safety;
mod sim;

pub use observe::{Observer, Task};
pub use robot::{JointCommand, OpponentPose, PoseSource, Robot, RobotError, Stamped};
pub use safety::{Clamps, Envelope, RuntimeConfig, RuntimeConfigError};
pub use sim::{Faults, SimOpponent, SimRobot, SimStats};

use crate::meta::PolicyKind;
use crate::policy::{DeployPolicy, DeployWorkspace};
use serde::Serialize;
use std::time::Instant;
use striker_sim::arena::{ArenaConfig, Gains, spawn_pose};
use striker_sim::robot::{Kinematics, RobotPose};

/// What the runtime does this cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    Stand,
    Blend,
    Policy,
    Hold,
    Damp,
}

/// Why the gate refuses a model.
#[derive(Debug, thiserror::Error)]
pub enum GateError {
    #[error("model for robot `{model}`, this robot is `{robot}`")]
    Robot { model: String, robot: String },
    #[error("joint {index}: the model's is `{model}`, the robot's `{robot}`")]
    JointOrder {
        index: usize,
        model: String,
        robot: String,
    },
    #[error("the model has {model} joints, the robot {robot}")]
    JointCount { model: usize, robot: usize },
    #[error("`{what}` of joint `{joint}`: the model's {model}, the runtime expects {want}")]
    Value {
        what: &'static str,
        joint: String,
        model: f64,
        want: f64,
    },
    #[error("control period: the model's {model} s, the runtime's {want} s")]
    Period { model: f64, want: f64 },
    #[error("observation layout: the model's `{model}`, the runtime builds `{want}`")]
    Layout { model: String, want: String },
    #[error("a {kind} model needs {need}")]
    Task {
        kind: &'static str,
        need: &'static str,
    },
    #[error("{0}")]
    Config(#[from] RuntimeConfigError),
    #[error("arena: {0}")]
    Arena(#[from] striker_sim::arena::ArenaError),
}

/// Quantiles of a set of durations, µs.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Timing {
    pub median_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

impl Timing {
    pub fn of(mut us: Vec<f64>) -> Self {
        if us.is_empty() {
            return Timing::default();
        }
        us.sort_by(f64::total_cmp);
        let q = |p: f64| us[((us.len() - 1) as f64 * p).round() as usize];
        Timing {
            median_us: q(0.5),
            p99_us: q(0.99),
            max_us: us[us.len() - 1],
        }
    }
}

/// Tracking error against the clip over the policy's cycles.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Tracking {
    pub cycles: u64,
    /// Mean |q − q_ref| over joints and cycles, rad.
    pub joint_error_rad: f64,
    /// Mean link position error relative to the root, mm.
    pub mpkpe_root_mm: f64,
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RuntimeReport {
    pub cycles: u64,
    pub cycles_by_mode: std::collections::BTreeMap<String, u64>,
    /// Commands sent after their cycle's end, and the periods skipped after them.
    pub late_cycles: u64,
    pub skipped_periods: u64,
    pub stale_readings: u64,
    pub nonfinite_readings: u64,
    pub nonfinite_observations: u64,
    pub nonfinite_actions: u64,
    pub missing_opponent: u64,
    pub clamps: Clamps,
    /// Wall time of observation, policy and envelope per cycle.
    pub compute: Timing,
    pub tracking: Option<Tracking>,
    /// The first events (mode changes, faults, late cycles), at most [`MAX_EVENTS`].
    pub events: Vec<String>,
}

/// Events kept in a report (the counters count them all).
pub const MAX_EVENTS: usize = 200;

/// The runtime around one policy.
pub struct Runtime {
    policy: DeployPolicy,
    ws: DeployWorkspace,
    config: RuntimeConfig,
    observer: Observer,
    envelope: Envelope,
    nominal: Gains,
    standing: Gains,
    damp_kd: Vec<f64>,
    default_q: Vec<f64>,
    /// What the standing controller holds: the joint angles of the first
    /// reading (the robot frozen where it stands).
    stand_q: Option<Vec<f64>>,
    kin: Kinematics,
    last: JointCommand,
    prev_action: Vec<f64>,
    /// Periods since the start (cycles run and skipped), across runs.
    periods: u64,
    latched: bool,
    mode: Option<Mode>,
    obs: Vec<f32>,
    ref_q: Vec<f32>,
    action: Vec<f32>,
    targets: Vec<f32>,
    compute_us: Vec<f64>,
    tracking: Tracking,
    report: RuntimeReport,
    /// Policy inputs kept for checks: at most `record_rows` rows.
    record_rows: usize,
    recorded_obs: Vec<f32>,
    recorded_ref: Vec<f32>,
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

impl Runtime {
    /// The gate, then a runtime ready to start: `task` says what the
    /// observation needs (a clip for a tracker, an opponent for a boxer).
    pub fn new(
        policy: DeployPolicy,
        robot: &dyn Robot,
        task: Task,
        config: RuntimeConfig,
    ) -> Result<Self, GateError> {
        config.validate()?;
        let model = robot.model();
        let m = &policy.meta;
        if m.robot != model.name {
            return Err(GateError::Robot {
                model: m.robot.clone(),
                robot: model.name.clone(),
            });
        }
        let names: Vec<&str> = model.joints().map(|j| j.name.as_str()).collect();
        if names.len() != m.joint_names.len() {
            return Err(GateError::JointCount {
                model: m.joint_names.len(),
                robot: names.len(),
            });
        }
        for (index, (a, b)) in m.joint_names.iter().zip(&names).enumerate() {
            if a != b {
                return Err(GateError::JointOrder {
                    index,
                    model: a.clone(),
                    robot: b.to_string(),
                });
            }
        }
        if !close(m.control_dt, config.control_dt) {
            return Err(GateError::Period {
                model: m.control_dt,
                want: config.control_dt,
            });
        }
        let (w, z) = (config.natural_frequency_hz, config.damping_ratio);
        let nominal = Gains::from_armature(model, w, z, 1.0);
        let standing = Gains::from_armature(model, w, z, config.standing_frequency_factor);
        let (_, default_q) = spawn_pose(model, &ArenaConfig::default())?;
        for (what, got, want) in [
            ("kp", &m.kp, &nominal.kp),
            ("kd", &m.kd, &nominal.kd),
            ("default_joint_pos", &m.default_joint_pos, &default_q),
        ] {
            for (j, (a, b)) in got.iter().zip(want.iter()).enumerate() {
                if !close(*a, *b) {
                    return Err(GateError::Value {
                        what,
                        joint: names[j].into(),
                        model: *a,
                        want: *b,
                    });
                }
            }
        }
        match (m.kind, &task) {
            (PolicyKind::Tracker, Task::Tracker { .. }) => {}
            (PolicyKind::Tracker, _) => {
                return Err(GateError::Task {
                    kind: "tracker",
                    need: "a clip to track",
                });
            }
            (_, Task::Boxer { .. }) => {}
            (k, _) => {
                return Err(GateError::Task {
                    kind: k.name(),
                    need: "an opponent pose source",
                });
            }
        }
        let observer = Observer::new(model, task, &default_q, config.control_dt);
        let show = |l: &[(String, usize)]| {
            l.iter()
                .map(|(n, k)| format!("{n}:{k}"))
                .collect::<Vec<_>>()
                .join(",")
        };
        let mine: Vec<(String, usize)> = observer
            .layout()
            .fields
            .iter()
            .map(|f| (f.name.clone(), f.len))
            .collect();
        let theirs: Vec<(String, usize)> = m
            .obs_layout
            .iter()
            .map(|f| (f.name.clone(), f.len))
            .collect();
        if mine != theirs {
            return Err(GateError::Layout {
                model: show(&theirs),
                want: show(&mine),
            });
        }
        let n = names.len();
        let mut last = JointCommand::zeros(n);
        last.q.copy_from_slice(&default_q);
        let mut policy = policy;
        policy.set_threading(striker_nn::Threading::Seq);
        Ok(Runtime {
            envelope: Envelope::new(model, config.max_target_step),
            damp_kd: nominal
                .kd
                .iter()
                .map(|k| k * config.damping_kd_factor)
                .collect(),
            kin: Kinematics::new(model),
            prev_action: vec![0.0; n],
            action: vec![0.0; n],
            targets: vec![0.0; n],
            obs: Vec::with_capacity(policy.obs_dim()),
            ref_q: Vec::with_capacity(n),
            ws: DeployWorkspace::default(),
            periods: 0,
            latched: false,
            mode: None,
            compute_us: Vec::new(),
            tracking: Tracking::default(),
            report: RuntimeReport::default(),
            record_rows: 0,
            recorded_obs: Vec::new(),
            recorded_ref: Vec::new(),
            policy,
            config,
            observer,
            nominal,
            standing,
            default_q,
            stand_q: None,
            last,
        })
    }

    fn event(&mut self, t: f64, what: String) {
        if self.report.events.len() < MAX_EVENTS {
            self.report.events.push(format!("t={t:.3}s {what}"));
        }
    }

    /// Runs `seconds` of cycles (`stop` is asked after each and ends the
    /// run early when true, e.g. on a fall). A second call goes on where
    /// the first stopped (its soft start is not repeated); the report
    /// counts since the runtime was made.
    pub fn run<'p>(
        &mut self,
        robot: &mut dyn Robot,
        mut poses: Option<&mut (dyn PoseSource + 'p)>,
        seconds: f64,
        mut stop: impl FnMut(&dyn Robot) -> bool,
    ) -> Result<RuntimeReport, RobotError> {
        let t_dt = self.config.control_dt;
        let cycles = (seconds / t_dt).round() as u64;
        let t0 = robot.now();
        let mut k = 0u64;
        while k < cycles {
            let start = t0 + k as f64 * t_dt;
            robot.wait_until(start)?;
            let t = self.periods as f64 * t_dt;
            self.cycle(robot, poses.as_deref_mut(), t)?;
            let end = t0 + (k + 1) as f64 * t_dt;
            let now = robot.now();
            k += 1;
            self.periods += 1;
            if now > end + 1e-9 {
                self.report.late_cycles += 1;
                let skip = ((now - end) / t_dt).ceil() as u64;
                self.report.skipped_periods += skip;
                let late_ms = (now - end) * 1e3;
                self.event(
                    t,
                    format!(
                        "late: sent {late_ms:.1} ms after the cycle's end, {skip} period(s) skipped"
                    ),
                );
                k += skip;
                self.periods += skip;
            }
            if stop(robot) {
                break;
            }
        }
        let mut report = self.report.clone();
        report.compute = Timing::of(self.compute_us.clone());
        if self.tracking.cycles > 0 {
            let c = self.tracking.cycles as f64;
            report.tracking = Some(Tracking {
                cycles: self.tracking.cycles,
                joint_error_rad: self.tracking.joint_error_rad / c,
                mpkpe_root_mm: self.tracking.mpkpe_root_mm / c,
            });
        }
        Ok(report)
    }

    fn set_mode(&mut self, mode: Mode, t: f64) {
        if self.mode != Some(mode) {
            self.event(t, format!("mode {mode:?}"));
            self.mode = Some(mode);
        }
        *self
            .report
            .cycles_by_mode
            .entry(format!("{mode:?}").to_lowercase())
            .or_default() += 1;
    }

    /// One cycle at runtime time `t` (s since start).
    fn cycle<'p>(
        &mut self,
        robot: &mut dyn Robot,
        poses: Option<&mut (dyn PoseSource + 'p)>,
        t: f64,
    ) -> Result<(), RobotError> {
        self.report.cycles += 1;
        let reading = robot.read()?;
        let wall = Instant::now();
        let t_dt = self.config.control_dt;
        let age = robot.now() - reading.stamp;
        let s = &reading.state;
        let finite = s.is_finite();
        if !finite {
            self.report.nonfinite_readings += 1;
        }
        let mut mode = if self.latched || !finite || age > self.config.damp_after_periods * t_dt {
            Mode::Damp
        } else if age > self.config.hold_after_periods * t_dt {
            Mode::Hold
        } else if t < self.config.stand_s {
            Mode::Stand
        } else if t < self.config.stand_s + self.config.blend_s {
            Mode::Blend
        } else {
            Mode::Policy
        };
        if finite && age > self.config.hold_after_periods * t_dt {
            self.report.stale_readings += 1;
        }
        let n = self.default_q.len();
        if self.stand_q.is_none() && finite {
            self.stand_q = Some(s.joint_pos.clone());
            self.last.q.copy_from_slice(&s.joint_pos);
        }
        if matches!(mode, Mode::Stand | Mode::Blend | Mode::Policy) {
            let opp = poses.and_then(|p| p.opponent());
            let opp_ok = !self.observer.needs_opponent()
                || opp.as_ref().is_some_and(|o| {
                    robot.now() - o.stamp <= self.config.hold_after_periods * t_dt
                });
            if !opp_ok {
                self.report.missing_opponent += 1;
                mode = Mode::Hold;
            } else {
                // The clip starts `settle_s` after the policy has full
                // control (until then it is asked to hold the first frame).
                let c = &self.config;
                let t_ref = (t - c.stand_s - c.blend_s - c.settle_s).max(0.0);
                self.observer.build(
                    s,
                    &self.prev_action,
                    t_ref,
                    opp.as_ref(),
                    &mut self.obs,
                    &mut self.ref_q,
                );
                if self.recorded_obs.len() < self.record_rows * self.obs.len() {
                    self.recorded_obs.extend_from_slice(&self.obs);
                    self.recorded_ref.extend_from_slice(&self.ref_q);
                }
                if self.obs.iter().any(|x| !x.is_finite()) {
                    self.report.nonfinite_observations += 1;
                    mode = Mode::Damp;
                } else {
                    self.policy.forward(
                        &mut self.ws,
                        &self.obs,
                        &self.ref_q,
                        &mut self.action,
                        &mut self.targets,
                    );
                    if self
                        .action
                        .iter()
                        .chain(&self.targets)
                        .any(|x| !x.is_finite())
                    {
                        self.report.nonfinite_actions += 1;
                        mode = Mode::Damp;
                    } else if mode == Mode::Policy && !self.ref_q.is_empty() {
                        self.track(s);
                    }
                }
            }
        }
        if mode == Mode::Damp && !self.latched {
            self.latched = true;
            self.event(
                t,
                "damping only (latched): a stale or non-finite reading, observation or action"
                    .into(),
            );
        }
        self.set_mode(mode, t);
        let mut cmd = JointCommand::zeros(n);
        match mode {
            Mode::Damp => {
                cmd.q
                    .copy_from_slice(if finite { &s.joint_pos } else { &self.last.q });
                cmd.kd.copy_from_slice(&self.damp_kd);
            }
            Mode::Hold => {
                cmd.q.copy_from_slice(&self.last.q);
                cmd.kp.copy_from_slice(&self.last.kp);
                cmd.kd.copy_from_slice(&self.damp_kd);
            }
            Mode::Stand | Mode::Blend | Mode::Policy => {
                let a = match mode {
                    Mode::Stand => 0.0,
                    Mode::Blend => (t - self.config.stand_s) / self.config.blend_s,
                    _ => 1.0,
                };
                let stand = self.stand_q.as_deref().unwrap_or(&self.default_q);
                for j in 0..n {
                    let pol = f64::from(self.targets[j]);
                    cmd.q[j] = (1.0 - a) * stand[j] + a * pol;
                    cmd.kp[j] = (1.0 - a) * self.standing.kp[j] + a * self.nominal.kp[j];
                    cmd.kd[j] = (1.0 - a) * self.standing.kd[j] + a * self.nominal.kd[j];
                }
                self.envelope.apply(
                    &mut cmd.q,
                    &self.last.q,
                    &s.joint_pos,
                    &s.joint_vel,
                    &cmd.kp,
                    &cmd.kd,
                );
                // The next observation's `prev_action` is the policy's own
                // action, as the training task fed it (not the blended or
                // clamped target: measured, that choice fell more often).
                for (p, a) in self.prev_action.iter_mut().zip(&self.action) {
                    *p = f64::from(*a);
                }
            }
        }
        self.report.clamps = self.envelope.clamps.clone();
        self.compute_us.push(wall.elapsed().as_secs_f64() * 1e6);
        robot.send(&cmd)?;
        self.last = cmd;
        Ok(())
    }

    /// Adds this reading's tracking error against the reference at its time.
    fn track(&mut self, s: &striker_sim::physics::RobotState) {
        let n = self.ref_q.len() as f64;
        let err: f64 = s
            .joint_pos
            .iter()
            .zip(&self.ref_q)
            .map(|(q, r)| (q - f64::from(*r)).abs())
            .sum::<f64>()
            / n;
        let pose = |root_pos, root_quat, joints: Vec<f64>| RobotPose {
            root_pos,
            root_quat,
            joints,
        };
        let mine = self
            .kin
            .forward(&pose(s.root_pos, s.root_quat, s.joint_pos.clone()));
        let reference: Vec<f64> = self.ref_q.iter().map(|&q| f64::from(q)).collect();
        let theirs = self.kin.forward(&pose(s.root_pos, s.root_quat, reference));
        let mm: f64 = mine
            .iter()
            .zip(&theirs)
            .map(|(a, b)| (a.translation.vector - b.translation.vector).norm())
            .sum::<f64>()
            / mine.len() as f64
            * 1e3;
        self.tracking.cycles += 1;
        self.tracking.joint_error_rad += err;
        self.tracking.mpkpe_root_mm += mm;
    }

    /// Seconds before the task proper begins: the soft start, and for a
    /// tracker the settle on its clip's first frame.
    pub fn start_seconds(&self) -> f64 {
        let c = &self.config;
        let settle = if self.observer.clip_task() {
            c.settle_s
        } else {
            0.0
        };
        c.stand_s + c.blend_s + settle
    }

    /// Keeps the policy inputs of the next `rows` policy evaluations
    /// (observation and `ref_joint_pos` rows), e.g. to check an engine
    /// against ours on what the robot really fed it.
    pub fn record_inputs(&mut self, rows: usize) {
        self.record_rows = rows;
    }
    /// The inputs kept: observation rows and `ref_joint_pos` rows (empty
    /// when the graph takes none).
    pub fn recorded(&self) -> (&[f32], &[f32]) {
        (&self.recorded_obs, &self.recorded_ref)
    }
}
