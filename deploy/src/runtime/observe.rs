//! The policy's observation built from robot readings, as the training
//! task builds it: the tracker's proprioception and reference window (and
//! `ref_joint_pos`, the graph's offset input), or the boxer's
//! proprioception, goal observation and opponent root.
//!
//! A tracked clip is **anchored** to the robot: until its clock starts
//! (reference time 0, the soft start), each reading moves the clip on the
//! ground so that its first frame's root stands where the robot's does
//! (horizontal position and heading); from then on the anchor is fixed.
//! Training starts every episode in the clip's own state, so a policy
//! never saw a reference metres or radians away from the robot.

use super::robot::OpponentPose;
use nalgebra::Isometry3;
use striker_sim::arena::{BoutConfig, BoutRules};
use striker_sim::motion::{MotionClip, ground_pose};
use striker_sim::obs::{ObsLayout, write_proprio, write_reference};
use striker_sim::physics::RobotState;
use striker_sim::robot::{Kinematics, RobotModel, RobotPose};
use striker_tasks::boxing::{boxing_obs_layout, write_opponent};

/// What the observation needs besides the robot's own state.
pub enum Task {
    /// Tracking `clip`: K future frames `spacing` control steps apart.
    Tracker {
        clip: MotionClip,
        frames: usize,
        spacing: usize,
    },
    /// Boxing against the pose source's opponent.
    Boxer { rules: Box<BoutRules> },
}

/// Builds observations for one task.
pub struct Observer {
    task: Task,
    default_q: Vec<f64>,
    control_dt: f64,
    kin: Kinematics,
    links: Vec<Isometry3<f64>>,
    frames: Vec<RobotPose>,
    /// The clip's planar placement (identity until anchored).
    anchor: Isometry3<f64>,
}

impl Observer {
    pub fn new(model: &RobotModel, task: Task, default_q: &[f64], control_dt: f64) -> Self {
        Observer {
            task,
            default_q: default_q.to_vec(),
            control_dt,
            kin: Kinematics::new(model),
            links: Vec::new(),
            frames: Vec::new(),
            anchor: Isometry3::identity(),
        }
    }

    /// A boxer's task with the bout's default fists and targets (those the
    /// policies trained with).
    pub fn boxer_task(model: &RobotModel) -> Result<Task, striker_sim::arena::ArenaError> {
        Ok(Task::Boxer {
            rules: Box::new(BoutRules::new(model, &BoutConfig::default())?),
        })
    }

    /// The layout [`Observer::build`] writes.
    pub fn layout(&self) -> ObsLayout {
        let n = self.default_q.len();
        match &self.task {
            Task::Tracker { frames, .. } => {
                let mut l = ObsLayout::proprio(n);
                let base = l.size();
                l.fields
                    .extend(
                        ObsLayout::reference(n, *frames)
                            .fields
                            .into_iter()
                            .map(|mut f| {
                                f.offset += base;
                                f
                            }),
                    );
                l
            }
            Task::Boxer { rules } => boxing_obs_layout(n, rules.num_fists()),
        }
    }

    /// Whether the task tracks a clip.
    pub fn clip_task(&self) -> bool {
        matches!(self.task, Task::Tracker { .. })
    }

    /// Whether the task needs an opponent.
    pub fn needs_opponent(&self) -> bool {
        matches!(self.task, Task::Boxer { .. })
    }

    /// The observation of `state` at reference time `t_ref` into `obs`,
    /// and the reference joint angles at `t_ref` into `ref_q` (tracking;
    /// left empty otherwise). A boxer without `opp` writes nothing past
    /// its proprioception (the caller must not run the policy).
    pub fn build(
        &mut self,
        state: &RobotState,
        prev_action: &[f64],
        t_ref: f64,
        opp: Option<&OpponentPose>,
        obs: &mut Vec<f32>,
        ref_q: &mut Vec<f32>,
    ) {
        obs.clear();
        ref_q.clear();
        write_proprio(state, &self.default_q, prev_action, obs);
        match &self.task {
            Task::Tracker {
                clip,
                frames,
                spacing,
            } => {
                if t_ref <= 0.0 {
                    let first = &clip.frames[0];
                    self.anchor = ground_pose(&state.root_pos, &state.root_quat)
                        * ground_pose(&first.root_pos, &first.root_quat).inverse();
                }
                ref_q.extend(clip.sample(t_ref).joints.iter().map(|&q| q as f32));
                self.frames.clear();
                for k in 0..*frames {
                    let f = clip.sample(t_ref + ((k + 1) * spacing) as f64 * self.control_dt);
                    self.frames.push(RobotPose {
                        root_pos: (self.anchor * nalgebra::Point3::from(f.root_pos)).coords,
                        root_quat: self.anchor.rotation * f.root_quat,
                        joints: f.joints,
                    });
                }
                write_reference(state, &self.default_q, &self.frames, obs);
            }
            Task::Boxer { rules } => {
                let Some(opp) = opp else { return };
                let pose = RobotPose {
                    root_pos: state.root_pos,
                    root_quat: state.root_quat,
                    joints: state.joint_pos.clone(),
                };
                self.kin.forward_into(&pose, &mut self.links);
                striker_sim::obs::write_goal(rules, &self.links, &opp.links, obs);
                write_opponent(state, &opp.root, obs);
            }
        }
    }
}
