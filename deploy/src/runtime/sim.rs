//! The simulated robot: robot 0 of an [`Arena`] (either engine) driven
//! through [`Robot`], its opponent (robot 1, if any, on the arena's
//! standing controller) seen through [`PoseSource`], and fault injection
//! for the safety tests (stale readings, a NaN reading, a late command).

use super::robot::{JointCommand, OpponentPose, PoseSource, Robot, RobotError, Stamped};
use std::cell::RefCell;
use std::rc::Rc;
use striker_sim::arena::{Arena, ArenaConfig, Controller, EndReason};
use striker_sim::robot::RobotModel;

/// What happened in the simulated world, for reports and tests.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct SimStats {
    /// Control steps of physics.
    pub steps: u64,
    /// Hits robot 0 landed on robot 1, and took.
    pub hits_landed: u32,
    pub hits_taken: u32,
    /// When robot 0 first went down (a non-foot link on the ground), s.
    pub fell_at: Option<f64>,
}

/// Faults the next calls will show (tests).
#[derive(Clone, Debug, Default)]
pub struct Faults {
    /// Reads that return the last reading again (a state stream that stopped).
    pub stale_reads: u32,
    /// The next read has a NaN joint velocity.
    pub nan_read: bool,
    /// Control steps the next command arrives late (physics runs on the
    /// old command meanwhile).
    pub late_steps: u32,
}

struct World {
    arena: Arena,
    command: JointCommand,
    last: Option<Stamped>,
    stats: SimStats,
    faults: Faults,
    /// Torques of robot 0 over each control step, model order.
    torques: Vec<Vec<f64>>,
    /// Every command robot 0 was sent, and the control step it took effect.
    commands: Vec<(u64, JointCommand)>,
    /// Every reading handed out.
    reads: Vec<Stamped>,
}

impl World {
    fn step(&mut self) -> Result<(), RobotError> {
        let n = self.command.q.len();
        let opp = vec![0.0; n];
        let robots = self.arena.num_robots();
        let targets: Vec<&[f64]> = (0..robots)
            .map(|r| {
                if r == 0 {
                    &self.command.q[..]
                } else {
                    &opp[..]
                }
            })
            .collect();
        let info = self
            .arena
            .step(&targets)
            .map_err(|e| RobotError::Backend(e.to_string()))?;
        self.stats.steps += 1;
        for h in &info.hits {
            if h.attacker == 0 {
                self.stats.hits_landed += 1;
            } else {
                self.stats.hits_taken += 1;
            }
        }
        if self.stats.fell_at.is_none()
            && let Some(end) = &info.end
            && end.fallen.contains(&0)
            && end.reason != EndReason::Timeout
        {
            self.stats.fell_at = Some(end.time);
        }
        self.torques.push(self.arena.torques(0).to_vec());
        Ok(())
    }
}

/// Robot 0 of a simulated arena (a clone shares the arena: a test keeps
/// one to inject faults while the runtime drives the other).
#[derive(Clone)]
pub struct SimRobot {
    world: Rc<RefCell<World>>,
    model: RobotModel,
}

/// Robot 1 of the same arena, as the boxer's pose source.
pub struct SimOpponent {
    world: Rc<RefCell<World>>,
}

impl SimRobot {
    /// An arena of `config` (one robot: tracking; two: the boxer and a
    /// standing opponent), robot 0 driven by the commands it is sent; the
    /// bout clock is turned off.
    pub fn new(model: &RobotModel, mut config: ArenaConfig, seed: u64) -> Result<Self, RobotError> {
        config.bout.max_seconds = f64::INFINITY;
        let mut arena =
            Arena::new(model, config, seed).map_err(|e| RobotError::Backend(e.to_string()))?;
        arena.set_controller(0, Controller::Command);
        let n = model.num_joints();
        let mut command = JointCommand::zeros(n);
        command.q.copy_from_slice(arena.default_joint_pos());
        Ok(SimRobot {
            world: Rc::new(RefCell::new(World {
                arena,
                command,
                last: None,
                stats: SimStats::default(),
                faults: Faults::default(),
                torques: Vec::new(),
                commands: Vec::new(),
                reads: Vec::new(),
            })),
            model: model.clone(),
        })
    }

    /// The opponent (robot 1) as a pose source; none in a one-robot arena.
    pub fn opponent(&self) -> Option<SimOpponent> {
        (self.world.borrow().arena.num_robots() == 2).then(|| SimOpponent {
            world: self.world.clone(),
        })
    }

    /// Faults for the next calls.
    pub fn faults(&self) -> std::cell::RefMut<'_, Faults> {
        std::cell::RefMut::map(self.world.borrow_mut(), |w| &mut w.faults)
    }
    pub fn stats(&self) -> SimStats {
        self.world.borrow().stats.clone()
    }
    /// Robot 0's joint torques over each control step so far, N·m.
    pub fn torques(&self) -> Vec<Vec<f64>> {
        self.world.borrow().torques.clone()
    }
    /// Every command sent, with the control step it took effect at (the
    /// torques of [`SimRobot::torques`] from that index on are its).
    pub fn commands(&self) -> Vec<(u64, JointCommand)> {
        self.world.borrow().commands.clone()
    }
    /// Every reading handed out, in order (one per cycle).
    pub fn reads(&self) -> Vec<Stamped> {
        self.world.borrow().reads.clone()
    }
    /// Robot 0's current state and link poses (the truth, for reports).
    pub fn truth(
        &self,
    ) -> (
        striker_sim::physics::RobotState,
        Vec<nalgebra::Isometry3<f64>>,
    ) {
        let w = self.world.borrow();
        (w.arena.state(0).clone(), w.arena.link_poses(0).to_vec())
    }
}

impl Robot for SimRobot {
    fn model(&self) -> &RobotModel {
        &self.model
    }
    fn now(&self) -> f64 {
        self.world.borrow().arena.time()
    }
    fn read(&mut self) -> Result<Stamped, RobotError> {
        let mut w = self.world.borrow_mut();
        if w.faults.stale_reads > 0
            && let Some(last) = w.last.clone()
        {
            w.faults.stale_reads -= 1;
            w.reads.push(last.clone());
            return Ok(last);
        }
        let mut s = Stamped {
            stamp: w.arena.time(),
            state: w.arena.state(0).clone(),
        };
        w.last = Some(s.clone());
        if std::mem::take(&mut w.faults.nan_read) {
            s.state.joint_vel[0] = f64::NAN;
        }
        w.reads.push(s.clone());
        Ok(s)
    }
    fn send(&mut self, cmd: &JointCommand) -> Result<(), RobotError> {
        let mut w = self.world.borrow_mut();
        let n = self.model.num_joints();
        for (what, v) in [("q", &cmd.q), ("kp", &cmd.kp), ("kd", &cmd.kd)] {
            if v.len() != n || v.iter().any(|x| !x.is_finite()) {
                return Err(RobotError::Backend(format!(
                    "command `{what}`: {} values (want {n} finite)",
                    v.len()
                )));
            }
        }
        for _ in 0..std::mem::take(&mut w.faults.late_steps) {
            w.step()?;
        }
        w.arena.set_command_gains(0, &cmd.kp, &cmd.kd);
        w.command = cmd.clone();
        let at = w.stats.steps;
        w.commands.push((at, cmd.clone()));
        Ok(())
    }
    fn wait_until(&mut self, t: f64) -> Result<(), RobotError> {
        let mut w = self.world.borrow_mut();
        let half = 0.5 * w.arena.control_dt();
        while w.arena.time() + half < t {
            w.step()?;
        }
        Ok(())
    }
}

impl PoseSource for SimOpponent {
    fn opponent(&mut self) -> Option<OpponentPose> {
        let w = self.world.borrow();
        Some(OpponentPose {
            stamp: w.arena.time(),
            root: w.arena.state(1).clone(),
            links: w.arena.link_poses(1).to_vec(),
        })
    }
}
