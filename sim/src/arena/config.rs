//! Arena configuration: one serde struct per concern, every field with its
//! default in the doc comment. The commented default lives in
//! `config/default.toml` at the repository root.

use crate::physics::{MujocoConfig, RapierConfig};
use serde::{Deserialize, Serialize};

/// Everything the arena needs besides the robot model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArenaConfig {
    /// Number of robots: 1 (tracking) or 2 (boxing). Default 2.
    pub robots: usize,
    /// Physics step, s. Default 0.005 (200 Hz).
    pub physics_dt: f64,
    /// Physics steps per control step. Default 4 (50 Hz control).
    pub decimation: usize,
    /// Root-to-root distance at which two robots start, facing each other, m. Default 1.0.
    pub start_distance: f64,
    /// Keyframe of the robot model robots spawn in. Default "home".
    pub spawn_keyframe: String,
    /// Ground friction coefficient (without randomisation). Default 0.6.
    pub ground_friction: f64,
    pub pd: PdConfig,
    pub bout: BoutConfig,
    /// Physics engine: "rapier" (built in) or "mujoco" (cargo feature
    /// `mujoco`). Default "rapier".
    pub engine: EngineKind,
    pub rapier: RapierConfig,
    pub mujoco: MujocoConfig,
    pub randomization: RandomizationConfig,
}

impl Default for ArenaConfig {
    fn default() -> Self {
        ArenaConfig {
            robots: 2,
            physics_dt: 0.005,
            decimation: 4,
            start_distance: 1.0,
            spawn_keyframe: "home".into(),
            ground_friction: 0.6,
            pd: PdConfig::default(),
            bout: BoutConfig::default(),
            engine: EngineKind::Rapier,
            rapier: RapierConfig::default(),
            mujoco: MujocoConfig::default(),
            randomization: RandomizationConfig::default(),
        }
    }
}

/// Which physics engine steps the arena.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EngineKind {
    #[default]
    Rapier,
    Mujoco,
}

impl std::fmt::Display for EngineKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            EngineKind::Rapier => "rapier",
            EngineKind::Mujoco => "mujoco",
        })
    }
}

/// Joint PD gains: `kp = I·ω²`, `kd = 2·I·ζ·ω`, `I` the joint's armature.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PdConfig {
    /// Natural frequency ω/2π, Hz. Default 10.
    pub natural_frequency_hz: f64,
    /// Damping ratio ζ. Default 2.
    pub damping_ratio: f64,
    /// The standing controller multiplies ω by this (kp ×f², kd ×f). Default 3:
    /// the paper's gains alone cannot hold a standing G1 (it tips at ~1.3 s).
    pub standing_frequency_factor: f64,
}

impl Default for PdConfig {
    fn default() -> Self {
        PdConfig {
            natural_frequency_hz: 10.0,
            damping_ratio: 2.0,
            standing_frequency_factor: 3.0,
        }
    }
}

/// Bout rules and metric definitions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoutConfig {
    /// Bout length before a draw by timeout, s. Default 20.
    pub max_seconds: f64,
    /// A fist contact is a hit when its normal force, summed over the
    /// contact points between the fist link and the target link, exceeds
    /// this, N (the same definition on both engines). Default 10.
    pub hit_force: f64,
    /// A fist's next hit counts only this long after its last, s: a
    /// pressed fist whose contact flickers about `hit_force` is one hit,
    /// not one per flicker. Default 0.3.
    pub hit_refractory_s: f64,
    /// A robot that goes down is knocked down (the other wins) only if it
    /// took a hit within this many seconds before; a fall without one (a
    /// shove, a slip) ends the bout as a draw. Default 2. A negative value
    /// turns the rule off (every fall is a knockdown).
    pub knockdown_window_s: f64,
    /// Links that strike. Default the two wrist-yaw links (they carry the hands).
    pub fist_links: Vec<String>,
    /// Opponent links a strike must land on. Default `torso_link` (torso and head colliders).
    pub target_links: Vec<String>,
    /// Links allowed to touch the ground; any other link on the ground ends the bout.
    /// Default the two ankle-roll links (the soles).
    pub foot_links: Vec<String>,
    /// Engagement: root distance range, m. Default [0.5, 1.2].
    pub engage_distance: [f64; 2],
    /// Engagement: minimum cosine between heading and the direction to the opponent. Default 0.9.
    pub engage_facing_cos: f64,
    /// Offensive attempt: a fist's closing speed toward the opponent torso rises above this, m/s. Default 1.0.
    pub attempt_speed: f64,
    /// Offensive attempt: only while the fist is within this distance of the opponent torso, m. Default 0.8.
    pub attempt_range: f64,
}

impl Default for BoutConfig {
    fn default() -> Self {
        BoutConfig {
            max_seconds: 20.0,
            hit_force: 10.0,
            hit_refractory_s: 0.3,
            knockdown_window_s: 2.0,
            fist_links: vec!["left_wrist_yaw_link".into(), "right_wrist_yaw_link".into()],
            target_links: vec!["torso_link".into()],
            foot_links: vec![
                "left_ankle_roll_link".into(),
                "right_ankle_roll_link".into(),
            ],
            engage_distance: [0.5, 1.2],
            engage_facing_cos: 0.9,
            attempt_speed: 1.0,
            attempt_range: 0.8,
        }
    }
}

/// Domain randomisation ranges; off by default (tests rely on that).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RandomizationConfig {
    /// Master switch. Default false.
    pub enabled: bool,
    /// Ground friction range sampled per episode. Default [0.4, 1.0].
    pub friction: [f64; 2],
    /// Per-joint PD target offset (actuator calibration error), uniform in ±this, rad. Default 0.02.
    pub joint_bias: f64,
    /// Torso centre-of-mass offset, uniform in ±this per axis, m. Default [0.03, 0.03, 0.03].
    pub torso_com_offset: [f64; 3],
    /// Link that gets the COM offset. Default "torso_link".
    pub torso_link: String,
    /// Time between pushes, uniform in this range, s. Default [4, 8].
    pub push_interval: [f64; 2],
    /// Horizontal root velocity change of a push, uniform magnitude up to this, m/s. Default 0.5.
    pub push_velocity: f64,
}

impl Default for RandomizationConfig {
    fn default() -> Self {
        RandomizationConfig {
            enabled: false,
            friction: [0.4, 1.0],
            joint_bias: 0.02,
            torso_com_offset: [0.03, 0.03, 0.03],
            torso_link: "torso_link".into(),
            push_interval: [4.0, 8.0],
            push_velocity: 0.5,
        }
    }
}

/// A configuration value out of its valid range.
#[derive(Debug, thiserror::Error)]
#[error("arena config: `{key}` = {value}: {reason}")]
pub struct ConfigError {
    pub key: &'static str,
    pub value: String,
    pub reason: &'static str,
}

impl ArenaConfig {
    /// Checks ranges; run after parsing and overrides, before building.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |key, value: &dyn std::fmt::Display, reason| {
            Err(ConfigError {
                key,
                value: value.to_string(),
                reason,
            })
        };
        if !(1..=2).contains(&self.robots) {
            return err("arena.robots", &self.robots, "must be 1 or 2");
        }
        if !(self.physics_dt > 0.0 && self.physics_dt <= 0.02) {
            return err(
                "arena.physics_dt",
                &self.physics_dt,
                "must be in (0, 0.02] s",
            );
        }
        if self.decimation == 0 {
            return err("arena.decimation", &self.decimation, "must be >= 1");
        }
        if !(self.start_distance > 0.2 && self.start_distance.is_finite()) {
            return err(
                "arena.start_distance",
                &self.start_distance,
                "must be > 0.2 m",
            );
        }
        if !(self.ground_friction >= 0.0 && self.ground_friction.is_finite()) {
            return err(
                "arena.ground_friction",
                &self.ground_friction,
                "must be >= 0",
            );
        }
        if !(self.pd.natural_frequency_hz > 0.0
            && self.pd.damping_ratio >= 0.0
            && self.pd.standing_frequency_factor > 0.0)
        {
            return err(
                "arena.pd",
                &self.pd.natural_frequency_hz,
                "frequencies must be > 0, damping >= 0",
            );
        }
        if !(self.bout.max_seconds > 0.0) {
            return err(
                "arena.bout.max_seconds",
                &self.bout.max_seconds,
                "must be > 0",
            );
        }
        if !(self.bout.hit_force >= 0.0) {
            return err("arena.bout.hit_force", &self.bout.hit_force, "must be >= 0");
        }
        if !(self.bout.hit_refractory_s >= 0.0 && self.bout.hit_refractory_s.is_finite()) {
            return err(
                "arena.bout.hit_refractory_s",
                &self.bout.hit_refractory_s,
                "must be a finite number >= 0",
            );
        }
        if !self.bout.knockdown_window_s.is_finite() {
            return err(
                "arena.bout.knockdown_window_s",
                &self.bout.knockdown_window_s,
                "must be finite",
            );
        }
        let [lo, hi] = self.bout.engage_distance;
        if !(lo >= 0.0 && lo < hi) {
            return err(
                "arena.bout.engage_distance",
                &format!("[{lo}, {hi}]"),
                "must be 0 <= lo < hi",
            );
        }
        if self.rapier.solver_iterations == 0 {
            return err("arena.rapier.solver_iterations", &0, "must be >= 1");
        }
        if let Err((key, value, reason)) = self.mujoco.validate() {
            return Err(ConfigError { key, value, reason });
        }
        let r = &self.randomization;
        if !(r.friction[0] >= 0.0 && r.friction[0] <= r.friction[1]) {
            return err(
                "arena.randomization.friction",
                &format!("{:?}", r.friction),
                "must be 0 <= lo <= hi",
            );
        }
        if !(r.push_interval[0] > 0.0 && r.push_interval[0] <= r.push_interval[1]) {
            return err(
                "arena.randomization.push_interval",
                &format!("{:?}", r.push_interval),
                "must be 0 < lo <= hi",
            );
        }
        Ok(())
    }
}
