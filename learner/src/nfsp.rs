//! Neural Fictitious Self-Play with a PPO best response, and naive
//! self-play beside it, on the test game [`Circle`] (issue 15's known
//! answer), in one process.
//!
//! **Agents.** One per seat. Each has a best response `π_RL` (PPO, on its
//! own rollouts), a reservoir `D_SL` of (observation, move) pairs from its
//! best-response play ([`striker_league::reservoir`], algorithm R) and an
//! average policy `π̄` ([`AveragePolicy`]) fit to the reservoir.
//!
//! **Acting (Algorithm 1).** An agent acts with its best response with
//! probability `η` and with `π̄` otherwise (NFSP's definition; the paper's
//! inline formula `σ = η·π̄ + (1 − η)·π_RL` puts `η` on the other term, and
//! this follows the algorithm). PPO stays on-policy this way:
//! - an agent's own rollouts are played by its best response;
//! - the opponent in them plays its mixture `σ`, drawn per episode, and
//!   counts as part of the environment.
//!
//! So every step in `D_RL` is a best-response step, and every one of them
//! enters `D_SL`: the samples NFSP's "only best-response actions" admits.
//! The game has one step per episode, so per-episode and per-step
//! mixing coincide here.
//!
//! **Naive self-play** is the same loop with `η = 1` and no average: each
//! best response trains against the other's latest. **Fictitious
//! self-play** (no average network): each best response trains against
//! a snapshot of the other's, drawn uniformly per episode from all taken
//! so far; what is averaged is that uniform mixture.
//!
//! **Exploitability** of a strategy is what a best response earns against
//! it: exactly [`circle::exploitability`] of a large sample of its moves,
//! and, as a check, [`budgeted_best_response`] (a fresh PPO agent trained
//! against the frozen strategy for a given number of iterations).

use crate::ppo::{PpoConfig, Schedule, TrainError, Trainer};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::sync::{Arc, Mutex};
use striker_league::Store;
use striker_league::average::AveragePolicy;
use striker_league::reservoir::{Reservoir, ReservoirSpec};
use striker_tasks::circle::{self, Circle};
use striker_tasks::policy::{AcWorkspace, Policy, PolicyArch};
use striker_tasks::rollout::VecEnv;
use striker_tasks::{Controlled, Env, SeatController};

/// What an agent plays as an opponent: its best response, and its
/// average (none in naive self-play).
struct Strategy {
    br: Policy,
    avg: Option<AveragePolicy>,
    /// Fictitious SP: the best response's past snapshots (the opponent
    /// plays one drawn uniformly per episode).
    past: Vec<Policy>,
}

/// An agent as the other's opponent: `σ = η·π_RL + (1 − η)·π̄`, drawn per
/// episode (or a frozen strategy to be exploited).
struct Opponent {
    strategy: Arc<Mutex<Strategy>>,
    eta: f64,
    use_br: bool,
    /// This episode's draw among past snapshots.
    pick: u64,
    rng: ChaCha8Rng,
    ws: AcWorkspace,
}

impl SeatController for Opponent {
    fn describe(&self) -> String {
        format!("NFSP opponent (η = {})", self.eta)
    }
    fn reset(&mut self) {
        self.use_br = self.rng.random::<f64>() < self.eta;
        let snapshots = self
            .strategy
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .past
            .len();
        if snapshots > 0 {
            self.pick = self.rng.random::<u64>();
        }
    }
    fn act(&mut self, obs: &[f32], action: &mut [f32]) {
        let mut s = self.strategy.lock().unwrap_or_else(|e| e.into_inner());
        let Strategy { br, avg, past } = &mut *s;
        match avg {
            Some(avg) if !self.use_br => avg.sample(obs, &mut self.rng, action),
            _ if !past.is_empty() => {
                let p = &past[(self.pick % past.len() as u64) as usize];
                p.act_sampled(&mut self.ws, obs, &mut self.rng, action)
            }
            _ => br.act_sampled(&mut self.ws, obs, &mut self.rng, action),
        }
    }
}

/// Which self-play.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// NFSP: best responses against `σ`, averages from the reservoirs.
    LsNfsp,
    /// Each best response against the other's latest.
    NaiveSp,
    /// Each best response against a snapshot of the other's drawn
    /// uniformly from all so far (every [`CircleRun::snapshot_every`]
    /// iterations), no average network.
    FictitiousSp,
}

/// The run's settings.
#[derive(Clone, Debug)]
pub struct CircleRun {
    pub method: Method,
    pub iterations: usize,
    /// `η`, the anticipatory parameter.
    pub eta: f64,
    /// `K` per agent.
    pub reservoir: u64,
    /// Iterations between exploitability measurements.
    pub eval_every: usize,
    /// Fictitious SP: iterations between snapshots.
    pub snapshot_every: usize,
    /// Adam steps of `π̄` per iteration, on minibatches of `sl_batch`.
    pub sl_steps: usize,
    pub sl_batch: usize,
    /// The best responses' PPO ([`circle_ppo`] by default).
    pub ppo: PpoConfig,
    pub seed: u64,
}

impl Default for CircleRun {
    fn default() -> Self {
        CircleRun {
            method: Method::LsNfsp,
            iterations: 8000,
            eval_every: 10,
            snapshot_every: 10,
            eta: 0.1,
            reservoir: 2_000,
            sl_steps: 20,
            sl_batch: 128,
            ppo: circle_ppo(),
            seed: 0,
        }
    }
}

/// One measurement's figures.
#[derive(Clone, Debug, Serialize)]
pub struct CirclePoint {
    pub iteration: usize,
    /// Exploitability of each agent's latest best response and of what it
    /// is averaged into: NFSP's average policy, fictitious SP's uniform
    /// mixture of snapshots (NaN for naive SP); from 4,096 moves each.
    pub br: [f64; 2],
    pub avg: [f64; 2],
    /// Red's best response's mean move, as an angle.
    pub br_angle: f64,
}

/// The best responses' PPO settings on the one-step game.
pub fn circle_ppo() -> PpoConfig {
    PpoConfig {
        num_envs: 16,
        steps_per_env: 8,
        epochs: 5,
        minibatches: 2,
        entropy_coef: 0.0,
        // A fixed, large step: the adaptive schedule's KL bound holds a
        // near-pure best response to tiny moves round the circle.
        learning_rate: 0.03,
        schedule: Schedule::Fixed,
        normalize_observations: false,
        init_noise_std: 0.5,
        actor_hidden: vec![16],
        critic_hidden: vec![16],
        activation: "tanh".into(),
        ..PpoConfig::default()
    }
}

/// Agent `seat`'s training envs: the game with the other seat played by
/// `opponent`'s strategy.
fn envs(seat: usize, opponent: &Arc<Mutex<Strategy>>, eta: f64, seed: u64, n: usize) -> VecEnv {
    let lanes = (0..n)
        .map(|i| {
            let opp = Opponent {
                strategy: opponent.clone(),
                eta,
                use_br: true,
                pick: 0,
                rng: ChaCha8Rng::seed_from_u64(seed ^ (i as u64 + 1) << 8),
                ws: AcWorkspace::default(),
            };
            let mut c: Vec<Option<Box<dyn SeatController>>> = vec![None, None];
            c[1 - seat] = Some(Box::new(opp));
            Box::new(Controlled::new(Box::new(Circle::new()), c)) as Box<dyn Env>
        })
        .collect();
    VecEnv::new(lanes, 1)
}

/// The average policies' Adam step size.
pub const AVERAGE_LR: f64 = 3e-3;

/// Moves drawn per exploitability measurement.
pub const EVAL_MOVES: usize = 4096;

/// [`EVAL_MOVES`] moves of a uniform mixture of snapshots.
fn mixture_moves(past: &[Policy], rng: &mut ChaCha8Rng) -> Vec<f64> {
    let per = EVAL_MOVES.div_ceil(past.len());
    past.iter()
        .flat_map(|p| circle::policy_moves(p, per, rng))
        .collect()
}

/// [`EVAL_MOVES`] moves of an average policy.
fn avg_moves(avg: &AveragePolicy, rng: &mut ChaCha8Rng) -> Vec<f64> {
    circle::policy_moves(&avg.policy, EVAL_MOVES, rng)
}

/// A finished run: its measurements and each agent's final best
/// response and average (none in naive self-play).
pub struct CircleResult {
    pub points: Vec<CirclePoint>,
    pub br: Vec<Policy>,
    pub avg: Vec<Option<AveragePolicy>>,
}

/// Trains both agents by `run.method`; `on_point` sees every measurement.
pub fn train_circle(
    run: &CircleRun,
    mut on_point: impl FnMut(&CirclePoint),
) -> Result<CircleResult, TrainError> {
    let cfg = run.ppo.clone();
    let nfsp = run.method == Method::LsNfsp;
    let eta = if nfsp { run.eta } else { 1.0 };
    let mut rng = ChaCha8Rng::seed_from_u64(run.seed);
    let probe = Circle::new();
    let seat = |k: usize| probe.seats()[k].clone();
    let arch = PolicyArch::new("circle", &seat(0), &cfg.net(), cfg.steps_per_env);
    // Each agent's strategy as the other sees it, refreshed per iteration.
    let shared: Vec<Arc<Mutex<Strategy>>> = (0..2)
        .map(|k| {
            Arc::new(Mutex::new(Strategy {
                br: Policy::new(&cfg.net(), &seat(k), &mut rng),
                avg: nfsp.then(|| {
                    AveragePolicy::new(&arch, AVERAGE_LR, &mut rng).expect("continuous moves")
                }),
                past: Vec::new(),
            }))
        })
        .collect();
    let mut trainers = Vec::new();
    for k in 0..2 {
        let env = envs(
            k,
            &shared[1 - k],
            eta,
            run.seed + 10 * k as u64,
            cfg.num_envs,
        );
        trainers.push(Trainer::new(cfg.clone(), env, run.seed + 100 + k as u64)?);
    }
    // The reservoirs, in an in-memory store (the league's code path).
    let mut store = Store::open(std::path::Path::new(":memory:"))
        .map_err(|e| TrainError::Update(e.to_string()))?;
    let mut reservoirs: Vec<Reservoir> = (0..2)
        .map(|k| {
            let spec = ReservoirSpec {
                agent: format!("agent-{k}"),
                capacity: run.reservoir,
                obs_dim: 1,
                action_dim: 1,
                seed: run.seed + k as u64,
            };
            store.open_reservoir(&spec, 1 << 30)
        })
        .collect::<Result<_, _>>()
        .map_err(|e| TrainError::Update(e.to_string()))?;
    let mut sl_rng = ChaCha8Rng::seed_from_u64(run.seed ^ 0x5eed);
    let mut points = Vec::new();
    for it in 1..=run.iterations {
        for k in 0..2 {
            // The best response's (observation, move) pairs: D_SL.
            let mut taken = Vec::new();
            trainers[k].iterate_shaped(&mut |ro, _| {
                taken.extend(ro.act.iter().map(|&t| vec![1.0, t]));
                Ok(())
            })?;
            let mut s = shared[k].lock().unwrap_or_else(|e| e.into_inner());
            s.br = trainers[k].ac.policy.clone();
            if run.method == Method::FictitiousSp && (it - 1) % run.snapshot_every == 0 {
                let snapshot = s.br.clone();
                s.past.push(snapshot);
            }
            if let Some(avg) = s.avg.as_mut() {
                avg.observe(&taken);
                let r = &mut reservoirs[k];
                store
                    .reservoir_add(r, &taken)
                    .map_err(|e| TrainError::Update(e.to_string()))?;
                avg.fit(r.held(), run.sl_steps, run.sl_batch, &mut sl_rng);
            }
        }
        if it % run.eval_every != 0 && it != run.iterations {
            continue;
        }
        let mut point = CirclePoint {
            iteration: it,
            br: [0.0; 2],
            avg: [f64::NAN; 2],
            br_angle: 0.0,
        };
        for (k, agent) in shared.iter().enumerate() {
            let s = agent.lock().unwrap_or_else(|e| e.into_inner());
            let mut erng = ChaCha8Rng::seed_from_u64(run.seed ^ it as u64);
            point.br[k] =
                circle::exploitability(&circle::policy_moves(&s.br, EVAL_MOVES, &mut erng));
            if k == 0 {
                let mut m = [0.0f32];
                s.br.act_deterministic(&mut AcWorkspace::default(), &[1.0], &mut m);
                let t = m[0] as f64;
                point.br_angle = t.sin().atan2(t.cos());
            }
            if let Some(avg) = &s.avg {
                point.avg[k] = circle::exploitability(&avg_moves(avg, &mut erng));
            }
            if !s.past.is_empty() {
                point.avg[k] = circle::exploitability(&mixture_moves(&s.past, &mut erng));
            }
        }
        on_point(&point);
        points.push(point);
    }
    let (mut br, mut avg) = (Vec::new(), Vec::new());
    for s in &shared {
        let s = s.lock().unwrap_or_else(|e| e.into_inner());
        br.push(s.br.clone());
        avg.push(s.avg.clone());
    }
    Ok(CircleResult { points, br, avg })
}

/// A sampler of a policy's latents (a best response's or an average's
/// [`AveragePolicy::policy`]), for [`budgeted_best_response`].
pub fn policy_moves(p: Policy, seed: u64) -> impl FnMut(&mut [f32]) + Send + 'static {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ws = AcWorkspace::default();
    move |a| p.act_sampled(&mut ws, &[1.0], &mut rng, a)
}

/// What a fresh PPO best response earns against red playing the moves
/// `sample` draws, trained for `iterations` (at least 10): its mean reward
/// over the episodes of the last 10 iterations, a budgeted estimate of
/// the exploitability (from below, up to that noise).
pub fn budgeted_best_response(
    sample: impl FnMut(&mut [f32]) + Send + 'static,
    iterations: usize,
    seed: u64,
) -> Result<f64, TrainError> {
    struct Fixed<F>(F);
    impl<F: FnMut(&mut [f32]) + Send> SeatController for Fixed<F> {
        fn describe(&self) -> String {
            "a frozen strategy".into()
        }
        fn act(&mut self, _obs: &[f32], action: &mut [f32]) {
            (self.0)(action)
        }
    }
    let cfg = circle_ppo();
    // One lane, so that the frozen strategy's draws stay in one stream.
    let cfg = PpoConfig {
        num_envs: 1,
        steps_per_env: 128,
        ..cfg
    };
    let env = Controlled::new(
        Box::new(Circle::new()),
        vec![Some(Box::new(Fixed(sample))), None],
    );
    let mut t = Trainer::new(cfg, VecEnv::new(vec![Box::new(env)], 1), seed)?;
    let iterations = iterations.max(10);
    let (mut sum, mut n) = (0.0, 0usize);
    for it in 0..iterations {
        t.iterate_shaped(&mut |ro, _| {
            if it >= iterations - 10 {
                sum += ro.rew.iter().map(|&r| r as f64).sum::<f64>();
                n += ro.rew.len();
            }
            Ok(())
        })?;
    }
    Ok(sum / n as f64)
}
