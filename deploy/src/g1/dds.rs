//! The G1 over DDS (RustDDS): [`G1Robot`] is the runtime's [`Robot`] on
//! `rt/lowstate` / `rt/lowcmd`, [`MocapSource`] a [`PoseSource`] on a
//! motion-capture topic (`striker/mocap/NAME`), and [`run_fake_g1`] the
//! robot's side of both (the simulated G1 in real time), for tests.
//!
//! Readings are stamped with the local monotonic clock when the runtime
//! takes them, and only if their `tick` moved on: a state stream that
//! stops leaves the last reading's stamp behind, and the watchdog sees it
//! age. A message whose CRC fails is dropped and counted.

use super::msg::*;
use crate::runtime::{JointCommand, OpponentPose, PoseSource, Robot, RobotError, Stamped};
use nalgebra::{Isometry3, Translation3, Vector3};
use rustdds::{
    CDRDeserializerAdapter, CDRSerializerAdapter, DomainParticipant, QosPolicies, QosPolicyBuilder,
    TopicKind, no_key, policy,
};
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};
use striker_sim::arena::{Arena, ArenaConfig, Controller};
use striker_sim::physics::RobotState;
use striker_sim::robot::{RobotModel, quat_wxyz, wxyz};

/// A motion-capture sample of one robot: its root and its links (model
/// order), world frame; quaternions w, x, y, z.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MocapPose {
    pub tick: u32,
    pub root_pos: [f64; 3],
    pub root_quat: [f64; 4],
    pub root_lin_vel: [f64; 3],
    /// Each link: position, then quaternion (7 values).
    pub links: Vec<[f64; 7]>,
}

pub const MOCAP_TYPE: &str = "striker::MocapPose";

/// The motion-capture topic of `name` (`ego`, `opponent`).
pub fn mocap_topic(name: &str) -> String {
    format!("striker/mocap/{name}")
}

fn err(e: impl std::fmt::Display) -> RobotError {
    RobotError::Backend(format!("dds: {e}"))
}

/// Best effort, the latest sample only: a late state is worth nothing.
fn qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(policy::Reliability::BestEffort)
        .history(policy::History::KeepLast { depth: 1 })
        .build()
}

type Writer<T> = no_key::DataWriter<T, CDRSerializerAdapter<T>>;
type Reader<T> = no_key::DataReader<T, CDRDeserializerAdapter<T>>;

fn writer<T: Serialize>(
    dp: &DomainParticipant,
    topic: &str,
    ty: &str,
) -> Result<Writer<T>, RobotError> {
    let t = dp
        .create_topic(topic.into(), ty.into(), &qos(), TopicKind::NoKey)
        .map_err(err)?;
    dp.create_publisher(&qos())
        .map_err(err)?
        .create_datawriter_no_key::<T, CDRSerializerAdapter<T>>(&t, None)
        .map_err(err)
}

fn reader<T: for<'de> Deserialize<'de> + 'static>(
    dp: &DomainParticipant,
    topic: &str,
    ty: &str,
) -> Result<Reader<T>, RobotError> {
    let t = dp
        .create_topic(topic.into(), ty.into(), &qos(), TopicKind::NoKey)
        .map_err(err)?;
    dp.create_subscriber(&qos())
        .map_err(err)?
        .create_datareader_no_key::<T, CDRDeserializerAdapter<T>>(&t, None)
        .map_err(err)
}

/// The newest sample waiting, if any.
fn latest<T: for<'de> Deserialize<'de> + 'static + Clone>(r: &mut Reader<T>) -> Option<T> {
    let mut last = None;
    while let Ok(Some(s)) = r.take_next_sample() {
        last = Some(s.value().clone());
    }
    last
}

/// Counts of what a [`G1Robot`] received and sent.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct G1Stats {
    /// States taken with a good CRC (the reader keeps only the latest
    /// sample, so about one a cycle).
    pub states: u64,
    pub bad_crc: u64,
    pub commands: u64,
}

/// The G1 through Unitree's low-level topics (module docs).
pub struct G1Robot {
    model: RobotModel,
    _dp: DomainParticipant,
    lowcmd: Writer<LowCmd>,
    lowstate: Reader<LowState>,
    ego: Option<Reader<MocapPose>>,
    t0: Instant,
    last: Option<(LowState, f64)>,
    ego_pose: MocapPose,
    pub stats: G1Stats,
}

impl G1Robot {
    /// Joins DDS `domain`; with `ego_mocap`, the root's position and
    /// linear velocity come from `striker/mocap/ego` (they are not in
    /// `LowState_`), else they read zero.
    pub fn new(model: &RobotModel, domain: u16, ego_mocap: bool) -> Result<Self, RobotError> {
        let dp = DomainParticipant::new(domain).map_err(err)?;
        Ok(G1Robot {
            model: model.clone(),
            lowcmd: writer(&dp, LOWCMD_TOPIC, LOWCMD_TYPE)?,
            lowstate: reader(&dp, LOWSTATE_TOPIC, LOWSTATE_TYPE)?,
            ego: if ego_mocap {
                Some(reader(&dp, &mocap_topic("ego"), MOCAP_TYPE)?)
            } else {
                None
            },
            _dp: dp,
            t0: Instant::now(),
            last: None,
            ego_pose: MocapPose::default(),
            stats: G1Stats::default(),
        })
    }

    /// When this robot's clock (`now`) reads 0.
    pub fn clock_origin(&self) -> Instant {
        self.t0
    }

    /// Waits up to `timeout` for the first state reading.
    pub fn wait_for_state(&mut self, timeout: Duration) -> Result<(), RobotError> {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if self.read().is_ok() {
                return Ok(());
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Err(err(format!("no `{LOWSTATE_TOPIC}` within {timeout:?}")))
    }
}

impl Robot for G1Robot {
    fn model(&self) -> &RobotModel {
        &self.model
    }
    fn now(&self) -> f64 {
        self.t0.elapsed().as_secs_f64()
    }
    fn read(&mut self) -> Result<Stamped, RobotError> {
        let now = self.now();
        while let Ok(Some(s)) = self.lowstate.take_next_sample() {
            let msg = s.value();
            if msg.compute_crc() != msg.crc {
                self.stats.bad_crc += 1;
                continue;
            }
            self.stats.states += 1;
            if self.last.as_ref().is_none_or(|(l, _)| msg.tick != l.tick) {
                self.last = Some((msg.clone(), now));
            }
        }
        if let Some(r) = &mut self.ego
            && let Some(p) = latest(r)
        {
            self.ego_pose = p;
        }
        let (msg, stamp) = self
            .last
            .as_ref()
            .ok_or_else(|| err(format!("no `{LOWSTATE_TOPIC}` yet")))?;
        let n = self.model.num_joints();
        let imu = &msg.imu_state;
        let q = imu.quaternion.map(f64::from);
        let root_quat = quat_wxyz(q);
        let gyro = Vector3::from(imu.gyroscope.map(f64::from));
        let e = &self.ego_pose;
        Ok(Stamped {
            stamp: *stamp,
            state: RobotState {
                root_pos: Vector3::from(e.root_pos),
                root_quat,
                root_lin_vel: Vector3::from(e.root_lin_vel),
                root_ang_vel: root_quat * gyro,
                joint_pos: msg.motor_state[..n]
                    .iter()
                    .map(|m| f64::from(m.q))
                    .collect(),
                joint_vel: msg.motor_state[..n]
                    .iter()
                    .map(|m| f64::from(m.dq))
                    .collect(),
            },
        })
    }
    fn send(&mut self, cmd: &JointCommand) -> Result<(), RobotError> {
        let mut m = LowCmd {
            mode_machine: self.last.as_ref().map_or(0, |(s, _)| s.mode_machine),
            ..LowCmd::default()
        };
        for (j, mc) in m.motor_cmd.iter_mut().take(cmd.q.len()).enumerate() {
            *mc = MotorCmd {
                mode: 1,
                q: cmd.q[j] as f32,
                dq: cmd.dq[j] as f32,
                tau: cmd.tau[j] as f32,
                kp: cmd.kp[j] as f32,
                kd: cmd.kd[j] as f32,
                reserve: 0,
            };
        }
        m.seal();
        self.lowcmd.write(m, None).map_err(err)?;
        self.stats.commands += 1;
        Ok(())
    }
    fn wait_until(&mut self, t: f64) -> Result<(), RobotError> {
        let dt = t - self.now();
        if dt > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(dt));
        }
        Ok(())
    }
}

/// A robot's pose from a motion-capture topic.
pub struct MocapSource {
    _dp: DomainParticipant,
    reader: Reader<MocapPose>,
    t0: Instant,
    last: Option<(MocapPose, f64)>,
}

impl MocapSource {
    /// `striker/mocap/NAME` on `domain`; stamps on the clock of a robot
    /// made at `t0`.
    pub fn new(domain: u16, name: &str, t0: Instant) -> Result<Self, RobotError> {
        let dp = DomainParticipant::new(domain).map_err(err)?;
        Ok(MocapSource {
            reader: reader(&dp, &mocap_topic(name), MOCAP_TYPE)?,
            _dp: dp,
            t0,
            last: None,
        })
    }
}

impl PoseSource for MocapSource {
    fn opponent(&mut self) -> Option<OpponentPose> {
        if let Some(p) = latest(&mut self.reader) {
            self.last = Some((p, self.t0.elapsed().as_secs_f64()));
        }
        let (p, stamp) = self.last.as_ref()?;
        let iso = |v: &[f64; 7]| {
            Isometry3::from_parts(
                Translation3::new(v[0], v[1], v[2]),
                quat_wxyz([v[3], v[4], v[5], v[6]]),
            )
        };
        Some(OpponentPose {
            stamp: *stamp,
            root: RobotState {
                root_pos: Vector3::from(p.root_pos),
                root_quat: quat_wxyz(p.root_quat),
                root_lin_vel: Vector3::from(p.root_lin_vel),
                root_ang_vel: Vector3::zeros(),
                joint_pos: Vec::new(),
                joint_vel: Vec::new(),
            },
            links: p.links.iter().map(iso).collect(),
        })
    }
}

/// What the fake robot saw.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FakeStats {
    pub steps: u64,
    pub commands: u64,
    pub bad_crc: u64,
    /// States published with a wrong CRC on purpose.
    pub corrupted_states: u64,
    /// Physics steps whose state was not published (the stall).
    pub stalled_steps: u64,
    pub fell: bool,
}

/// The robot's side: the simulated G1 of `config` (one robot, stepped in
/// real time at its physics rate) behind `rt/lowstate` (500 Hz in the
/// robot; here each physics step), `rt/lowcmd` (CRC checked; the latest
/// good command drives the `Command` controller) and `striker/mocap/ego`,
/// for `seconds`; every `corrupt_every`-th state (0: none) goes out with a
/// wrong CRC, and from `stall.0` s on for `stall.1` s nothing is published
/// (a dropped link; the physics goes on).
pub fn run_fake_g1(
    model: &RobotModel,
    mut config: ArenaConfig,
    domain: u16,
    seconds: f64,
    corrupt_every: u64,
    stall: Option<(f64, f64)>,
) -> Result<FakeStats, RobotError> {
    config.robots = 1;
    config.decimation = 1;
    config.bout.max_seconds = f64::INFINITY;
    let mut arena = Arena::new(model, config, 0).map_err(|e| err(e.to_string()))?;
    arena.set_controller(0, Controller::Command);
    let n = model.num_joints();
    let mut target = arena.default_joint_pos().to_vec();
    // Until the first command: the arena's standing controller's gains.
    let pd = arena.config().pd.clone();
    let standing = striker_sim::arena::Gains::from_armature(
        model,
        pd.natural_frequency_hz,
        pd.damping_ratio,
        pd.standing_frequency_factor,
    );
    arena.set_command_gains(0, &standing.kp, &standing.kd);
    let dp = DomainParticipant::new(domain).map_err(err)?;
    let lowstate: Writer<LowState> = writer(&dp, LOWSTATE_TOPIC, LOWSTATE_TYPE)?;
    let ego: Writer<MocapPose> = writer(&dp, &mocap_topic("ego"), MOCAP_TYPE)?;
    let mut lowcmd: Reader<LowCmd> = reader(&dp, LOWCMD_TOPIC, LOWCMD_TYPE)?;
    let mut stats = FakeStats::default();
    let dt = arena.control_dt();
    let t0 = Instant::now();
    let mut tick = 0u32;
    while t0.elapsed().as_secs_f64() < seconds {
        while let Ok(Some(s)) = lowcmd.take_next_sample() {
            let c = s.value();
            if c.compute_crc() != c.crc {
                stats.bad_crc += 1;
                continue;
            }
            stats.commands += 1;
            let (kp, kd): (Vec<f64>, Vec<f64>) = c.motor_cmd[..n]
                .iter()
                .map(|m| (f64::from(m.kp), f64::from(m.kd)))
                .unzip();
            for (t, m) in target.iter_mut().zip(&c.motor_cmd) {
                *t = f64::from(m.q);
            }
            arena.set_command_gains(0, &kp, &kd);
        }
        let info = arena.step(&[&target]).map_err(|e| err(e.to_string()))?;
        stats.steps += 1;
        stats.fell |= info.end.is_some();
        tick += 1;
        let t = t0.elapsed().as_secs_f64();
        if stall.is_some_and(|(at, len)| t >= at && t < at + len) {
            stats.stalled_steps += 1;
        } else {
            publish(&arena, tick, corrupt_every, &mut stats, &lowstate, &ego)?;
        }
        let next = t0 + Duration::from_secs_f64(stats.steps as f64 * dt);
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    Ok(stats)
}

/// One state and one motion-capture sample of the fake robot.
fn publish(
    arena: &Arena,
    tick: u32,
    corrupt_every: u64,
    stats: &mut FakeStats,
    lowstate: &Writer<LowState>,
    ego: &Writer<MocapPose>,
) -> Result<(), RobotError> {
    let st = arena.state(0);
    let mut msg = LowState {
        tick,
        ..LowState::default()
    };
    let q = wxyz(&st.root_quat);
    msg.imu_state.quaternion = q.map(|v| v as f32);
    let gyro = st.root_quat.inverse() * st.root_ang_vel;
    msg.imu_state.gyroscope = [gyro.x, gyro.y, gyro.z].map(|v| v as f32);
    for (m, (q, dq)) in msg
        .motor_state
        .iter_mut()
        .zip(st.joint_pos.iter().zip(&st.joint_vel))
    {
        m.mode = 1;
        m.q = *q as f32;
        m.dq = *dq as f32;
    }
    msg.seal();
    if corrupt_every > 0 && u64::from(tick).is_multiple_of(corrupt_every) {
        msg.crc ^= 1;
        stats.corrupted_states += 1;
    }
    lowstate.write(msg, None).map_err(err)?;
    let links = arena
        .link_poses(0)
        .iter()
        .map(|l| {
            let (p, r) = (l.translation.vector, l.rotation.quaternion());
            [p.x, p.y, p.z, r.w, r.i, r.j, r.k]
        })
        .collect();
    ego.write(
        MocapPose {
            tick,
            root_pos: st.root_pos.into(),
            root_quat: q,
            root_lin_vel: st.root_lin_vel.into(),
            links,
        },
        None,
    )
    .map_err(err)?;
    Ok(())
}
