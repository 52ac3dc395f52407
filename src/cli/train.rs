//! `striker train cartpole|pendulum|tracker` and `striker eval tracker`.

use crate::config::Config;
use anyhow::{Context, Result};
use clap::Subcommand;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use striker_learner::classic::{preset, train_classic};
use striker_learner::tracker::{self, Progress, TrainOptions};
use striker_sim::motion::{BuiltinSplit, MotionLibrary};
use striker_sim::robot::{RobotModel, g1};
use striker_tasks::Classic;

#[derive(Subcommand, Debug)]
pub enum TrainCmd {
    /// PPO on CartPole-v1 (Gymnasium's dynamics); prints the curve and a 100-episode evaluation.
    /// With --actors: the learner here, N actor processes over iceoryx2.
    Cartpole {
        #[arg(long, default_value_t = 200_000)]
        steps: u64,
        #[command(flatten)]
        distributed: Distributed,
        #[arg(long)]
        json: bool,
    },
    /// PPO on Pendulum-v1. With --actors: the learner here, N actor processes over iceoryx2.
    Pendulum {
        #[arg(long, default_value_t = 1_000_000)]
        steps: u64,
        #[command(flatten)]
        distributed: Distributed,
        #[arg(long)]
        json: bool,
    },
    /// Stage I: PPO tracking motion clips on the G1; writes a run folder.
    Tracker {
        /// `builtin` (the clips `tracker.train_clips` names: by default the
        /// training split, without the held-out clips), a LAFAN-style G1
        /// CSV, or a folder of them.
        #[arg(long, default_value = "builtin")]
        motions: String,
        /// Train and evaluate on clips of this length, each clip followed by
        /// the next that continues it (`MotionLibrary::chained`), e.g. 10 s
        /// sequences of the short built-in clips.
        #[arg(long)]
        clip_seconds: Option<f64>,
        /// Wall-clock budget.
        #[arg(long, default_value_t = 60.0)]
        minutes: f64,
        /// Stop after this many environment steps, if sooner.
        #[arg(long)]
        max_steps: Option<u64>,
        /// Run folder (default runs/tracker-SEED).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue the run in `--out` from its latest checkpoint.
        #[arg(long)]
        resume: bool,
        /// Iterations between evaluations and checkpoints.
        #[arg(long, default_value_t = 50)]
        eval_every: usize,
        #[arg(long)]
        json: bool,
    },
    /// Stage II: online DAgger of a trained tracker into the latent model
    /// (encoder, decoder, prior on the unit hypersphere); writes a run folder.
    Distill {
        #[command(flatten)]
        args: super::distill::DistillArgs,
    },
    /// Stage IIIa: PPO of the red corner against the standing opponent
    /// (latent residual or raw actions, with or without the AMP style
    /// reward); writes a run folder.
    Warmup {
        #[command(flatten)]
        args: super::warmup::WarmupArgs,
    },
    /// Stage IIIb's test game: LS-NFSP, naive and fictitious self-play on
    /// the circle game (a continuous rock-paper-scissors with a known
    /// answer), each agent's exploitability over the iterations; writes
    /// `curves.json` and `exploitability.png` into the run folder.
    Circle {
        #[arg(long, default_value_t = 8000)]
        iterations: usize,
        /// NFSP's anticipatory parameter η.
        #[arg(long, default_value_t = 0.1)]
        eta: f64,
        /// Run folder (default runs/circle-SEED).
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Copies a tracker or distillation run's `config.toml`, `clips.json`
    /// and latest networks (without optimiser states) into a folder that
    /// the commands read like the run, e.g. `models/tracker`.
    Pack {
        run: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
}

/// `striker train cartpole|pendulum --actors N`: all-in-one on this host.
#[derive(clap::Args, Debug)]
pub struct Distributed {
    /// Run the learner here and N `striker actor` processes over iceoryx2
    /// (supervised: restarted when they die); stops at the target return
    /// or after --steps samples.
    #[arg(long, value_name = "N")]
    pub actors: Option<usize>,
    /// iceoryx2 service prefix (default `train-<pid>`, unique per run).
    #[arg(long, requires = "actors")]
    pub prefix: Option<String>,
    /// Run folder (default `learner.run_dir`).
    #[arg(long, requires = "actors")]
    pub run_dir: Option<PathBuf>,
}

impl TrainCmd {
    /// The task of an all-in-one distributed run, if this is one.
    pub fn distributed_task(&self) -> Option<&'static str> {
        match self {
            TrainCmd::Cartpole { distributed, .. } if distributed.actors.is_some() => {
                Some("cartpole")
            }
            TrainCmd::Pendulum { distributed, .. } if distributed.actors.is_some() => {
                Some("pendulum")
            }
            _ => None,
        }
    }
}

#[derive(Subcommand, Debug)]
pub enum EvalCmd {
    /// A tracker run's latest checkpoint beside the zero-action baseline:
    /// fall rate, completed fraction, MPKPE before the fall and with falls
    /// counted, per clip and per set (train / held-out / given), on windows
    /// from t = 0 and from seeded random start times (`[tracker.eval]`).
    Tracker {
        run: PathBuf,
        /// `builtin`: the training and the held-out split of the built-in
        /// clips, reported apart; a LAFAN-style G1 CSV or a folder of them:
        /// "given" clips (with mirrors).
        #[arg(long, default_value = "builtin")]
        motions: String,
        /// Evaluate on clips of this length, each clip followed by the next
        /// of its set that continues it (`MotionLibrary::chained`), e.g. 10 s
        /// sequences of the short built-in clips; without it, each clip as it is.
        #[arg(long)]
        seconds: Option<f64>,
        /// Random-start windows per clip besides t = 0 (`tracker.eval.random_windows`).
        #[arg(long)]
        windows: Option<usize>,
        /// Longest window, s (`tracker.eval.window_s`).
        #[arg(long)]
        window_s: Option<f64>,
        #[arg(long)]
        json: bool,
    },
    /// A distillation run beside its teacher on the same windows, and the
    /// thesis check: random latent strategies through the decoder against
    /// random joint targets.
    Distill {
        #[command(flatten)]
        args: super::distill::EvalDistillArgs,
    },
    /// Bouts of a warmup policy (red) against the standing opponent, the
    /// scripted boxer or another frozen policy: per corner win / draw /
    /// loss, hits per minute, η_hit, ER, BOS, TS_τ, falls; an MCAP of the
    /// first bout with `--record`.
    Bout {
        #[command(flatten)]
        args: super::warmup::EvalBoutArgs,
    },
    /// Warmup runs' curves in one PNG, one line per run (labelled by its
    /// folder name): training hits, falls, style reward and discriminator
    /// accuracy (moving means), evaluation η_hit, hits, BOS and falls.
    WarmupCurves {
        /// Warmup run folders.
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
}

/// The motion library named on the command line; `builtin` is the part
/// `split` of the built-in set.
pub fn library(spec: &str, model: &RobotModel, split: BuiltinSplit) -> Result<MotionLibrary> {
    Ok(striker_tasks::registry::load_library(
        spec, split, None, model,
    )?)
}

pub(super) fn bar(len: u64, unit: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:30}}] {{pos}}/{{len}} {unit} {{msg}}"
        ))
        .expect("valid template"),
    );
    pb
}

pub fn run(cmd: TrainCmd, config: Config, g: &super::Globals) -> Result<()> {
    let seed = g.seed.unwrap_or(0);
    let task = cmd.distributed_task();
    match cmd {
        TrainCmd::Cartpole {
            steps,
            distributed,
            json,
        }
        | TrainCmd::Pendulum {
            steps,
            distributed,
            json,
        } if task.is_some() => {
            let opts = super::local::LocalRun {
                task: task.expect("checked"),
                actors: distributed.actors.expect("a distributed run"),
                steps,
                prefix: distributed.prefix,
                run_dir: distributed.run_dir,
                json,
            };
            super::local::run(opts, config, g)
        }
        TrainCmd::Distill { args } => super::distill::train(args, &g.overrides, seed),
        TrainCmd::Warmup { args } => super::warmup::train(args, config, seed),
        TrainCmd::Pack { run, out } => super::distill::pack(&run, &out),
        TrainCmd::Circle {
            iterations,
            eta,
            out,
            json,
        } => circle(iterations, eta, seed, out, json),
        TrainCmd::Cartpole { steps, json, .. } => classic(Classic::CartPole, steps, seed, json),
        TrainCmd::Pendulum { steps, json, .. } => classic(Classic::Pendulum, steps, seed, json),
        TrainCmd::Tracker {
            motions,
            clip_seconds,
            minutes,
            max_steps,
            out,
            resume,
            eval_every,
            json,
        } => {
            let model = g1();
            let run_dir = out.unwrap_or_else(|| PathBuf::from(format!("runs/tracker-{seed}")));
            std::fs::create_dir_all(&run_dir)
                .with_context(|| format!("creating {}", run_dir.display()))?;
            let cfg_path = run_dir.join("config.toml");
            let config = if resume {
                crate::config::load(Some(&cfg_path), &[])
                    .with_context(|| format!("--resume reads {}", cfg_path.display()))?
            } else {
                std::fs::write(&cfg_path, toml::to_string(&config)?)
                    .with_context(|| format!("writing {}", cfg_path.display()))?;
                config
            };
            let mut lib = library(&motions, &model, config.tracker.train_clips)?;
            if let Some(s) = clip_seconds {
                lib = lib.chained(s)?;
            }
            let opts = TrainOptions {
                run_dir,
                minutes,
                seed,
                eval_every,
                resume,
                max_env_steps: max_steps,
            };
            let pb = bar((minutes * 60.0) as u64, "s");
            let start = std::time::Instant::now();
            let summary = tracker::train(
                &model,
                lib,
                &config.tracker_config(),
                &config.ppo,
                &opts,
                |p| match p {
                    Progress::Iteration(l) => {
                        pb.set_position(start.elapsed().as_secs());
                        pb.set_message(format!(
                            "it {} | {} steps | return {:.1} | len {:.0} | {:.0} steps/s",
                            l.iteration,
                            l.env_steps,
                            l.mean_return,
                            l.mean_episode_length,
                            l.steps_per_s
                        ));
                    }
                    Progress::Eval(e) => super::say(&pb, eval_line(e)),
                },
            )?;
            pb.finish_and_clear();
            if json {
                return super::print_json(&summary);
            }
            println!(
                "{} iterations, {} env steps in {:.0} s ({:.0} steps/s); MPKPE {:.1} -> {:.1} mm, fall rate {:.2} -> {:.2}; run folder {}",
                summary.iterations,
                summary.env_steps,
                summary.wall_s,
                summary.steps_per_s,
                summary.first_eval.mean_mpkpe_mm,
                summary.last_eval.mean_mpkpe_mm,
                summary.first_eval.fall_rate,
                summary.last_eval.fall_rate,
                summary.run_dir.display()
            );
            Ok(())
        }
    }
}

/// A training-time evaluation as the progress bar prints it.
pub(super) fn eval_line(e: &tracker::EvalSummary) -> String {
    format!(
        "eval @ {} steps: MPKPE {:.1} mm, fall rate {:.2}, episode {:.2} s",
        e.env_steps, e.mean_mpkpe_mm, e.fall_rate, e.mean_episode_s
    )
}

fn classic(task: Classic, steps: u64, seed: u64, json: bool) -> Result<()> {
    let config = preset(task);
    let pb = bar(steps, "steps");
    let (report, _) = train_classic(task, config, steps, seed, |l| {
        pb.set_position(l.env_steps.min(steps));
        pb.set_message(format!("return {:.1}", l.mean_return));
    })?;
    pb.finish_and_clear();
    if json {
        return super::print_json(&report);
    }
    for l in &report.curve {
        println!(
            "iteration {:4}  steps {:8}  return {:8.1}  length {:6.1}  kl {:.4}  clipfrac {:.3}  ev {:.3}",
            l.iteration,
            l.env_steps,
            l.mean_return,
            l.mean_episode_length,
            l.approx_kl,
            l.clipfrac,
            l.explained_variance
        );
    }
    println!(
        "{:?}: {} steps in {:.1} s; evaluation over {} episodes: mean return {:.1} ± {:.1}",
        task,
        report.env_steps,
        report.wall_s,
        report.eval.episodes,
        report.eval.mean_return,
        report.eval.std_return
    );
    Ok(())
}

/// `overrides` (`--set`, `--engine`) apply on top of the run's own
/// `config.toml`, e.g. to evaluate a policy on the other engine.
pub fn eval(cmd: EvalCmd, config: Config, overrides: &[String]) -> Result<()> {
    let (run, motions, seconds, windows, window_s, json) = match cmd {
        EvalCmd::Distill { args } => return super::distill::eval(args, config, overrides),
        EvalCmd::Bout { args } => return super::warmup::eval_bout(args, overrides),
        EvalCmd::WarmupCurves { runs, out } => return super::warmup::curves(&runs, &out),
        EvalCmd::Tracker {
            run,
            motions,
            seconds,
            windows,
            window_s,
            json,
        } => (run, motions, seconds, windows, window_s, json),
    };
    let model = g1();
    let cfg_path = run.join("config.toml");
    let mut config = if cfg_path.is_file() {
        crate::config::load(Some(&cfg_path), overrides)?
    } else {
        config
    };
    if let Some(n) = windows {
        config.tracker.eval.random_windows = n;
    }
    if let Some(s) = window_s {
        config.tracker.eval.window_s = s;
    }
    config.tracker.validate()?;
    let sets = eval_sets(&model, &motions, seconds)?;
    let e = tracker::evaluate_run(&model, &sets, &config.tracker_config(), &config.ppo, &run)?;
    if json {
        return super::print_json(&e);
    }
    print!("{}", e.report.table());
    println!(
        "checkpoint at iteration {}, {} env steps",
        e.iteration, e.env_steps
    );
    Ok(())
}

/// The labelled clip sets of `striker eval`: `builtin` = the training and
/// the held-out split, else the given clips; chained to `seconds` if given.
pub fn eval_sets(
    model: &RobotModel,
    motions: &str,
    seconds: Option<f64>,
) -> Result<Vec<(striker_tasks::tracker::ClipSet, MotionLibrary)>> {
    let mut sets = if motions == "builtin" {
        vec![
            (
                striker_tasks::tracker::ClipSet::Train,
                MotionLibrary::builtin_split(model, BuiltinSplit::Train),
            ),
            (
                striker_tasks::tracker::ClipSet::HeldOut,
                MotionLibrary::builtin_split(model, BuiltinSplit::HeldOut),
            ),
        ]
    } else {
        vec![(
            striker_tasks::tracker::ClipSet::Given,
            library(motions, model, BuiltinSplit::All)?,
        )]
    };
    if let Some(s) = seconds {
        for (_, lib) in &mut sets {
            *lib = lib.chained(s)?;
        }
    }
    Ok(sets)
}

/// `striker train circle`: both self-plays on the test game, curves out.
fn circle(iterations: usize, eta: f64, seed: u64, out: Option<PathBuf>, json: bool) -> Result<()> {
    use striker_learner::nfsp::{CircleRun, Method, train_circle};
    use striker_learner::plot::{Line, Series, curves_png};
    if iterations == 0 || !(0.0..=1.0).contains(&eta) {
        anyhow::bail!("--iterations must be at least 1 and --eta in [0, 1]");
    }
    let dir = out.unwrap_or_else(|| PathBuf::from(format!("runs/circle-{seed}")));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut runs = Vec::new();
    for method in [Method::LsNfsp, Method::NaiveSp, Method::FictitiousSp] {
        let pb = bar(iterations as u64, "iterations");
        pb.set_message(format!("{method:?}"));
        let run = CircleRun {
            method,
            iterations,
            eta,
            seed,
            ..CircleRun::default()
        };
        let r = train_circle(&run, |p| pb.set_position(p.iteration as u64))?;
        pb.finish_and_clear();
        runs.push((method, r.points));
    }
    let line = |label: &str,
                pts: &[striker_learner::nfsp::CirclePoint],
                f: &dyn Fn(&striker_learner::nfsp::CirclePoint) -> f64| Line {
        label: label.into(),
        points: pts.iter().map(|p| (p.iteration as f64, f(p))).collect(),
    };
    let (nfsp, naive, fsp) = (&runs[0].1, &runs[1].1, &runs[2].1);
    let mean2 = |v: [f64; 2]| (v[0] + v[1]) / 2.0;
    let charts = [
        Series {
            title: "exploitability (what a best response earns)",
            lines: vec![
                line("LS-NFSP average policies", nfsp, &|p| mean2(p.avg)),
                line("LS-NFSP best responses", nfsp, &|p| mean2(p.br)),
                line("naive SP latest policies", naive, &|p| mean2(p.br)),
                line("fictitious SP snapshot mixtures", fsp, &|p| mean2(p.avg)),
            ],
        },
        Series {
            title: "red's best response: its move (rad)",
            lines: vec![
                line("LS-NFSP", nfsp, &|p| p.br_angle),
                line("naive SP", naive, &|p| p.br_angle),
                line("fictitious SP", fsp, &|p| p.br_angle),
            ],
        },
    ];
    let png = dir.join("exploitability.png");
    curves_png(&png, "iteration", &charts, 2)
        .map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))?;
    let report = serde_json::json!({
        "seed": seed, "eta": eta, "iterations": iterations,
        "ls_nfsp": nfsp, "naive_sp": naive, "fictitious_sp": fsp,
    });
    std::fs::write(
        dir.join("curves.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    if json {
        return super::print_json(&report);
    }
    let tail = |pts: &[striker_learner::nfsp::CirclePoint],
                f: &dyn Fn(&striker_learner::nfsp::CirclePoint) -> f64| {
        let t = &pts[pts.len() * 3 / 4..];
        t.iter().map(f).sum::<f64>() / t.len() as f64
    };
    println!(
        "exploitability over the last quarter: LS-NFSP averages {:.3} (best responses {:.3}), naive SP latest {:.3}, fictitious SP snapshot mixtures {:.3}; curves in {}",
        tail(nfsp, &|p| mean2(p.avg)),
        tail(nfsp, &|p| mean2(p.br)),
        tail(naive, &|p| mean2(p.br)),
        tail(fsp, &|p| mean2(p.avg)),
        png.display()
    );
    Ok(())
}
