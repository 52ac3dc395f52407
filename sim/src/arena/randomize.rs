//! Domain randomisation: friction, joint position biases, torso COM offset
//! and intermittent pushes, all drawn from the arena's seeded RNG.

use super::config::{ArenaConfig, RandomizationConfig};
use super::env::ArenaError;
use crate::physics::WorldVariation;
use crate::robot::RobotModel;
use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Samples and holds the current episode's variation.
#[derive(Clone, Debug)]
pub struct Randomizer {
    cfg: RandomizationConfig,
    robots: usize,
    joints: usize,
    torso: usize,
    biases: Vec<Vec<f64>>,
    next_push: Vec<f64>,
}

fn uniform(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

impl Randomizer {
    pub fn new(model: &RobotModel, config: &ArenaConfig) -> Result<Self, ArenaError> {
        let cfg = config.randomization.clone();
        let torso = model
            .link_index(&cfg.torso_link)
            .ok_or_else(|| ArenaError::MissingLink(cfg.torso_link.clone()))?;
        Ok(Randomizer {
            robots: config.robots,
            joints: model.num_joints(),
            torso,
            biases: Vec::new(),
            next_push: Vec::new(),
            cfg,
        })
    }

    /// Draws a new episode's variation (nominal values when disabled).
    pub fn sample(&mut self, rng: &mut ChaCha8Rng, nominal_friction: f64) -> WorldVariation {
        if !self.cfg.enabled {
            self.biases.clear();
            self.next_push.clear();
            return WorldVariation {
                ground_friction: nominal_friction,
                com_offsets: vec![],
            };
        }
        let ground_friction = uniform(rng, self.cfg.friction);
        let b = self.cfg.joint_bias;
        self.biases = (0..self.robots)
            .map(|_| (0..self.joints).map(|_| uniform(rng, [-b, b])).collect())
            .collect();
        let c = self.cfg.torso_com_offset;
        let com_offsets = (0..self.robots)
            .map(|_| {
                let off = Vector3::new(
                    uniform(rng, [-c[0], c[0]]),
                    uniform(rng, [-c[1], c[1]]),
                    uniform(rng, [-c[2], c[2]]),
                );
                vec![(self.torso, off)]
            })
            .collect();
        self.next_push = (0..self.robots)
            .map(|_| uniform(rng, self.cfg.push_interval))
            .collect();
        WorldVariation {
            ground_friction,
            com_offsets,
        }
    }

    /// This episode's PD target offsets of a robot, if randomisation is on.
    pub fn joint_bias(&self, robot: usize) -> Option<&[f64]> {
        self.biases.get(robot).map(Vec::as_slice)
    }

    /// A push (root velocity change) if one is due at `time`.
    pub fn push_due(
        &mut self,
        robot: usize,
        time: f64,
        rng: &mut ChaCha8Rng,
    ) -> Option<Vector3<f64>> {
        let due = self.next_push.get(robot).is_some_and(|&t| time >= t);
        if !due {
            return None;
        }
        self.next_push[robot] = time + uniform(rng, self.cfg.push_interval);
        let angle = uniform(rng, [0.0, std::f64::consts::TAU]);
        let speed = uniform(rng, [0.0, self.cfg.push_velocity]);
        Some(Vector3::new(angle.cos() * speed, angle.sin() * speed, 0.0))
    }
}
