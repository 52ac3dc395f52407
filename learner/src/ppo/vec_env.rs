//! N environments stepped in lockstep, optionally on several threads, with
//! automatic resets and episode bookkeeping.
//!
//! Buffers are row-major: observations `[N, obs]`, actions `[N, A]`. When
//! an episode ends its env is reset at once, so the observation written for
//! it is the next episode's first; the observation the episode ended on is
//! kept in [`VecStep::final_obs`] (PPO bootstraps truncated episodes from
//! it). Each env owns its RNG, so results do not depend on the thread
//! count.

use crate::envs::{ActionSpace, Env, Step};

/// One finished episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Episode {
    pub env: usize,
    /// Undiscounted return.
    pub ret: f64,
    /// Steps.
    pub len: usize,
    pub terminated: bool,
}

/// What one lockstep step produced.
#[derive(Clone, Debug, Default)]
pub struct VecStep {
    pub rewards: Vec<f32>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// `[N, obs]`: the last observation of envs whose episode ended.
    pub final_obs: Vec<f32>,
    pub episodes: Vec<Episode>,
}

struct Lane {
    env: Box<dyn Env>,
    ret: f64,
    len: usize,
}

/// Lockstep vector of environments.
pub struct VecEnv {
    lanes: Vec<Lane>,
    threads: usize,
    obs_dim: usize,
    action_width: usize,
    space: ActionSpace,
}

impl VecEnv {
    /// Wraps `envs` (all of one observation size and action space).
    pub fn new(envs: Vec<Box<dyn Env>>, threads: usize) -> Self {
        assert!(!envs.is_empty(), "VecEnv needs at least one env");
        let obs_dim = envs[0].obs_dim();
        let space = envs[0].action_space();
        for (i, e) in envs.iter().enumerate() {
            assert_eq!(e.obs_dim(), obs_dim, "env {i}: observation size");
            assert_eq!(e.action_space(), space, "env {i}: action space");
        }
        let action_width = space.dim();
        VecEnv {
            lanes: envs
                .into_iter()
                .map(|env| Lane {
                    env,
                    ret: 0.0,
                    len: 0,
                })
                .collect(),
            threads: threads.max(1),
            obs_dim,
            action_width,
            space,
        }
    }

    pub fn num_envs(&self) -> usize {
        self.lanes.len()
    }
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    /// Values per action row (1 for a discrete choice).
    pub fn action_width(&self) -> usize {
        self.action_width
    }
    pub fn action_space(&self) -> &ActionSpace {
        &self.space
    }
    /// Env `i`, e.g. to read task-specific statistics.
    pub fn env(&self, i: usize) -> &dyn Env {
        self.lanes[i].env.as_ref()
    }

    /// Resets every env; writes `[N, obs]`.
    pub fn reset(&mut self, obs: &mut [f32]) {
        let d = self.obs_dim;
        for (lane, o) in self.lanes.iter_mut().zip(obs.chunks_mut(d)) {
            lane.env.reset(o);
            lane.ret = 0.0;
            lane.len = 0;
        }
    }

    /// Steps every env with its action row; writes the next observations.
    pub fn step(&mut self, actions: &[f32], obs: &mut [f32], out: &mut VecStep) {
        let (n, d, a) = (self.lanes.len(), self.obs_dim, self.action_width);
        assert_eq!(actions.len(), n * a, "actions: [N, A]");
        assert_eq!(obs.len(), n * d, "observations: [N, obs]");
        out.rewards.resize(n, 0.0);
        out.terminated.resize(n, false);
        out.truncated.resize(n, false);
        out.final_obs.resize(n * d, 0.0);
        let mut steps: Vec<(Step, Option<(f64, usize)>)> = vec![
            (
                Step {
                    reward: 0.0,
                    terminated: false,
                    truncated: false
                },
                None
            );
            n
        ];
        let per = n.div_ceil(self.threads);
        let work = |lanes: &mut [Lane],
                    acts: &[f32],
                    obs: &mut [f32],
                    fin: &mut [f32],
                    res: &mut [(Step, Option<(f64, usize)>)]| {
            for (k, lane) in lanes.iter_mut().enumerate() {
                let o = &mut obs[k * d..(k + 1) * d];
                let s = lane.env.step(&acts[k * a..(k + 1) * a], o);
                lane.ret += s.reward as f64;
                lane.len += 1;
                let mut ended = None;
                if s.done() {
                    fin[k * d..(k + 1) * d].copy_from_slice(o);
                    ended = Some((lane.ret, lane.len));
                    lane.env.reset(o);
                    lane.ret = 0.0;
                    lane.len = 0;
                }
                res[k] = (s, ended);
            }
        };
        if self.threads == 1 || n == 1 {
            work(
                &mut self.lanes,
                actions,
                obs,
                &mut out.final_obs,
                &mut steps,
            );
        } else {
            std::thread::scope(|scope| {
                let chunks = self
                    .lanes
                    .chunks_mut(per)
                    .zip(actions.chunks(per * a))
                    .zip(obs.chunks_mut(per * d))
                    .zip(out.final_obs.chunks_mut(per * d))
                    .zip(steps.chunks_mut(per));
                for ((((lanes, acts), o), fin), res) in chunks {
                    scope.spawn(move || work(lanes, acts, o, fin, res));
                }
            });
        }
        out.episodes.clear();
        for (i, (s, ended)) in steps.into_iter().enumerate() {
            out.rewards[i] = s.reward;
            out.terminated[i] = s.terminated;
            out.truncated[i] = s.truncated && !s.terminated;
            if let Some((ret, len)) = ended {
                out.episodes.push(Episode {
                    env: i,
                    ret,
                    len,
                    terminated: s.terminated,
                });
            }
        }
    }
}
