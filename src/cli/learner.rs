//! `striker learner`: the learner service on Zenoh (listening) and/or
//! iceoryx2, and [`serve`], the part `striker train --actors` shares:
//! status.json every second, a progress line, report.json at the end.
//!
//! The run folder (`--run-dir`, default `learner.run_dir`):
//!
//! | file | written |
//! |---|---|
//! | `config.toml` | at start: the effective configuration |
//! | `status.json` | every second and on each phase change: the `StatusReport` |
//! | `updates.jsonl` | one line per update (the learner library) |
//! | `checkpoints/latest.safetensors` | every `checkpoint_every` updates and at the stop |
//! | `report.json` | at exit: the `LearnerReport` (keys in `learner::service::run`'s doc) |

use super::transports::{self, SecurityArgs};
use crate::config::Config;
use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;
use striker_learner::service::{
    LearnerReport, LearnerServiceConfig, Phase, StatusBoard, StatusReport,
};
use striker_proto::Shutdown;
use striker_proto::transport::Transport;

/// How often status.json and the progress line are refreshed.
const STATUS_PERIOD: Duration = Duration::from_secs(1);

#[derive(Args, Debug)]
pub struct LearnerArgs {
    /// Zenoh endpoint to listen on (peer mode), e.g. `tcp/0.0.0.0:7447`
    /// or `tls/0.0.0.0:7447`; repeatable. Default: none (iceoryx2 only).
    #[arg(long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Serve iceoryx2 (same-host actors) too; on by default without --listen.
    #[arg(long)]
    pub iceoryx2: bool,
    /// iceoryx2 service prefix and Zenoh key prefix (default "striker").
    #[arg(long)]
    pub prefix: Option<String>,
    /// Run folder (default `learner.run_dir`).
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Continue from RUN_DIR/checkpoints/latest.safetensors.
    #[arg(long)]
    pub resume: bool,
    /// Start the networks from this checkpoint at version 0
    /// (`learner.init`), e.g. the warmup policy for self-play:
    /// `models/warmup-latent/checkpoints/latest.safetensors`.
    #[arg(long, conflicts_with = "resume")]
    pub init: Option<PathBuf>,
    /// The task (`learner.task`); [learner.ppo] starts from its preset.
    /// `distill` trains the latent model by online DAgger of `--teacher`
    /// ([learner.distill]); its actors run the teacher.
    #[arg(long, value_parser = ["cartpole", "pendulum", "duel", "tracker", "distill", "boxing", "circle"])]
    pub task: Option<String>,
    /// For `--task distill`: the teacher, a `striker train tracker` run
    /// folder or model (its `config.toml` and latest checkpoint), e.g.
    /// `models/tracker`. The checkpoint's path goes into the task spec as
    /// given: every actor host needs the same file there (its digest is
    /// checked).
    #[arg(long)]
    pub teacher: Option<PathBuf>,
    /// For `--task boxing`: red acts in the latent space of this Stage II
    /// run folder or model (e.g. `models/latent-d32`; its checkpoint's path
    /// goes into the task spec as given) instead of with 29 PD targets.
    #[arg(long)]
    pub latent: Option<PathBuf>,
    /// For `--task boxing` (`standing`, `idle`, `league`) and `--task
    /// circle` (`league`, `uniform`): blue's player; `league`: the
    /// opponents a self-play league server assigns (`striker actor
    /// --league`).
    #[arg(long)]
    pub opponent: Option<String>,
    /// The tracker's clips (`learner.task_config.motions`): `builtin`, a
    /// LAFAN-style G1 CSV or a folder of them.
    #[arg(long)]
    pub motions: Option<String>,
    /// The tracker's clips chained to this length (`learner.task_config.clip_seconds`).
    #[arg(long)]
    pub clip_seconds: Option<f64>,
    /// Stop after this many updates (`learner.max_updates`).
    #[arg(long)]
    pub max_updates: Option<u64>,
    /// Stop once the mean return of the last 100 episodes reaches this.
    #[arg(long, allow_negative_numbers = true)]
    pub target_return: Option<f64>,
    /// Checkpoint every this many updates (`learner.checkpoint_every`).
    #[arg(long)]
    pub checkpoint_every: Option<u64>,
    #[command(flatten)]
    pub security: SecurityArgs,
    /// Zenoh access control for actor ids 0..N (users `actor-<id>`, each
    /// publishing on its own keys only); needs --users-file.
    #[arg(long, value_name = "N")]
    pub acl_actors: Option<u32>,
    /// Print report.json on stdout at the end (and no progress line).
    #[arg(long)]
    pub json: bool,
    /// Print the effective configuration and exit.
    #[arg(long)]
    pub dry_run: bool,
}

/// What `--dry-run` prints.
#[derive(Serialize)]
struct Effective<'a> {
    transports: Vec<&'static str>,
    learner: &'a LearnerServiceConfig,
    transport: &'a striker_proto::transport::TransportConfig,
}

pub fn run(args: LearnerArgs, mut config: Config, seed: Option<u64>) -> Result<()> {
    let lc = &mut config.learner;
    if let Some(d) = &args.run_dir {
        lc.run_dir = d.clone();
    }
    lc.resume |= args.resume;
    if let Some(f) = &args.init {
        lc.init = Some(f.clone());
    }
    if let Some(n) = args.max_updates {
        lc.max_updates = n;
    }
    if args.target_return.is_some() {
        lc.target_return = args.target_return;
    }
    if let Some(n) = args.checkpoint_every {
        lc.checkpoint_every = n;
    }
    if let Some(s) = seed {
        lc.seed = s;
    }
    // The task's spec: `[tracker]` on `[arena]`, the engine of `--engine`.
    let tracker = toml::Value::try_from(config.tracker_config())?;
    let lc = &mut config.learner;
    lc.engine = config.arena.engine;
    if lc.task == "tracker" {
        let tc = &mut lc.task_config;
        tc.entry("tracker").or_insert(tracker);
        if let Some(m) = &args.motions {
            tc.insert("motions".into(), m.clone().into());
        }
        if let Some(s) = args.clip_seconds {
            tc.insert("clip_seconds".into(), s.into());
        }
    } else if lc.task == "distill" {
        let Some(dir) = &args.teacher else {
            bail!("--task distill needs --teacher RUN (a tracker run folder or model)");
        };
        let cfg_path = dir.join("config.toml");
        let teacher = crate::config::load(Some(&cfg_path), &[]).with_context(|| {
            format!("teacher {}: reading {}", dir.display(), cfg_path.display())
        })?;
        let tracking = distill_tracking(&teacher, &args, config.arena.engine)?;
        let lc = &mut config.learner;
        lc.task_config.insert("tracking".into(), tracking.into());
        lc.task_config
            .insert("teacher".into(), teacher_ref(dir, &teacher)?.into());
    } else if lc.task == "boxing" {
        // The bout of `[boxing]` on `[arena]`, randomised as the local
        // warmup trains (`warmup.randomize`).
        let mut boxing = config.boxing_config();
        boxing.arena.randomization.enabled = config.warmup.randomize;
        let lc = &mut config.learner;
        let tc = &mut lc.task_config;
        tc.entry("boxing").or_insert(toml::Value::try_from(boxing)?);
        if let Some(dir) = &args.latent {
            let path = striker_learner::tracker::latest_checkpoint(dir)?;
            let r = striker_tasks::registry::ModelRef {
                checkpoint: path.display().to_string(),
                digest: None,
            };
            tc.insert("action".into(), "latent".into());
            tc.insert("latent".into(), toml::Table::try_from(r)?.into());
        }
        if let Some(o) = &args.opponent {
            tc.insert("opponent".into(), o.clone().into());
        }
    } else if lc.task == "circle" {
        if let Some(o) = &args.opponent {
            lc.task_config.insert("opponent".into(), o.clone().into());
        }
    } else if args.motions.is_some() || args.clip_seconds.is_some() {
        bail!(
            "--motions and --clip-seconds are tracker settings (the task is `{}`)",
            lc.task
        );
    }
    if args.latent.is_some() && config.learner.task != "boxing" {
        bail!(
            "--latent is a setting of --task boxing (the task is `{}`)",
            config.learner.task
        );
    }
    if args.teacher.is_some() && config.learner.task != "distill" {
        bail!("--teacher is for --task distill");
    }
    let plan = transports::learner_plan(&mut config, &args)?;
    config.validate()?;
    if args.dry_run {
        let e = Effective {
            transports: plan.names(),
            learner: &config.learner,
            transport: &config.transport,
        };
        print!("{}", toml::to_string(&e)?);
        return Ok(());
    }
    let shutdown = Shutdown::new();
    crate::signals::stop_on_signals(&shutdown, "striker learner")?;
    let run_dir = config.learner.run_dir.clone();
    prepare_run_dir(&run_dir, &config)?;
    let board = StatusBoard::new();
    let opened = plan.open(&config, &board)?;
    let report = serve(Serve {
        config: config.learner.clone(),
        transports: opened.transports.clone(),
        shutdown,
        board,
        bar: progress_bar(args.json),
        on_stop_training: None,
    })?;
    drop(opened);
    let value = serde_json::to_value(&report)?;
    finish(&run_dir, &value, &report, args.json)
}

/// The `tracking` table of a `distill` spec: the teacher's `[tracker]` on
/// its `[arena]`, on this run's engine, with the clips of `--motions` /
/// `--clip-seconds` (default: the built-in clips the teacher's
/// `tracker.train_clips` names).
fn distill_tracking(
    teacher: &Config,
    args: &LearnerArgs,
    engine: striker_sim::arena::EngineKind,
) -> Result<toml::Table> {
    let mut tracker = teacher.tracker_config();
    tracker.arena.engine = engine;
    let mut t = toml::Table::new();
    t.insert("tracker".into(), toml::Value::try_from(tracker)?);
    if let Some(m) = &args.motions {
        t.insert("motions".into(), m.clone().into());
    }
    if let Some(s) = args.clip_seconds {
        t.insert("clip_seconds".into(), s.into());
    }
    Ok(t)
}

/// The `teacher` table of a `distill` spec: the run's latest checkpoint
/// and its `[ppo]` network widths (`teacher`: the run's configuration).
fn teacher_ref(dir: &Path, teacher: &Config) -> Result<toml::Table> {
    let path = striker_learner::tracker::latest_checkpoint(dir)?;
    let p = &teacher.ppo;
    let r = striker_tasks::registry::TeacherRef {
        checkpoint: path.display().to_string(),
        digest: None,
        actor_hidden: p.actor_hidden.clone(),
        critic_hidden: p.critic_hidden.clone(),
        activation: p.activation.clone(),
        normalize_observations: p.normalize_observations,
    };
    Ok(toml::Table::try_from(r)?)
}

/// Creates the run folder and writes the effective configuration.
pub fn prepare_run_dir(run_dir: &Path, config: &Config) -> Result<()> {
    std::fs::create_dir_all(run_dir).with_context(|| format!("creating {}", run_dir.display()))?;
    let path = run_dir.join("config.toml");
    std::fs::write(&path, toml::to_string(config)?)
        .with_context(|| format!("writing {}", path.display()))
}

/// Writes report.json, then prints it (`json`) or a summary.
pub fn finish(
    run_dir: &Path,
    value: &serde_json::Value,
    r: &LearnerReport,
    json: bool,
) -> Result<()> {
    let path = run_dir.join("report.json");
    let tmp = run_dir.join("report.json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(value)?)
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
    if json {
        return super::print_json(value);
    }
    let a = &r.accounting;
    println!(
        "{}: stopped ({:?}) after {} updates (policy version {}), {} samples in {:.1} s; mean return {:.1}",
        r.task, r.stop, r.updates, r.version, r.env_steps, r.wall_s, r.mean_return
    );
    if let Some(e) = &r.final_eval {
        println!(
            "final evaluation over {} episodes: mean return {:.1} ± {:.1} (min {:.1})",
            e.episodes, e.mean_return, e.std_return, e.min_return
        );
    }
    println!(
        "lag min/mean/max {}/{:.2}/{}; chunks sent (the actors' counts) {} = applied {} + pending {} + rejected {} + unaccounted {} - unannounced {} ({})",
        r.lag.min,
        r.lag.mean,
        r.lag.max,
        a.sent,
        a.applied,
        a.pending,
        a.rejected,
        a.unaccounted,
        a.unannounced,
        match &r.identity_error {
            None => "identity holds".to_string(),
            Some(e) => format!("IDENTITY FAILS: {e}"),
        }
    );
    println!("report: {}", path.display());
    Ok(())
}

/// A learner run and its reporting.
pub struct Serve {
    pub config: LearnerServiceConfig,
    pub transports: Vec<Arc<dyn Transport>>,
    pub shutdown: Shutdown,
    pub board: StatusBoard,
    /// The progress line ([`progress_bar`]).
    pub bar: ProgressBar,
    /// Called once when training stops (phase draining or later), e.g. to
    /// stop supervised actors so that the drain sees their goodbyes.
    pub on_stop_training: Option<Box<dyn FnOnce() + Send>>,
}

/// Runs the learner with a monitor thread that rewrites
/// RUN_DIR/status.json and the progress line every second.
pub fn serve(s: Serve) -> Result<LearnerReport> {
    let status_path = s.config.run_dir.join("status.json");
    let bar = s.bar;
    let done = Shutdown::new();
    let monitor = {
        let (board, done, bar) = (s.board.clone(), done.clone(), bar.clone());
        let mut on_stop = s.on_stop_training;
        let path = status_path.clone();
        std::thread::Builder::new()
            .name("monitor".into())
            .spawn(move || {
                let mut seen = Phase::Starting;
                loop {
                    board.wait_until(STATUS_PERIOD, |r| r.phase != seen);
                    let r = board.get();
                    seen = r.phase;
                    let stopped = !matches!(r.phase, Phase::Starting | Phase::Training);
                    if stopped && let Some(f) = on_stop.take() {
                        f();
                    }
                    if let Err(e) = r.write_json(&path) {
                        super::say(&bar, format!("warning: {}: {e}", path.display()));
                    }
                    bar.set_message(progress_line(&r));
                    if r.phase == Phase::Done || done.is_triggered() {
                        return on_stop;
                    }
                }
            })?
    };
    let result = striker_learner::service::run(s.config, s.transports, &s.shutdown, &s.board);
    done.trigger();
    let on_stop = monitor.join().expect("the monitor thread does not panic");
    // A learner that failed before draining still stops its actors.
    if let Some(f) = on_stop {
        f();
    }
    bar.finish_and_clear();
    s.board
        .get()
        .write_json(&status_path)
        .with_context(|| format!("writing {}", status_path.display()))?;
    Ok(result?)
}

/// A spinner with the status line (hidden with `json`, and by indicatif
/// when stderr is not a terminal).
pub fn progress_bar(json: bool) -> ProgressBar {
    if json {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner();
    pb.set_style(
        ProgressStyle::with_template("{elapsed_precise} {spinner} {msg}").expect("valid template"),
    );
    pb.enable_steady_tick(Duration::from_millis(200));
    pb
}

/// One line for humans: phase, version, return, rates, actors, lag, rejects.
pub fn progress_line(r: &StatusReport) -> String {
    let live = r
        .actors
        .iter()
        .filter(|a| !a.superseded && !a.finished)
        .count();
    format!(
        "{:?} | v{} | return {} ({} ep) | {:.0} samples/s | actors {} | lag {}/{:.2}/{} | rejected {}",
        r.phase,
        r.policy_version,
        r.mean_return.map_or("-".into(), |m| format!("{m:.1}")),
        r.episodes_in_window,
        r.samples_per_s,
        live,
        r.lag.min,
        r.lag.mean,
        r.lag.max,
        r.counters.rejected.total()
    )
}
