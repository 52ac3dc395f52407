//! `striker export onnx` (a trained tracker or boxer as one ONNX file)
//! and `striker deploy run|fake-g1|bench` (the 50 Hz runtime on the
//! simulated robot or on the G1 over DDS; a fake G1 process; the policy's
//! forward pass timed in ours and tract).

use crate::config::Config;
use anyhow::{Context, Result, bail};
use clap::Subcommand;
use serde::Serialize;
use std::path::{Path, PathBuf};
use striker_deploy::meta::Provenance;
use striker_deploy::runtime::{Observer, Runtime, RuntimeReport, SimRobot, SimStats, Task, Timing};
use striker_deploy::tract::TractPolicy;
use striker_deploy::{DeployPolicy, DeployWorkspace, PolicyKind, export};
use striker_league::store::file_sha256;
use striker_learner::tracker::{latest_checkpoint, load_policy};
use striker_learner::warmup::load_boxing_policy;
use striker_nn::Checkpoint;
use striker_sim::arena::ArenaConfig;
use striker_sim::motion::MotionLibrary;
use striker_sim::robot::g1;
use striker_tasks::Env;
use striker_tasks::tracker::TrackerEnv;

#[derive(Subcommand, Debug)]
pub enum ExportCmd {
    /// A trained tracker or boxer (a run folder or models/NAME) as one ONNX
    /// file: normaliser, networks (a latent boxer's residual policy, prior
    /// and decoder composed), action clip, scale and offset, and metadata
    /// (layouts, joint order, dt, PD gains, provenance).
    Onnx {
        run: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// A checkpoint of the run other than its latest.
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// Also write check samples here (JSON): random observations and
        /// ones the runtime recorded on the simulated robot, with our
        /// forward pass's outputs (`deploy/check_onnx.py` runs them
        /// through onnxruntime); tract's agreement is printed.
        #[arg(long)]
        samples: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand, Debug)]
pub enum DeployCmd {
    /// The runtime on a robot (`sim`: the arena's G1 on `--engine`): soft
    /// start, watchdog, command envelope, deadline monitoring. A tracker
    /// tracks each of `--clips` in turn (a fresh robot each); a boxer
    /// faces a standing opponent.
    Run {
        model: PathBuf,
        /// `sim` (the arena's G1 on `--engine`) or `g1` (Unitree's
        /// `rt/lowstate` / `rt/lowcmd` over DDS on `--domain`, the root's
        /// position from `striker/mocap/ego`, a boxer's opponent from
        /// `striker/mocap/opponent`).
        #[arg(long, default_value = "sim", value_parser = ["sim", "g1"])]
        robot: String,
        /// DDS domain of `--robot g1`.
        #[arg(long, default_value_t = 0)]
        domain: u16,
        /// Seconds of each run after the soft start.
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// Tracker: built-in clips, chained to the run's length (`train`
        /// for the training split, `held_out`, or names).
        #[arg(long, value_delimiter = ',', default_value = "jab")]
        clips: Vec<String>,

        #[arg(long)]
        json: bool,
    },
    /// A fake G1 for tests: the simulated robot in real time behind
    /// `rt/lowstate`, `rt/lowcmd` (CRC checked) and `striker/mocap/ego` on
    /// DDS `--domain`; prints what it saw.
    FakeG1 {
        #[arg(long, default_value_t = 0)]
        domain: u16,
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// Every N-th state goes out with a wrong CRC (0: none).
        #[arg(long, default_value_t = 0)]
        corrupt_every: u64,
        /// Stop publishing at this time (s) for `--stall-s` (a dropped link).
        #[arg(long, requires = "stall_s")]
        stall_at: Option<f64>,
        #[arg(long)]
        stall_s: Option<f64>,
        #[arg(long)]
        json: bool,
    },
    /// The policy's forward pass, one row a call as the loop runs it: ours
    /// and tract's, on observations the runtime recorded.
    Bench {
        model: PathBuf,
        #[arg(long, default_value_t = 5000)]
        calls: usize,
        #[arg(long)]
        json: bool,
    },
}

pub fn export_run(c: ExportCmd, config: &Config, overrides: &[String], seed: u64) -> Result<()> {
    let ExportCmd::Onnx {
        run,
        out,
        checkpoint,
        samples,
        json,
    } = c;
    let policy = export_policy(&run, checkpoint.as_deref(), overrides)?;
    let bytes = policy.to_onnx_bytes();
    std::fs::write(&out, &bytes).with_context(|| format!("writing {}", out.display()))?;
    let mut summary = ExportSummary {
        file: out.display().to_string(),
        bytes: bytes.len(),
        kind: policy.meta.kind.name(),
        obs_dim: policy.obs_dim(),
        action_dim: policy.action_dim(),
        latent_dim: policy.meta.latent_dim,
        run: policy.meta.provenance.run.clone(),
        checkpoint_sha256: policy.meta.provenance.checkpoint_sha256.clone(),
        samples: None,
    };
    if let Some(path) = samples {
        let s = check_samples(&policy, &bytes, config, seed)?;
        std::fs::write(&path, serde_json::to_vec(&s.file)?)
            .with_context(|| format!("writing {}", path.display()))?;
        summary.samples = Some(s.summary);
    }
    if json {
        return super::print_json(&summary);
    }
    println!(
        "{}: {} policy of {} ({} bytes), obs [N, {}] → action, joint_targets [N, {}]",
        summary.file, summary.kind, summary.run, summary.bytes, summary.obs_dim, summary.action_dim
    );
    if let Some(s) = &summary.samples {
        println!(
            "samples: {} random rows, tract vs ours max |Δ| {:.1e} (action), {:.1e} (joint_targets); {} recorded rows, {:.1e}, {:.1e}; largest |action| {:.1}",
            s.random_rows,
            s.tract_random[0],
            s.tract_random[1],
            s.recorded_rows,
            s.tract_recorded[0],
            s.tract_recorded[1],
            s.largest_action
        );
    }
    Ok(())
}

#[derive(Serialize)]
struct ExportSummary {
    file: String,
    bytes: usize,
    kind: &'static str,
    obs_dim: usize,
    action_dim: usize,
    latent_dim: Option<usize>,
    run: String,
    checkpoint_sha256: String,
    samples: Option<SampleSummary>,
}

#[derive(Serialize)]
struct SampleSummary {
    random_rows: usize,
    recorded_rows: usize,
    /// tract against our forward pass, max |Δ| of `action` and of
    /// `joint_targets`, on the random rows and on the recorded ones.
    tract_random: [f32; 2],
    tract_recorded: [f32; 2],
    /// The largest |action| (the scale the differences are on).
    largest_action: f32,
}

/// The file `deploy/check_onnx.py` reads: rows of each input and our outputs.
#[derive(Serialize)]
struct SampleFile {
    inputs: std::collections::BTreeMap<String, Vec<Vec<f32>>>,
    outputs: std::collections::BTreeMap<String, Vec<Vec<f32>>>,
    random_rows: usize,
    recorded_rows: usize,
}

struct Samples {
    file: SampleFile,
    summary: SampleSummary,
}

/// The run's policy as a deployable graph: a boxer (a warmup's checkpoint
/// names its variant; a learner's config says task `boxing`) or a tracker.
fn export_policy(
    run: &Path,
    checkpoint: Option<&Path>,
    overrides: &[String],
) -> Result<DeployPolicy> {
    let cfg_path = run.join("config.toml");
    let cfg = crate::config::load(Some(&cfg_path), overrides)
        .with_context(|| format!("{}: reading {}", run.display(), cfg_path.display()))?;
    let path = match checkpoint {
        Some(p) => p.to_path_buf(),
        None => latest_checkpoint(run)?,
    };
    let ck = Checkpoint::load(&path).with_context(|| format!("{}", path.display()))?;
    let model = g1();
    let mut provenance = Provenance {
        run: run.display().to_string(),
        checkpoint: path.display().to_string(),
        checkpoint_sha256: file_sha256(&path)?,
        latent_checkpoint: None,
        latent_sha256: None,
        trained_engine: cfg.arena.engine.to_string(),
    };
    let what = || format!("exporting {}", run.display());
    if ck.metadata("warmup.variant").is_some() || cfg.learner.task == "boxing" {
        let boxing = cfg.boxing_config();
        let b = load_boxing_policy(&model, &boxing, &cfg.warmup.ppo, &cfg.learner, &path)
            .with_context(what)?;
        if let Some(l) = &b.latent_checkpoint {
            provenance.latent_checkpoint = Some(l.display().to_string());
            provenance.latent_sha256 = Some(file_sha256(l)?);
        }
        return export::boxer(&model, &boxing, &b.policy, &b.corner, provenance).with_context(what);
    }
    let tracker = cfg.tracker_config();
    let (policy, _) = load_policy(&model, &tracker, &cfg.ppo, &path).with_context(what)?;
    let probe = TrackerEnv::new(&model, MotionLibrary::builtin(&model), tracker.clone(), 0)?;
    let mut layout = probe.obs_layout().clone();
    layout
        .fields
        .retain(|f| f.offset < probe.seats()[0].actor_obs_dim);
    export::tracker(&model, &tracker, &policy, &layout, provenance).with_context(what)
}

/// The arena a simulated run uses: `config`'s (engine included), no
/// randomisation, one robot for a tracker, two for a boxer.
fn sim_arena(config: &Config, kind: PolicyKind) -> ArenaConfig {
    let mut a = config.arena.clone();
    a.randomization.enabled = false;
    a.robots = if kind == PolicyKind::Tracker { 1 } else { 2 };
    a
}

/// A tracker's task on the built-in clip `name` chained to `seconds` with
/// the clips of its own split (training or held-out), as the tracker's
/// evaluation chains them.
fn tracker_task(policy: &DeployPolicy, name: &str, seconds: f64) -> Result<Task> {
    use striker_sim::motion::BuiltinSplit;
    let model = g1();
    let split = [BuiltinSplit::Train, BuiltinSplit::HeldOut]
        .into_iter()
        .map(|s| MotionLibrary::builtin_split(&model, s))
        .find(|lib| lib.get(name).is_some())
        .with_context(|| format!("no built-in clip `{name}`"))?;
    let clip = split
        .chained(seconds)?
        .get(&format!("chain_{name}"))
        .expect("every clip starts a chain")
        .clone();
    Ok(Task::Tracker {
        clip,
        frames: policy.meta.reference_frames.unwrap_or(0),
        spacing: policy.meta.reference_spacing.unwrap_or(1),
    })
}

/// One simulated run: the runtime for soft start + `seconds`, stopped at
/// robot 0's first fall.
fn sim_run(
    policy: DeployPolicy,
    config: &Config,
    task: Task,
    seconds: f64,
    seed: u64,
    record: usize,
) -> Result<(RuntimeReport, SimStats, Runtime)> {
    let arena = sim_arena(config, policy.meta.kind);
    let mut robot = SimRobot::new(&g1(), arena, seed)?;
    let mut rt = Runtime::new(policy, &robot, task, config.deploy.clone())?;
    let total = rt.start_seconds() + seconds;
    rt.record_inputs(record);
    let mut opp = robot.opponent();
    let watcher = robot.clone();
    let poses = opp
        .as_mut()
        .map(|o| o as &mut dyn striker_deploy::runtime::PoseSource);
    let report = rt.run(&mut robot, poses, total, |_| {
        watcher.stats().fell_at.is_some()
    })?;
    Ok((report, robot.stats(), rt))
}

/// A 4 s simulated run (the tracker on the jab chain, a boxer against
/// the standing opponent) keeping the first `rows` policy inputs.
fn recorded_run(policy: &DeployPolicy, config: &Config, seed: u64, rows: usize) -> Result<Runtime> {
    let task = match policy.meta.kind {
        PolicyKind::Tracker => tracker_task(policy, "jab", 4.0)?,
        _ => Observer::boxer_task(&g1())?,
    };
    Ok(sim_run(policy.clone(), config, task, 4.0, seed, rows)?.2)
}

fn check_samples(
    policy: &DeployPolicy,
    bytes: &[u8],
    config: &Config,
    seed: u64,
) -> Result<Samples> {
    use rand::{Rng, SeedableRng};
    let (o, a) = (policy.obs_dim(), policy.action_dim());
    let rt = recorded_run(policy, config, seed, 100)?;
    let (rec_obs, rec_ref) = rt.recorded();
    // Random observations in the policy's own range: its normaliser's mean
    // plus its scale times a standard normal draw (uniform draws over a
    // fixed box would sit hundreds of σ out on features that barely vary).
    let random_rows = 64;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (mean, den) = match &policy.norm {
        Some(n) => (n.mean.clone(), n.den.clone()),
        None => (vec![0.0; o], vec![1.0; o]),
    };
    let mut obs: Vec<f32> = (0..random_rows * o)
        .map(|k| mean[k % o] + den[k % o] * striker_nn::init::standard_normal(&mut rng) as f32)
        .collect();
    let q0 = &policy.meta.default_joint_pos;
    let mut reference: Vec<f32> = (0..random_rows * a)
        .map(|k| q0[k % a] as f32 + rng.random_range(-0.5..0.5))
        .collect();
    obs.extend_from_slice(rec_obs);
    reference.extend_from_slice(rec_ref);
    let rows = obs.len() / o;
    let takes_ref = policy.takes_reference();
    if !takes_ref {
        reference.clear();
    }
    let (mut action, mut targets) = (vec![0.0; rows * a], vec![0.0; rows * a]);
    policy.forward(
        &mut DeployWorkspace::default(),
        &obs,
        &reference,
        &mut action,
        &mut targets,
    );
    let mut widths = vec![o];
    let mut inputs: Vec<&[f32]> = vec![&obs];
    if takes_ref {
        widths.push(a);
        inputs.push(&reference);
    }
    let (ta, tt) = TractPolicy::new(bytes, &widths, rows)
        .and_then(|mut t| t.run(&inputs))
        .map_err(|e| anyhow::anyhow!("tract: {e}"))?;
    let diff = |x: &[f32], y: &[f32]| {
        x.iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f32::max)
    };
    let split = random_rows * a;
    let largest = action.iter().map(|v| v.abs()).fold(0.0, f32::max);
    let chunk = |v: &[f32], w: usize| v.chunks(w).map(<[f32]>::to_vec).collect::<Vec<_>>();
    let mut ins = std::collections::BTreeMap::new();
    ins.insert("obs".to_string(), chunk(&obs, o));
    if takes_ref {
        ins.insert("ref_joint_pos".to_string(), chunk(&reference, a));
    }
    let mut outs = std::collections::BTreeMap::new();
    outs.insert("action".to_string(), chunk(&action, a));
    outs.insert("joint_targets".to_string(), chunk(&targets, a));
    Ok(Samples {
        summary: SampleSummary {
            random_rows,
            recorded_rows: rows - random_rows,
            tract_random: [
                diff(&action[..split], &ta[..split]),
                diff(&targets[..split], &tt[..split]),
            ],
            tract_recorded: [
                diff(&action[split..], &ta[split..]),
                diff(&targets[split..], &tt[split..]),
            ],
            largest_action: largest,
        },
        file: SampleFile {
            inputs: ins,
            outputs: outs,
            random_rows,
            recorded_rows: rows - random_rows,
        },
    })
}

fn load_onnx(path: &Path) -> Result<DeployPolicy> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    DeployPolicy::from_onnx(&bytes).with_context(|| format!("{}", path.display()))
}

#[derive(Serialize)]
struct RunEntry {
    /// The clip tracked (a tracker) or `standing opponent` (a boxer).
    against: String,
    fell: bool,
    fell_at_s: Option<f64>,
    sim: SimStats,
    report: RuntimeReport,
}

#[derive(Serialize)]
struct RunSummary {
    model: String,
    kind: &'static str,
    engine: String,
    trained_engine: String,
    runs: Vec<RunEntry>,
    falls: usize,
    /// Mean over the tracker's runs (policy cycles before any fall).
    joint_error_rad: Option<f64>,
    mpkpe_root_mm: Option<f64>,
    hits_landed: u32,
    late_cycles: u64,
    compute: Timing,
}

fn clip_names(spec: &[String]) -> Vec<String> {
    use striker_sim::motion::{BuiltinSplit, builtin_names};
    let split = |s: BuiltinSplit| -> Vec<String> {
        MotionLibrary::builtin_split(&g1(), s)
            .clips
            .iter()
            .map(|c| c.name.clone())
            .collect()
    };
    spec.iter()
        .flat_map(|s| match s.as_str() {
            "train" => split(BuiltinSplit::Train),
            "held_out" => split(BuiltinSplit::HeldOut),
            "all" => builtin_names(),
            name => vec![name.to_string()],
        })
        .collect()
}

pub fn deploy_run(c: DeployCmd, config: &Config, seed: u64) -> Result<()> {
    match c {
        DeployCmd::Run {
            model,
            robot,
            domain,
            seconds,
            clips,
            json,
        } if robot == "g1" => g1_run(&model, domain, seconds, &clips, config, json),
        DeployCmd::FakeG1 {
            domain,
            seconds,
            corrupt_every,
            stall_at,
            stall_s,
            json,
        } => {
            let stall = stall_at.zip(stall_s);
            let stats = striker_deploy::g1::run_fake_g1(
                &g1(),
                config.arena.clone(),
                domain,
                seconds,
                corrupt_every,
                stall,
            )?;
            if json {
                return super::print_json(&stats);
            }
            println!("{stats:?}");
            Ok(())
        }
        DeployCmd::Run {
            model,
            seconds,
            clips,
            json,
            ..
        } => {
            let policy = load_onnx(&model)?;
            let kind = policy.meta.kind;
            let against: Vec<String> = if kind == PolicyKind::Tracker {
                clip_names(&clips)
            } else {
                vec!["standing opponent".into()]
            };
            let mut runs = Vec::new();
            let mut compute = Vec::new();
            for name in &against {
                let task = match kind {
                    PolicyKind::Tracker => tracker_task(&policy, name, seconds)?,
                    _ => Observer::boxer_task(&g1())?,
                };
                let (report, sim, _) = sim_run(policy.clone(), config, task, seconds, seed, 0)?;
                compute.push(report.compute.clone());
                if !json {
                    println!(
                        "{name}: {} cycles, fell {}, hits {}, late {}, tracking {}, cycle compute median {:.1} µs p99 {:.1} µs",
                        report.cycles,
                        sim.fell_at.map_or("no".into(), |t| format!("at {t:.2} s")),
                        sim.hits_landed,
                        report.late_cycles,
                        report.tracking.as_ref().map_or("-".into(), |t| format!(
                            "{:.3} rad, {:.1} mm",
                            t.joint_error_rad, t.mpkpe_root_mm
                        )),
                        report.compute.median_us,
                        report.compute.p99_us,
                    );
                }
                runs.push(RunEntry {
                    against: name.clone(),
                    fell: sim.fell_at.is_some(),
                    fell_at_s: sim.fell_at,
                    sim,
                    report,
                });
            }
            let tracked: Vec<_> = runs
                .iter()
                .filter_map(|r| r.report.tracking.as_ref())
                .collect();
            let mean = |f: &dyn Fn(&striker_deploy::runtime::Tracking) -> f64| {
                (!tracked.is_empty())
                    .then(|| tracked.iter().map(|t| f(t)).sum::<f64>() / tracked.len() as f64)
            };
            let summary = RunSummary {
                model: model.display().to_string(),
                kind: kind.name(),
                engine: config.arena.engine.to_string(),
                trained_engine: policy.meta.provenance.trained_engine.clone(),
                falls: runs.iter().filter(|r| r.fell).count(),
                joint_error_rad: mean(&|t| t.joint_error_rad),
                mpkpe_root_mm: mean(&|t| t.mpkpe_root_mm),
                hits_landed: runs.iter().map(|r| r.sim.hits_landed).sum(),
                late_cycles: runs.iter().map(|r| r.report.late_cycles).sum(),
                compute: Timing {
                    median_us: compute.iter().map(|t| t.median_us).fold(0.0, f64::max),
                    p99_us: compute.iter().map(|t| t.p99_us).fold(0.0, f64::max),
                    max_us: compute.iter().map(|t| t.max_us).fold(0.0, f64::max),
                },
                runs,
            };
            if json {
                return super::print_json(&summary);
            }
            println!(
                "{} ({}, trained on {}) on the simulated G1 ({}): {} of {} runs fell, hits {}{}",
                summary.model,
                summary.kind,
                summary.trained_engine,
                summary.engine,
                summary.falls,
                summary.runs.len(),
                summary.hits_landed,
                summary
                    .mpkpe_root_mm
                    .map_or(String::new(), |m| format!(", MPKPE (root) {m:.1} mm"))
            );
            Ok(())
        }
        DeployCmd::Bench { model, calls, json } => bench(&model, calls, config, seed, json),
    }
}

/// The runtime on the G1 over DDS (`--robot g1`): one run of the first
/// clip (a tracker) or against the motion-captured opponent (a boxer).
fn g1_run(
    model: &Path,
    domain: u16,
    seconds: f64,
    clips: &[String],
    config: &Config,
    json: bool,
) -> Result<()> {
    use striker_deploy::g1::{G1Robot, MocapSource};
    let policy = load_onnx(model)?;
    let mut robot = G1Robot::new(&g1(), domain, true)?;
    robot.wait_for_state(std::time::Duration::from_secs(10))?;
    let kind = policy.meta.kind;
    let (task, mut opp) = match kind {
        PolicyKind::Tracker => {
            let name = clip_names(clips).into_iter().next().context("no clip")?;
            (tracker_task(&policy, &name, seconds)?, None)
        }
        _ => (
            Observer::boxer_task(&g1())?,
            Some(MocapSource::new(domain, "opponent", robot.clock_origin())?),
        ),
    };
    let mut rt = Runtime::new(policy, &robot, task, config.deploy.clone())?;
    let total = rt.start_seconds() + seconds;
    let poses = opp
        .as_mut()
        .map(|o| o as &mut dyn striker_deploy::runtime::PoseSource);
    let report = rt.run(&mut robot, poses, total, |_| false)?;
    #[derive(Serialize)]
    struct G1Summary<'a> {
        robot: &'static str,
        domain: u16,
        dds: &'a striker_deploy::g1::G1Stats,
        report: RuntimeReport,
    }
    let s = G1Summary {
        robot: "g1",
        domain,
        dds: &robot.stats,
        report,
    };
    if json {
        return super::print_json(&s);
    }
    println!(
        "g1 (domain {domain}): {} cycles {:?}, late {}, stale {}, states {} (bad CRC {}), commands {}",
        s.report.cycles,
        s.report.cycles_by_mode,
        s.report.late_cycles,
        s.report.stale_readings,
        s.dds.states,
        s.dds.bad_crc,
        s.dds.commands
    );
    Ok(())
}

#[derive(Serialize)]
struct BenchRow {
    engine: &'static str,
    calls: usize,
    #[serde(flatten)]
    timing: Timing,
}

/// Each engine's forward pass timed one row a call, cycling through the
/// inputs the runtime recorded on the simulated robot.
fn bench(model: &Path, calls: usize, config: &Config, seed: u64, json: bool) -> Result<()> {
    if calls == 0 {
        bail!("--calls must be positive");
    }
    let bytes = std::fs::read(model).with_context(|| format!("reading {}", model.display()))?;
    let mut policy =
        DeployPolicy::from_onnx(&bytes).with_context(|| format!("{}", model.display()))?;
    policy.set_threading(striker_nn::Threading::Seq);
    let rt = recorded_run(&policy, config, seed, 200)?;
    let (obs, refs) = rt.recorded();
    let (o, a) = (policy.obs_dim(), policy.action_dim());
    let rows = obs.len() / o;
    let row = |k: usize| {
        let k = k % rows;
        let r: &[f32] = if refs.is_empty() {
            &[]
        } else {
            &refs[k * a..(k + 1) * a]
        };
        (&obs[k * o..(k + 1) * o], r)
    };
    let time = |f: &mut dyn FnMut(usize)| {
        (0..calls)
            .map(|k| {
                let t = std::time::Instant::now();
                f(k);
                t.elapsed().as_secs_f64() * 1e6
            })
            .collect::<Vec<_>>()
    };
    let mut ws = DeployWorkspace::default();
    let (mut act, mut tgt) = (vec![0.0; a], vec![0.0; a]);
    let ours = time(&mut |k| {
        let (x, r) = row(k);
        policy.forward(&mut ws, x, r, &mut act, &mut tgt);
    });
    let mut widths = vec![o];
    if policy.takes_reference() {
        widths.push(a);
    }
    let mut tract =
        TractPolicy::new(&bytes, &widths, 1).map_err(|e| anyhow::anyhow!("tract: {e}"))?;
    let tr = time(&mut |k| {
        let (x, r) = row(k);
        let inputs: Vec<&[f32]> = if r.is_empty() { vec![x] } else { vec![x, r] };
        tract.run(&inputs).expect("tract runs the file it loaded");
    });
    let out = vec![
        BenchRow {
            engine: "striker",
            calls,
            timing: Timing::of(ours),
        },
        BenchRow {
            engine: "tract",
            calls,
            timing: Timing::of(tr),
        },
    ];
    if json {
        return super::print_json(&out);
    }
    for r in &out {
        println!(
            "{:8} {} calls: median {:.2} µs, p99 {:.2} µs, max {:.1} µs",
            r.engine, r.calls, r.timing.median_us, r.timing.p99_us, r.timing.max_us
        );
    }
    Ok(())
}
