//! Stage IIIa, the warmup (`striker train warmup`): PPO of the red corner
//! of the boxing bout ([`striker_tasks::boxing`]) against the standing
//! opponent, in one of the paper's four variants:
//!
//! | variant | action | reward |
//! |---|---|---|
//! | `latent` | residual `Δz` on the frozen Stage II prior, through its decoder | `w_task · r_task + w_style · r_style` |
//! | `latent-no-amp` | the same | `r_task` |
//! | `raw` | 29 PD targets | `r_task` |
//! | `raw-amp` | 29 PD targets | `w_task · r_task + w_style · r_style` |
//!
//! `r_style` comes from the AMP discriminator ([`crate::amp`]) on each
//! step's transition features (the env's extras), trained each iteration
//! on the built-in clips (real) against the rollout's transitions (fake).
//!
//! Run folder:
//!
//! | file | content |
//! |---|---|
//! | `config.toml` | the effective configuration (written by the caller) |
//! | `train.csv` | per iteration: env steps, wall, mean return, hits and falls per minute, bouts won / ended, style reward, discriminator accuracy, PPO figures |
//! | `eval.csv`, `eval_{iteration}.json` | bouts against the standing opponent with the deterministic policy ([`BoutEval`]) |
//! | `curves.png` | against env steps: training hits and falls per minute, style reward and discriminator accuracy (moving means over [`CURVE_SMOOTHING`] iterations); evaluation η_hit, hits per minute, BOS and falls per bout |
//! | `checkpoints/latest.safetensors` | policy (and Adam states), discriminator; metadata `warmup.variant` |

use crate::amp::{AmpConfig, AmpShaper, Discriminator, ShapeLog};
use crate::ppo::{PpoConfig, Trainer};
use crate::tracker::{
    Chart, JobError, RunCurves, csv_file, io, plot_run, plot_runs, write_checkpoint,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;
use striker_nn::Checkpoint;
use striker_sim::record::{Recorder, RobotVisual};
use striker_sim::robot::RobotModel;
use striker_tasks::bout::{SeatFigures, Tally, play_bout};
use striker_tasks::boxing::{BoxingConfig, BoxingEnv, Corner, DIAGNOSTICS};
use striker_tasks::latent::LatentModel;
use striker_tasks::policy::Policy;
use striker_tasks::rollout::VecEnv;
use striker_tasks::{ConstantAction, Controlled, Env, FrozenPolicy, SeatController};

/// The four variants (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    Latent,
    LatentNoAmp,
    Raw,
    RawAmp,
}

impl Variant {
    pub const ALL: [Variant; 4] = [
        Variant::Latent,
        Variant::LatentNoAmp,
        Variant::Raw,
        Variant::RawAmp,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Variant::Latent => "latent",
            Variant::LatentNoAmp => "latent-no-amp",
            Variant::Raw => "raw",
            Variant::RawAmp => "raw-amp",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.name() == s)
    }

    pub fn latent(self) -> bool {
        matches!(self, Variant::Latent | Variant::LatentNoAmp)
    }

    pub fn amp(self) -> bool {
        matches!(self, Variant::Latent | Variant::RawAmp)
    }
}

/// `[warmup]`; every field documents its default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WarmupConfig {
    /// PPO of the residual (or raw) policy. Default: 32 envs × 32 steps,
    /// [256, 128] ELU networks, observation normalisation, initial noise 0.5.
    pub ppo: PpoConfig,
    /// The discriminator, its steps per iteration and the reward weights
    /// (0.8 task / 0.2 style).
    pub amp: AmpConfig,
    /// Domain randomisation during training (the `[arena.randomization]`
    /// ranges); evaluations run without it. Default true.
    pub randomize: bool,
    /// Bouts per evaluation. Default 20.
    pub eval_bouts: usize,
}

impl Default for WarmupConfig {
    fn default() -> Self {
        WarmupConfig {
            ppo: PpoConfig {
                num_envs: 32,
                steps_per_env: 32,
                env_threads: 2,
                actor_hidden: vec![256, 128],
                critic_hidden: vec![256, 128],
                activation: "elu".into(),
                normalize_observations: true,
                init_noise_std: 0.5,
                learning_rate: 3e-4,
                entropy_coef: 0.005,
                // What the committed model and the variants' runs used.
                lr_min: 1e-6,
                ..PpoConfig::default()
            },
            amp: AmpConfig::default(),
            randomize: true,
            eval_bouts: 20,
        }
    }
}

impl WarmupConfig {
    pub fn validate(&self) -> Result<(), JobError> {
        self.ppo
            .validate()
            .map_err(|e| JobError::Config(format!("warmup.{e}")))?;
        let a = &self.amp;
        let bad = |key: &str, v: String| Err(JobError::Config(format!("warmup.{key} = {v}")));
        if a.hidden.is_empty() || a.hidden.len() > 8 || a.hidden.iter().any(|&w| w == 0 || w > 4096)
        {
            return bad("amp.hidden", format!("{:?}", a.hidden));
        }
        for (key, v) in [
            ("amp.learning_rate", a.learning_rate),
            ("amp.grad_penalty", a.grad_penalty),
            ("amp.task_weight", a.task_weight),
            ("amp.style_weight", a.style_weight),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(key, v.to_string());
            }
        }
        if a.minibatch == 0 || a.minibatch > 1 << 16 {
            return bad("amp.minibatch", a.minibatch.to_string());
        }
        if a.disc_updates > 1 << 12 {
            return bad("amp.disc_updates", a.disc_updates.to_string());
        }
        if self.eval_bouts == 0 || self.eval_bouts > 100_000 {
            return bad("eval_bouts", self.eval_bouts.to_string());
        }
        Ok(())
    }
}

/// What a warmup job is told.
#[derive(Clone, Debug)]
pub struct WarmupOptions {
    pub run_dir: PathBuf,
    pub minutes: f64,
    pub max_env_steps: Option<u64>,
    pub seed: u64,
    /// Iterations between evaluations and checkpoints.
    pub eval_every: usize,
    /// Where the latent model came from (a run folder or model), for the
    /// checkpoint's `warmup.latent` (a latent policy acts only through it).
    pub latent_source: Option<String>,
}

/// A series of bouts with the deterministic policy: red's figures (the
/// warmup's curves), and blue's.
#[derive(Clone, Debug, Default, Serialize)]
pub struct BoutEval {
    pub iteration: usize,
    pub env_steps: u64,
    pub bouts: usize,
    pub mean_bout_s: f64,
    #[serde(flatten)]
    pub red: SeatFigures,
    pub blue: SeatFigures,
}

/// One iteration's log line.
#[derive(Clone, Debug, Default, Serialize)]
pub struct WarmupLog {
    pub iteration: usize,
    pub env_steps: u64,
    pub wall_s: f64,
    pub mean_return: f64,
    pub hits_per_minute: f64,
    pub falls_per_minute: f64,
    pub bouts: f64,
    pub wins: f64,
    pub style_reward: f64,
    pub disc_accuracy: f64,
    pub approx_kl: f64,
    pub learning_rate: f64,
    pub steps_per_s: f64,
}

pub enum WarmupProgress<'a> {
    Iteration(&'a WarmupLog),
    Eval(&'a BoutEval),
}

#[derive(Clone, Debug, Serialize)]
pub struct WarmupSummary {
    pub run_dir: PathBuf,
    pub variant: Variant,
    pub iterations: usize,
    pub env_steps: u64,
    pub wall_s: f64,
    pub first_eval: BoutEval,
    pub last_eval: BoutEval,
}

/// The red corner of `variant` (`latent` needs the model).
fn red_corner(variant: Variant, latent: &Option<Arc<LatentModel>>) -> Result<Corner, JobError> {
    if variant.latent() {
        let m = latent.clone().ok_or_else(|| {
            JobError::Config(format!("variant {} needs a latent model", variant.name()))
        })?;
        Ok(Corner::Latent(m))
    } else {
        Ok(Corner::Raw)
    }
}

/// Red in `corner` against the standing opponent.
fn versus_standing(
    model: &RobotModel,
    config: &BoxingConfig,
    corner: Corner,
    seed: u64,
) -> Result<Controlled, JobError> {
    let (blue_corner, blue) = standing_opponent(model);
    let env = BoxingEnv::new(model, config.clone(), [corner, blue_corner], seed)
        .map_err(|e| JobError::Config(e.to_string()))?;
    Ok(Controlled::new(Box::new(env), vec![None, Some(blue)]))
}

/// A loaded boxing policy checkpoint.
pub struct BoxingPolicy {
    pub policy: Policy,
    pub variant: Variant,
    /// Red's corner (for a latent variant, with its Stage II model).
    pub corner: Corner,
    /// The Stage II checkpoint a latent variant acts through.
    pub latent_checkpoint: Option<std::path::PathBuf>,
}

/// A boxing policy checkpoint, loaded once: a warmup's (it names its
/// variant in `warmup.variant`; networks shaped by `warmup_ppo`) or a
/// `striker learner --task boxing` run's (shaped by `lc`).
pub fn load_boxing_policy(
    model: &RobotModel,
    boxing: &BoxingConfig,
    warmup_ppo: &PpoConfig,
    lc: &crate::service::LearnerServiceConfig,
    path: &std::path::Path,
) -> Result<BoxingPolicy, JobError> {
    let ck = Checkpoint::load(path)?;
    if ck.metadata("warmup.variant").is_some() {
        load_warmup(model, boxing, warmup_ppo, &ck, path)
    } else {
        load_learner_boxing(model, boxing, lc, &ck, path)
    }
}

/// A warmup checkpoint's policy (networks shaped by `ppo`), its variant and
/// red's corner (for a latent variant, with the model the checkpoint's
/// `warmup.latent` names).
fn load_warmup(
    model: &RobotModel,
    boxing: &BoxingConfig,
    ppo: &PpoConfig,
    ck: &Checkpoint,
    path: &std::path::Path,
) -> Result<BoxingPolicy, JobError> {
    let bad = |what: &str| JobError::Config(format!("{}: {what}", path.display()));
    let variant = ck
        .metadata("warmup.variant")
        .and_then(Variant::parse)
        .ok_or_else(|| bad("an unknown `warmup.variant`"))?;
    let (latent, latent_checkpoint) = if variant.latent() {
        let src = ck
            .metadata("warmup.latent")
            .ok_or_else(|| bad("a latent policy without `warmup.latent`"))?;
        let lp = crate::tracker::latest_checkpoint(std::path::Path::new(src))?;
        let m = load_latent(&lp).map_err(|e| bad(&format!("the latent model `{src}`: {e}")))?;
        (Some(m), Some(lp))
    } else {
        (None, None)
    };
    let (policy, corner) = red_policy(model, boxing, ppo, variant, &latent, ck)?;
    Ok(BoxingPolicy {
        policy,
        variant,
        corner,
        latent_checkpoint,
    })
}

/// A `striker learner --task boxing` checkpoint's policy, the variant it
/// trained and red's corner, from the learner's configuration `lc` (the
/// task table's `action` and `latent`, `ppo`'s network shapes, `amp`).
fn load_learner_boxing(
    model: &RobotModel,
    boxing: &BoxingConfig,
    lc: &crate::service::LearnerServiceConfig,
    ck: &Checkpoint,
    path: &std::path::Path,
) -> Result<BoxingPolicy, JobError> {
    let bad = |what: String| JobError::Config(format!("{}: {what}", path.display()));
    if lc.task != "boxing" {
        return Err(bad(format!(
            "a learner of task `{}`, not `boxing`",
            lc.task
        )));
    }
    let tc = &lc.task_config;
    let latent_checkpoint = match tc.get("action").and_then(|v| v.as_str()).unwrap_or("raw") {
        "raw" => None,
        "latent" => {
            let file = tc
                .get("latent")
                .and_then(|t| t.get("checkpoint"))
                .and_then(|v| v.as_str())
                .ok_or_else(|| bad("a latent task without `latent.checkpoint`".into()))?;
            Some(std::path::PathBuf::from(file))
        }
        other => return Err(bad(format!("task action `{other}`"))),
    };
    let latent = match &latent_checkpoint {
        Some(file) => Some(load_latent(file).map_err(|e| bad(format!("{}: {e}", file.display())))?),
        None => None,
    };
    let variant = match (latent.is_some(), lc.amp.is_some()) {
        (true, true) => Variant::Latent,
        (true, false) => Variant::LatentNoAmp,
        (false, false) => Variant::Raw,
        (false, true) => Variant::RawAmp,
    };
    let (policy, corner) = red_policy(model, boxing, &lc.ppo, variant, &latent, ck)?;
    Ok(BoxingPolicy {
        policy,
        variant,
        corner,
        latent_checkpoint,
    })
}

fn load_latent(path: &std::path::Path) -> Result<Arc<LatentModel>, JobError> {
    let m =
        LatentModel::load(&Checkpoint::load(path)?).map_err(|e| JobError::Config(e.to_string()))?;
    Ok(Arc::new(m))
}

/// Red's policy (networks shaped by `ppo`) loaded from `ck`, and its corner.
fn red_policy(
    model: &RobotModel,
    boxing: &BoxingConfig,
    ppo: &PpoConfig,
    variant: Variant,
    latent: &Option<Arc<LatentModel>>,
    ck: &Checkpoint,
) -> Result<(Policy, Corner), JobError> {
    let corner = red_corner(variant, latent)?;
    let probe = BoxingEnv::new(model, boxing.clone(), [corner.clone(), Corner::Standing], 0)
        .map_err(|e| JobError::Config(e.to_string()))?;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut policy = Policy::new(&ppo.net(), &probe.seats()[0], &mut rng);
    policy.load(ck)?;
    Ok((policy, corner))
}

/// `bouts` bouts between the corners (spawns from seeds `1_000_000 + k`,
/// no domain randomisation), each seat acting through its controller;
/// `record`: an MCAP of the first bout (both robots, per-step terms and
/// metrics, hits and the end as events).
pub fn evaluate_bouts(
    model: &RobotModel,
    config: &BoxingConfig,
    corners: [Corner; 2],
    controllers: [&mut dyn SeatController; 2],
    bouts: usize,
    record: Option<&std::path::Path>,
) -> Result<BoutEval, JobError> {
    let mut cfg = config.clone();
    cfg.arena.randomization.enabled = false;
    let [red, blue] = controllers;
    let mut tally = Tally::default();
    for k in 0..bouts {
        let seed = 1_000_000 + k as u64;
        let mut env = BoxingEnv::new(model, cfg.clone(), corners.clone(), seed)
            .map_err(|e| JobError::Config(e.to_string()))?;
        let mut rec = match record.filter(|_| k == 0) {
            Some(path) => Some(Recorder::create(path, model, &RobotVisual::bout_pair())?),
            None => None,
        };
        tally.add(&play_bout(&mut env, [&mut *red, &mut *blue], rec.as_mut())?);
        if let Some(rec) = rec {
            rec.finish()?;
        }
    }
    Ok(BoutEval {
        bouts,
        mean_bout_s: tally.mean_bout_s(),
        red: tally.seat(0),
        blue: tally.seat(1),
        ..BoutEval::default()
    })
}

/// The standing opponent: the standing corner, bound to a zero action.
pub fn standing_opponent(model: &RobotModel) -> (Corner, Box<dyn SeatController>) {
    (
        Corner::Standing,
        Box::new(ConstantAction(vec![0.0; model.num_joints()])),
    )
}

/// Running totals of a [`VecEnv`] of `versus_standing` envs, red's
/// ([`DIAGNOSTICS`]' `total_*` values summed over envs).
fn totals(env: &VecEnv) -> Vec<f64> {
    let first = DIAGNOSTICS
        .iter()
        .position(|n| n.starts_with("total_"))
        .expect("totals");
    let mut sum = vec![0.0; DIAGNOSTICS.len() - first];
    let mut d = Vec::new();
    for i in 0..env.num_lanes() {
        d.clear();
        env.env(i).diagnostics(0, &mut d);
        for (s, v) in sum.iter_mut().zip(&d[first..]) {
            *s += v;
        }
    }
    sum
}

fn total(name: &str, t: &[f64]) -> f64 {
    let first = DIAGNOSTICS
        .iter()
        .position(|n| n.starts_with("total_"))
        .expect("totals");
    let i = DIAGNOSTICS
        .iter()
        .position(|n| *n == name)
        .expect("a total")
        - first;
    t[i]
}

/// Trains `variant` until `minutes` pass or `max_env_steps` (whole iterations).
#[allow(clippy::too_many_arguments)]
pub fn train(
    model: &RobotModel,
    boxing: &BoxingConfig,
    config: &WarmupConfig,
    variant: Variant,
    latent: Option<Arc<LatentModel>>,
    opts: &WarmupOptions,
    mut progress: impl FnMut(WarmupProgress<'_>),
) -> Result<WarmupSummary, JobError> {
    config.validate()?;
    let start = Instant::now();
    let corner = red_corner(variant, &latent)?;
    let mut train_cfg = boxing.clone();
    train_cfg.arena.randomization.enabled = config.randomize;
    let ppo = &config.ppo;
    let envs = (0..ppo.num_envs)
        .map(|i| {
            let seed = striker_tasks::registry::env_seed(opts.seed, i);
            versus_standing(model, &train_cfg, corner.clone(), seed)
                .map(|e| Box::new(e) as Box<dyn Env>)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let vec = VecEnv::new(envs, ppo.env_threads);
    let extras = vec.seat().extras_dim;
    let mut trainer = Trainer::new(ppo.clone(), vec, opts.seed)?;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed ^ 0x0061_6d70);
    let mut amp = if variant.amp() {
        let shaper =
            AmpShaper::new(model, config.amp.clone(), &mut rng).map_err(JobError::Config)?;
        if shaper.dim() != extras {
            return Err(JobError::Config(format!(
                "the env reports {extras} extras, the discriminator reads {}",
                shaper.dim()
            )));
        }
        Some(shaper)
    } else {
        None
    };
    let ck_dir = opts.run_dir.join("checkpoints");
    std::fs::create_dir_all(&ck_dir).map_err(io(&ck_dir))?;
    let csv_path = opts.run_dir.join("train.csv");
    let mut csv = csv_file(
        &csv_path,
        false,
        "iteration,env_steps,wall_s,mean_return,hits_per_minute,falls_per_minute,bouts,wins,\
         style_reward,disc_accuracy,approx_kl,learning_rate,steps_per_s",
    )?;
    let eval_path = opts.run_dir.join("eval.csv");
    let mut eval_csv = csv_file(
        &eval_path,
        false,
        "iteration,env_steps,landing_rate,hits_per_minute,win_rate,fall_rate,base_stability,\
         engagement_rate,torque_smoothness,mean_bout_s",
    )?;
    let control_dt = boxing.arena.physics_dt * boxing.arena.decimation as f64;
    let evaluate = |t: &Trainer, csv: &mut dyn Write| -> Result<BoutEval, JobError> {
        let mut red = FrozenPolicy::new("training", t.ac.policy.clone());
        let (blue_corner, mut blue) = standing_opponent(model);
        let mut e = evaluate_bouts(
            model,
            boxing,
            [corner.clone(), blue_corner],
            [&mut red, blue.as_mut()],
            config.eval_bouts,
            None,
        )?;
        (e.iteration, e.env_steps) = (t.iteration, t.env_steps);
        let n = e.bouts as f64;
        let r = &e.red;
        writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{}",
            e.iteration,
            e.env_steps,
            r.landing_rate,
            r.hits_per_minute,
            r.wins as f64 / n,
            r.falls as f64 / n,
            r.base_stability,
            r.engagement_rate,
            r.torque_smoothness,
            e.mean_bout_s
        )
        .and_then(|_| csv.flush())
        .map_err(io(&eval_path))?;
        let json = opts.run_dir.join(format!("eval_{:06}.json", e.iteration));
        std::fs::write(&json, serde_json::to_string_pretty(&e).expect("plain data"))
            .map_err(io(&json))?;
        Ok(e)
    };
    let first_eval = evaluate(&trainer, &mut eval_csv)?;
    progress(WarmupProgress::Eval(&first_eval));
    let mut before = totals(trainer.env());
    let last_eval = loop {
        let mut shaped = ShapeLog::default();
        let log = trainer.iterate_shaped(&mut |ro, seg| {
            if let Some(a) = &mut amp {
                shaped = a.shape(&mut ro.rew, &seg.rewards, &ro.extras, &mut rng)?;
            }
            Ok(())
        })?;
        let now = totals(trainer.env());
        let delta: Vec<f64> = now.iter().zip(&before).map(|(a, b)| a - b).collect();
        before = now;
        let minutes = total("total_steps", &delta) * control_dt / 60.0;
        let w = WarmupLog {
            iteration: log.iteration,
            env_steps: log.env_steps,
            wall_s: start.elapsed().as_secs_f64(),
            mean_return: log.mean_return,
            hits_per_minute: total("total_hits", &delta) / minutes.max(1e-9),
            falls_per_minute: total("total_falls", &delta) / minutes.max(1e-9),
            bouts: total("total_bouts", &delta),
            wins: total("total_wins", &delta),
            style_reward: shaped.style_reward,
            disc_accuracy: shaped.disc_accuracy,
            approx_kl: log.approx_kl,
            learning_rate: log.learning_rate,
            steps_per_s: log.steps_per_s,
        };
        writeln!(
            csv,
            "{},{},{:.3},{},{},{},{},{},{},{},{},{},{}",
            w.iteration,
            w.env_steps,
            w.wall_s,
            w.mean_return,
            w.hits_per_minute,
            w.falls_per_minute,
            w.bouts,
            w.wins,
            w.style_reward,
            w.disc_accuracy,
            w.approx_kl,
            w.learning_rate,
            w.steps_per_s
        )
        .and_then(|_| csv.flush())
        .map_err(io(&csv_path))?;
        progress(WarmupProgress::Iteration(&w));
        let done = start.elapsed().as_secs_f64() >= opts.minutes * 60.0
            || opts.max_env_steps.is_some_and(|m| trainer.env_steps >= m);
        if done || trainer.iteration % opts.eval_every.max(1) == 0 {
            let e = evaluate(&trainer, &mut eval_csv)?;
            progress(WarmupProgress::Eval(&e));
            let disc = amp.as_ref().map(|a| &a.disc);
            save(&trainer, disc, variant, opts, &ck_dir)?;
            if done {
                break e;
            }
        }
    };
    Ok(WarmupSummary {
        run_dir: opts.run_dir.clone(),
        variant,
        iterations: trainer.iteration,
        env_steps: trainer.env_steps,
        wall_s: start.elapsed().as_secs_f64(),
        first_eval,
        last_eval,
    })
}

/// The checkpoint (and the curves, redrawn).
fn save(
    trainer: &Trainer,
    disc: Option<&Discriminator>,
    variant: Variant,
    opts: &WarmupOptions,
    dir: &std::path::Path,
) -> Result<(), JobError> {
    let mut ck = Checkpoint::new();
    trainer.ac.save(&mut ck);
    if let Some(d) = disc {
        d.save(&mut ck);
    }
    ck.set_metadata("warmup.variant", variant.name());
    if let (true, Some(src)) = (variant.latent(), &opts.latent_source) {
        ck.set_metadata("warmup.latent", src.clone());
    }
    ck.set_metadata("run.iteration", trainer.iteration.to_string());
    ck.set_metadata("run.env_steps", trainer.env_steps.to_string());
    write_checkpoint(&ck, dir, trainer.iteration)?;
    plot(&opts.run_dir)
}

/// Iterations the training curves' moving mean covers.
pub const CURVE_SMOOTHING: usize = 50;

/// The warmup's curves: per-iteration rates from training (moving means
/// over [`CURVE_SMOOTHING`] iterations) and the evaluations' figures.
const CHARTS: [Chart; 10] = [
    Chart::train("mean return (training, last 100 episodes)", 3, 1),
    Chart::train("approx. KL per update (training)", 10, CURVE_SMOOTHING),
    Chart::train("hits per minute (training)", 4, CURVE_SMOOTHING),
    Chart::train("falls per minute (training)", 5, CURVE_SMOOTHING),
    Chart::train("style reward (training)", 8, CURVE_SMOOTHING),
    Chart::train("discriminator accuracy (training)", 9, CURVE_SMOOTHING),
    Chart::eval("evaluation landing rate (eta_hit)", 2),
    Chart::eval("evaluation hits per minute", 3),
    Chart::eval("evaluation BOS", 6),
    Chart::eval("evaluation falls per bout", 5),
];

/// Redraws `curves.png` from the CSV files.
pub fn plot(dir: &std::path::Path) -> Result<(), JobError> {
    plot_run(dir, &CHARTS)
}

/// The curves of several runs (legend label, run folder) in one PNG: a
/// `striker train warmup` folder, or a `striker learner --task boxing`
/// one (its `updates.jsonl`: mean return, style reward and discriminator
/// accuracy per update; it has no evaluations).
pub fn plot_compared(
    runs: &[(String, &std::path::Path)],
    out: &std::path::Path,
) -> Result<(), JobError> {
    let runs = runs
        .iter()
        .map(|(label, dir)| {
            if dir.join("train.csv").is_file() {
                RunCurves::read(label.clone(), dir)
            } else {
                learner_curves(label.clone(), dir)
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    plot_runs(&runs, &CHARTS, out)
}

/// A learner run's `updates.jsonl` as rows of `train.csv`'s columns (the
/// columns it has no figure for are NaN).
fn learner_curves(label: String, dir: &std::path::Path) -> Result<RunCurves, JobError> {
    let path = dir.join("updates.jsonl");
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    let mut train = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let u: serde_json::Value = serde_json::from_str(line)
            .map_err(|e| JobError::Config(format!("{}:{}: {e}", path.display(), i + 1)))?;
        let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
        let (log, amp) = (&u["log"], &u["amp"]);
        let mut row = vec![f64::NAN; 13];
        row[0] = f(&u["version"]);
        row[1] = f(&log["env_steps"]);
        row[3] = f(&log["mean_return"]);
        row[8] = f(&amp["style_reward"]);
        row[9] = f(&amp["disc_accuracy"]);
        row[10] = f(&log["approx_kl"]);
        row[11] = f(&log["learning_rate"]);
        train.push(row);
    }
    Ok(RunCurves {
        label,
        train,
        eval: Vec::new(),
    })
}
