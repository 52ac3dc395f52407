//! [`BoxingEnv`]: the boxing bout as a two-seat task (red = robot 0, blue
//! = robot 1) over the [`Arena`] and its bout rules.
//!
//! **Seats.** Each corner has a [`Corner`] mode:
//!
//! | mode | action | drive |
//! |---|---|---|
//! | `Raw` | 29 values `a`, targets `q* = q_default + action_scale · a` | nominal PD |
//! | `Latent` | `d` values `Δz`, `z = μ_P(s) + Δz`, targets from the frozen decoder `D(s, z/‖z‖)` | nominal PD |
//! | `Scripted` | 29 values as `Raw` (a clip replayer, a scripted punch) | the standing (high-stiffness) gains |
//! | `Standing` | ignored (bind it with a constant action) | the standing controller holding the spawn pose |
//!
//! **Observation** per seat, in its own root frame: proprioception (93),
//! the paper's goal observation `s_goal` (each ego fist → opponent torso,
//! each opponent fist → ego torso; 12), and the opponent's root relative to
//! the ego root (position 3, heading cos/sin 2, linear velocity 3): 113.
//! `prev_action` in the proprioception is the seat's last joint-target
//! action in `Raw` units (for a latent seat: the decoder's output), so a
//! decoder reads what it was trained on.
//!
//! **Extras** ([`Env::extras`]) per seat: the AMP features
//! ([`crate::amp`]) of the step's transition `(s_t, s_t+1)`, 154 values,
//! for a style discriminator.
//!
//! **Diagnostics** ([`Env::diagnostics`]) per seat, [`DIAGNOSTICS`]: the
//! last step's unweighted terms, then running totals since the env was
//! made (terms, steps, bouts ended, wins, losses, draws): a trainer that
//! reads them between iterations gets its rates from the differences.
//!
//! **Bout end**: the arena's rules: a knockdown (any non-foot body on the
//! ground) ends it with a winner, both down is a draw, the clock
//! (`arena.bout.max_seconds`) a draw. Knockdowns terminate both seats'
//! episodes, the clock truncates them.
//!
//! **Rewards** per seat ([`BoxingReward`] weights; [`Terms`] unweighted,
//! the env's [`Env::diagnostics`]):
//!
//! | term | value each control step |
//! |---|---|
//! | `facing` | `max(0, cos)` of the angle between the ego heading and the direction to the opponent (horizontal) |
//! | `approach` | root speed toward the opponent, m/s, clipped to ±1, while farther than `strike_distance` (0 inside) |
//! | `strike` | `exp(−d²/σ²)`, `d` the nearest ego fist's distance to the opponent's torso, gated by `facing ≥ strike_gate` |
//! | `hits` | hits landed this step (contact force > `arena.bout.hit_force` on the opponent's target links) |
//! | `hits_taken` | hits received this step |
//! | `fall` | 1 on the step the seat goes down |
//! | `outcome` | at the bout's end: +1 win, −1 loss, 0 draw (zero-sum) |

use crate::env::{ActionSpace, Env, Outcome, Seat, Step};
use crate::latent::{LatentModel, LatentPolicy};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use striker_sim::arena::{Arena, ArenaConfig, ArenaError, BoutEnd, BoutResult, Controller, Hit};
use striker_sim::metrics::distance_and_facing;
use striker_sim::obs::ObsLayout;
use striker_sim::physics::RobotState;
use striker_sim::robot::RobotModel;

/// Weights of the reward terms (module docs); a weight of 0 turns a term off.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoxingReward {
    pub facing: f64,
    pub approach: f64,
    pub strike: f64,
    pub hits: f64,
    pub hits_taken: f64,
    pub fall: f64,
    pub outcome: f64,
    /// Inside this root distance (m) approaching stops paying.
    pub strike_distance: f64,
    /// σ of the strike term, m.
    pub strike_sigma: f64,
    /// Facing cosine below which the strike term is 0.
    pub strike_gate: f64,
}

impl Default for BoxingReward {
    fn default() -> Self {
        BoxingReward {
            facing: 0.1,
            approach: 0.2,
            strike: 0.3,
            hits: 5.0,
            hits_taken: -2.0,
            fall: -10.0,
            outcome: 10.0,
            strike_distance: 0.7,
            strike_sigma: 0.3,
            strike_gate: 0.7,
        }
    }
}

/// The bout task's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoxingConfig {
    /// The arena (two robots; its `bout` table holds the rules and the clock).
    pub arena: ArenaConfig,
    /// rad per action unit of `Raw` and `Scripted` seats (and the decoder's).
    pub action_scale: f64,
    /// Raw actions are clipped to ±this.
    pub action_clip: f64,
    /// Latent residuals are clipped to ±this per component.
    pub latent_clip: f64,
    /// Spawn root distance, uniform in `[min, max]` m (the paper: 0.6–1.5).
    pub spawn_distance: [f64; 2],
    /// Each robot's heading off the line to the other, uniform in ±this (deg).
    pub spawn_heading_deg: f64,
    pub reward: BoxingReward,
}

impl Default for BoxingConfig {
    fn default() -> Self {
        BoxingConfig {
            arena: ArenaConfig::default(),
            action_scale: 0.25,
            action_clip: 100.0,
            latent_clip: 10.0,
            spawn_distance: [0.6, 1.5],
            spawn_heading_deg: 30.0,
            reward: BoxingReward::default(),
        }
    }
}

/// A setting out of range, by key.
#[derive(Debug, thiserror::Error)]
pub enum BoxingError {
    #[error("boxing: `{key}` = {value}: {reason}")]
    Config {
        key: &'static str,
        value: String,
        reason: &'static str,
    },
    #[error("boxing: {0}")]
    Arena(#[from] ArenaError),
    #[error("boxing: the latent model acts on {got} joints, the robot has {want}")]
    Latent { got: usize, want: usize },
}

impl BoxingConfig {
    pub fn validate(&self) -> Result<(), BoxingError> {
        let bad = |key, value: String, reason| Err(BoxingError::Config { key, value, reason });
        if self.arena.robots != 2 {
            return bad(
                "arena.robots",
                self.arena.robots.to_string(),
                "a bout has 2",
            );
        }
        let [lo, hi] = self.spawn_distance;
        if !(lo > 0.0 && lo <= hi && hi <= 10.0) {
            return bad(
                "spawn_distance",
                format!("{:?}", self.spawn_distance),
                "0 < min <= max <= 10",
            );
        }
        if !(0.0..=180.0).contains(&self.spawn_heading_deg) {
            return bad(
                "spawn_heading_deg",
                self.spawn_heading_deg.to_string(),
                "in 0..=180",
            );
        }
        for (key, v) in [
            ("action_scale", self.action_scale),
            ("action_clip", self.action_clip),
            ("latent_clip", self.latent_clip),
            ("reward.strike_sigma", self.reward.strike_sigma),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return bad(key, v.to_string(), "must be > 0 and finite");
            }
        }
        let r = &self.reward;
        for (key, v) in [
            ("reward.facing", r.facing),
            ("reward.approach", r.approach),
            ("reward.strike", r.strike),
            ("reward.hits", r.hits),
            ("reward.hits_taken", r.hits_taken),
            ("reward.fall", r.fall),
            ("reward.outcome", r.outcome),
            ("reward.strike_distance", r.strike_distance),
            ("reward.strike_gate", r.strike_gate),
        ] {
            if !v.is_finite() {
                return bad(key, v.to_string(), "must be finite");
            }
        }
        Ok(self.arena.validate().map_err(ArenaError::from)?)
    }
}

/// How a corner is driven (module docs).
#[derive(Clone, Debug)]
pub enum Corner {
    Raw,
    Latent(Arc<LatentModel>),
    Scripted,
    Standing,
}

impl Corner {
    pub fn name(&self) -> &'static str {
        match self {
            Corner::Raw => "raw",
            Corner::Latent(_) => "latent",
            Corner::Scripted => "scripted",
            Corner::Standing => "standing",
        }
    }
}

/// One step's unweighted reward terms of a seat (module docs), in [`Terms::NAMES`] order.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Terms {
    pub facing: f64,
    pub approach: f64,
    pub strike: f64,
    pub hits: f64,
    pub hits_taken: f64,
    pub fall: f64,
    pub outcome: f64,
}

impl Terms {
    pub const NAMES: [&'static str; 7] = [
        "facing",
        "approach",
        "strike",
        "hits",
        "hits_taken",
        "fall",
        "outcome",
    ];

    pub fn values(&self) -> [f64; 7] {
        [
            self.facing,
            self.approach,
            self.strike,
            self.hits,
            self.hits_taken,
            self.fall,
            self.outcome,
        ]
    }

    /// Adds `o` term by term.
    pub fn add(&mut self, o: &Terms) {
        let v = o.values();
        for (acc, x) in [
            &mut self.facing,
            &mut self.approach,
            &mut self.strike,
            &mut self.hits,
            &mut self.hits_taken,
            &mut self.fall,
            &mut self.outcome,
        ]
        .into_iter()
        .zip(v)
        {
            *acc += x;
        }
    }

    /// `Σ weight · term`.
    pub fn weighted(&self, w: &BoxingReward) -> f64 {
        let ws = [
            w.facing,
            w.approach,
            w.strike,
            w.hits,
            w.hits_taken,
            w.fall,
            w.outcome,
        ];
        ws.iter().zip(self.values()).map(|(w, v)| w * v).sum()
    }
}

/// [`Env::diagnostics`]' values per seat (module docs).
pub const DIAGNOSTICS: [&str; 19] = [
    "facing",
    "approach",
    "strike",
    "hits",
    "hits_taken",
    "fall",
    "outcome",
    "total_facing",
    "total_approach",
    "total_strike",
    "total_hits",
    "total_hits_taken",
    "total_falls",
    "total_outcome",
    "total_steps",
    "total_bouts",
    "total_wins",
    "total_losses",
    "total_draws",
];

/// Where a seat stands relative to its opponent (horizontal plane).
#[derive(Clone, Copy, Debug)]
pub struct Geometry {
    /// Root distance, m.
    pub distance: f64,
    /// Cosine of the angle between the ego heading and the line to the opponent.
    pub facing: f64,
    /// Ego root velocity toward the opponent, m/s.
    pub closing_speed: f64,
    /// The nearest ego fist's distance to the opponent's torso, m.
    pub fist_distance: f64,
}

/// One seat's terms from its geometry, the step's hits and the bout's end.
pub fn seat_terms(
    seat: usize,
    g: &Geometry,
    hits: &[Hit],
    fell: bool,
    end: Option<&BoutEnd>,
    w: &BoxingReward,
) -> Terms {
    let facing = g.facing.max(0.0);
    let approach = if g.distance > w.strike_distance {
        g.closing_speed.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let strike = if g.facing >= w.strike_gate {
        (-(g.fist_distance / w.strike_sigma).powi(2)).exp()
    } else {
        0.0
    };
    let outcome = match end.map(|e| e.result(seat)) {
        Some(BoutResult::Win) => 1.0,
        Some(BoutResult::Loss) => -1.0,
        _ => 0.0,
    };
    Terms {
        facing,
        approach,
        strike,
        hits: hits.iter().filter(|h| h.attacker == seat).count() as f64,
        hits_taken: hits.iter().filter(|h| h.attacker != seat).count() as f64,
        fall: fell as u8 as f64,
        outcome,
    }
}

/// The bout task (module docs).
pub struct BoxingEnv {
    arena: Arena,
    config: BoxingConfig,
    corners: [Corner; 2],
    latent: [Option<LatentPolicy>; 2],
    seats: [Seat; 2],
    rng: ChaCha8Rng,
    /// Each seat's last joint-target action (raw units).
    prev_action: [Vec<f64>; 2],
    terms: [Terms; 2],
    /// Episode sums of the unweighted terms.
    episode: [Terms; 2],
    /// Since construction: term sums, then steps, bouts, wins, losses, draws.
    totals: [[f64; 12]; 2],
    down: [bool; 2],
    obs: Vec<f32>,
    /// Both seats' current observations (what the last reset/step wrote).
    last_obs: Vec<f32>,
    amp: crate::amp::AmpLinks,
    /// Each seat's AMP features of the current state, and of the last
    /// step's transition.
    amp_state: [Vec<f32>; 2],
    amp_transition: [Vec<f32>; 2],
    targets: [Vec<f64>; 2],
    /// The hits that started on the last step.
    hits: Vec<Hit>,
}

/// Observation values per seat: proprioception, goal, opponent root.
pub fn boxing_obs_dim(joints: usize, fists: usize) -> usize {
    boxing_obs_layout(joints, fists).size()
}

/// A seat's observation layout (module docs).
pub fn boxing_obs_layout(joints: usize, fists: usize) -> ObsLayout {
    let mut l = ObsLayout::proprio(joints);
    l.fields
        .extend(ObsLayout::goal(fists).fields.into_iter().map(|mut f| {
            f.offset += ObsLayout::proprio(joints).size();
            f
        }));
    l.push("opp_root_pos", 3, "m");
    l.push("opp_heading", 2, "1");
    l.push("opp_root_lin_vel", 3, "m/s");
    l
}

/// Appends the opponent's root relative to the ego root, in the ego root
/// frame: position, heading (cos, sin of its forward axis projected on
/// the ego's horizontal plane) and linear velocity.
pub fn write_opponent(ego: &RobotState, opp: &RobotState, out: &mut Vec<f32>) {
    let inv = ego.root_quat.inverse();
    let rel = inv * (opp.root_pos - ego.root_pos);
    let mut fwd = inv * (opp.root_quat * Vector3::x());
    fwd.z = 0.0;
    let fwd = fwd.try_normalize(1e-9).unwrap_or(Vector3::x());
    let vel = inv * opp.root_lin_vel;
    out.extend([rel.x, rel.y, rel.z, fwd.x, fwd.y, vel.x, vel.y, vel.z].map(|v| v as f32));
}

impl BoxingEnv {
    pub fn new(
        model: &RobotModel,
        config: BoxingConfig,
        corners: [Corner; 2],
        seed: u64,
    ) -> Result<Self, BoxingError> {
        config.validate()?;
        let arena = Arena::new(model, config.arena.clone(), seed)?;
        let joints = model.num_joints();
        let obs_dim = boxing_obs_dim(joints, arena.rules().num_fists());
        let mut latent = [None, None];
        let amp = crate::amp::AmpLinks::default_for(model).map_err(|_| BoxingError::Config {
            key: "arena.bout",
            value: "fist/foot links".into(),
            reason: "the AMP features need the G1's wrists and ankles",
        })?;
        let extras = 2 * amp.state_dim();
        let seats = [0, 1].map(|i| {
            let name = ["red", "blue"][i];
            let space = match &corners[i] {
                Corner::Latent(m) => {
                    let d = m.latent_dim();
                    let c = config.latent_clip as f32;
                    ActionSpace::Box {
                        low: vec![-c; d],
                        high: vec![c; d],
                    }
                }
                _ => {
                    let c = config.action_clip as f32;
                    ActionSpace::Box {
                        low: vec![-c; joints],
                        high: vec![c; joints],
                    }
                }
            };
            Seat::new(name, obs_dim, space).with_extras_dim(extras)
        });
        for (i, c) in corners.iter().enumerate() {
            if let Corner::Latent(m) = c {
                if m.manifest.action_dim != joints {
                    return Err(BoxingError::Latent {
                        got: m.manifest.action_dim,
                        want: joints,
                    });
                }
                latent[i] = Some(LatentPolicy::new(m.clone()));
            }
        }
        let mut env = BoxingEnv {
            arena,
            config,
            corners,
            latent,
            seats,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x626f_7869_6e67),
            prev_action: [vec![0.0; joints], vec![0.0; joints]],
            terms: [Terms::default(); 2],
            episode: [Terms::default(); 2],
            totals: [[0.0; 12]; 2],
            down: [false; 2],
            obs: Vec::new(),
            last_obs: vec![0.0; 2 * obs_dim],
            amp_state: [Vec::new(), Vec::new()],
            amp_transition: [vec![0.0; extras], vec![0.0; extras]],
            amp,
            targets: [vec![0.0; joints], vec![0.0; joints]],
            hits: Vec::new(),
        };
        for r in 0..2 {
            let c = match env.corners[r] {
                Corner::Raw | Corner::Latent(_) => Controller::Policy,
                Corner::Scripted => Controller::Stiff,
                Corner::Standing => Controller::Standing,
            };
            env.arena.set_controller(r, c);
        }
        Ok(env)
    }

    pub fn arena(&self) -> &Arena {
        &self.arena
    }
    pub fn config(&self) -> &BoxingConfig {
        &self.config
    }
    /// The hits that started on the last step.
    pub fn last_hits(&self) -> &[Hit] {
        &self.hits
    }
    /// Seat `seat`'s unweighted terms of the last step.
    pub fn terms(&self, seat: usize) -> &Terms {
        &self.terms[seat]
    }
    /// Seat `seat`'s unweighted terms summed over the episode so far.
    pub fn episode_terms(&self, seat: usize) -> &Terms {
        &self.episode[seat]
    }
    /// How corner `seat` is driven (`raw`, `latent`, `scripted`, `standing`).
    pub fn corner(&self, seat: usize) -> &'static str {
        self.corners[seat].name()
    }

    /// Seat `r`'s AMP features of the current state into `amp_state[r]`.
    fn write_amp_state(&mut self, r: usize) {
        let s = &mut self.amp_state[r];
        s.clear();
        self.amp.write(
            self.arena.state(r),
            self.arena.link_poses(r),
            self.arena.default_joint_pos(),
            s,
        );
    }

    /// Spawn states: distance and headings drawn from the config.
    fn spawn(&mut self) -> Vec<RobotState> {
        let [lo, hi] = self.config.spawn_distance;
        let d = if hi > lo {
            self.rng.random_range(lo..=hi)
        } else {
            lo
        };
        let h = self.config.spawn_heading_deg.to_radians();
        let mut cfg = self.config.arena.clone();
        cfg.start_distance = d;
        let (z, q) = striker_sim::arena::spawn_pose(self.arena.model(), &cfg)
            .expect("validated at construction");
        let mut states = striker_sim::arena::spawn_states(&cfg, z, &q);
        for s in &mut states {
            let yaw = if h > 0.0 {
                self.rng.random_range(-h..=h)
            } else {
                0.0
            };
            s.root_quat = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * s.root_quat;
        }
        states
    }

    /// The geometry of seat `r` against the other (distance and facing as
    /// the bout metrics measure them: [`distance_and_facing`]).
    pub fn geometry(&self, r: usize) -> Geometry {
        let (ego_links, opp_links) = (self.arena.link_poses(r), self.arena.link_poses(1 - r));
        let (distance, facing) = distance_and_facing(&ego_links[0], &opp_links[0]);
        let (ego, opp) = (self.arena.state(r), self.arena.state(1 - r));
        let mut to = opp.root_pos - ego.root_pos;
        to.z = 0.0;
        let dir = to.try_normalize(1e-9).unwrap_or_else(Vector3::zeros);
        let rules = self.arena.rules();
        let target = rules.target_position(opp_links);
        let fist_distance = (0..rules.num_fists())
            .map(|k| (rules.fist_position(ego_links, k) - target).norm())
            .fold(f64::INFINITY, f64::min);
        Geometry {
            distance,
            facing,
            closing_speed: ego.root_lin_vel.dot(&dir),
            fist_distance,
        }
    }

    fn write_obs(&mut self, obs: &mut [f32]) {
        let w = self.seats[0].obs_dim;
        for r in 0..2 {
            self.obs.clear();
            self.arena.observe(r, &self.prev_action[r], &mut self.obs);
            write_opponent(self.arena.state(r), self.arena.state(1 - r), &mut self.obs);
            debug_assert_eq!(self.obs.len(), w);
            self.last_obs[r * w..(r + 1) * w].copy_from_slice(&self.obs);
        }
        obs.copy_from_slice(&self.last_obs);
    }

    /// Seat `r`'s joint targets for its action (and its `prev_action`).
    fn targets_of(&mut self, r: usize, action: &[f32], obs: &[f32]) {
        let (scale, clip) = (self.config.action_scale, self.config.action_clip);
        let default = self.arena.default_joint_pos();
        let a: Vec<f64> = match (&self.corners[r], &mut self.latent[r]) {
            (Corner::Latent(_), Some(lp)) => {
                let c = self.config.latent_clip as f32;
                let dz: Vec<f32> = action.iter().map(|x| x.clamp(-c, c)).collect();
                let p = lp.prop_dim();
                let s = &obs[..p];
                let eps = vec![0.0; dz.len()];
                let mut z = vec![0.0; dz.len()];
                lp.residual_latent(s, &eps, &dz, &mut z);
                let mut out = vec![0.0; default.len()];
                lp.decode(s, &z, &mut out);
                out.iter().map(|&x| x as f64).collect()
            }
            (Corner::Standing, _) => vec![0.0; default.len()],
            _ => action
                .iter()
                .map(|&x| (x as f64).clamp(-clip, clip))
                .collect(),
        };
        for (t, (d, x)) in self.targets[r].iter_mut().zip(default.iter().zip(&a)) {
            *t = d + scale * x;
        }
        self.prev_action[r] = a;
    }
}

impl Env for BoxingEnv {
    fn seats(&self) -> &[Seat] {
        &self.seats
    }

    fn reset(&mut self, obs: &mut [f32]) {
        let states = self.spawn();
        self.arena.reset_to(&states);
        for p in &mut self.prev_action {
            p.fill(0.0);
        }
        self.terms = [Terms::default(); 2];
        self.episode = [Terms::default(); 2];
        self.down = [false; 2];
        self.hits.clear();
        for r in 0..2 {
            self.write_amp_state(r);
        }
        self.write_obs(obs);
    }

    fn step(&mut self, actions: &[f32], obs: &mut [f32], steps: &mut [Step]) {
        crate::env::check_len("boxing", "actions", actions, self.action_dim());
        crate::env::check_len("boxing", "observations", obs, self.obs_dim());
        crate::env::check_steps("boxing", steps, 2);
        let a0 = self.seats[0].action_space.dim();
        let w = self.seats[0].obs_dim;
        let before = std::mem::take(&mut self.last_obs);
        self.targets_of(0, &actions[..a0], &before[..w]);
        self.targets_of(1, &actions[a0..], &before[w..]);
        self.last_obs = before;
        let info = self
            .arena
            .step(&[&self.targets[0], &self.targets[1]])
            .expect("targets are finite and sized by the env");
        for r in 0..2 {
            let d = self.amp_state[r].len();
            self.amp_transition[r][..d].copy_from_slice(&self.amp_state[r]);
            self.write_amp_state(r);
            self.amp_transition[r][d..].copy_from_slice(&self.amp_state[r]);
        }
        let end = info.end.clone();
        let fallen: Vec<usize> = end.as_ref().map(|e| e.fallen.clone()).unwrap_or_default();
        for (r, step) in steps.iter_mut().enumerate() {
            let fell = fallen.contains(&r) && !self.down[r];
            self.down[r] |= fell;
            let g = self.geometry(r);
            let t = seat_terms(r, &g, &info.hits, fell, end.as_ref(), &self.config.reward);
            self.terms[r] = t;
            let tot = &mut self.totals[r];
            for (acc, v) in tot.iter_mut().zip(t.values()) {
                *acc += v;
            }
            tot[7] += 1.0;
            if let Some(e) = &end {
                tot[8] += 1.0;
                tot[9 + match e.result(r) {
                    BoutResult::Win => 0,
                    BoutResult::Loss => 1,
                    BoutResult::Draw => 2,
                }] += 1.0;
            }
            self.episode[r].add(&t);
            let (terminated, truncated) = match &end {
                None => (false, false),
                Some(e) => match e.reason {
                    striker_sim::arena::EndReason::Timeout => (false, true),
                    _ => (true, false),
                },
            };
            *step = Step {
                reward: t.weighted(&self.config.reward) as f32,
                terminated,
                truncated,
            };
        }
        self.hits = info.hits;
        self.write_obs(obs);
    }

    fn diagnostics(&self, seat: usize, out: &mut Vec<f64>) {
        out.extend(self.terms[seat].values());
        out.extend(self.totals[seat]);
    }

    fn extras(&self, seat: usize, out: &mut [f32]) {
        out.copy_from_slice(&self.amp_transition[seat]);
    }

    /// Red's 1 / ½ / 0 for a win / draw / loss, and per seat the bout's
    /// hits, attempts and attempts landed (η_hit's terms), ER, BOS, TS_τ,
    /// whether it went down, its seconds and control steps.
    fn outcome(&self) -> Option<Outcome> {
        let end = self.arena.end()?;
        let m = [self.arena.metrics(0), self.arena.metrics(1)];
        let both = |f: &dyn Fn(usize) -> f64| [f(0), f(1)];
        Some(Outcome {
            score: match end.result(0) {
                BoutResult::Win => 1.0,
                BoutResult::Draw => 0.5,
                BoutResult::Loss => 0.0,
            },
            figures: vec![
                ("hits", both(&|r| m[r].hits as f64)),
                ("attempts", both(&|r| m[r].attempts as f64)),
                ("landed", both(&|r| m[r].landed as f64)),
                ("engagement_rate", both(&|r| m[r].engagement_rate)),
                ("base_stability", both(&|r| m[r].base_stability)),
                ("torque_smoothness", both(&|r| m[r].torque_smoothness)),
                ("fell", both(&|r| end.fallen.contains(&r) as u8 as f64)),
                ("seconds", [end.time; 2]),
                ("steps", both(&|r| m[r].steps as f64)),
            ],
        })
    }
}
