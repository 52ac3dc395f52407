//! From league participants to boxers in the ring, and one league bout
//! played from its assignment: what `striker league actor` does for each
//! bout it is lent, and what `striker bout resim` does again.

use crate::config::Config;
use crate::jobs::CornerSpec;
use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use striker_league::tournament::Manifest;
use striker_league::wire::Assignment;
use striker_league::{Kind, Outcome, PolicyRecord};
use striker_learner::tracker::latest_checkpoint;
use striker_learner::warmup;
use striker_nn::Checkpoint;
use striker_sim::motion::MotionLibrary;
use striker_sim::record::{Recorder, RobotVisual};
use striker_sim::robot::g1;
use striker_tasks::bout::{clip_opponent, play_bout};
use striker_tasks::boxing::{BoxingConfig, BoxingEnv, Corner};
use striker_tasks::latent::LatentModel;
use striker_tasks::{ConstantAction, FrozenPolicy, SeatController};

/// A warmup run folder or model, or a `striker learner --task boxing` run
/// folder or model, as a frozen policy (its `checkpoint`, else its
/// latest; a warmup's checkpoint says its variant, a learner's does not);
/// its `config.toml` gives the network shapes (and, for `eval bout`'s red
/// corner, the bout's configuration).
pub fn frozen_policy(
    dir: &Path,
    checkpoint: Option<&Path>,
    overrides: &[String],
) -> Result<(CornerSpec, Config)> {
    let cfg_path = dir.join("config.toml");
    let config = crate::config::load(Some(&cfg_path), overrides)
        .with_context(|| format!("{}: reading {}", dir.display(), cfg_path.display()))?;
    let path = match checkpoint {
        Some(p) => p.to_path_buf(),
        None => latest_checkpoint(dir)?,
    };
    let (model, boxing) = (g1(), config.boxing_config());
    let loaded =
        warmup::load_boxing_policy(&model, &boxing, &config.warmup.ppo, &config.learner, &path)
            .with_context(|| format!("{}", dir.display()))?;
    let name = format!("{} ({})", dir.display(), loaded.variant.name());
    let controller = Box::new(FrozenPolicy::new(&name, loaded.policy));
    Ok((
        CornerSpec {
            corner: loaded.corner,
            controller,
            name,
        },
        config,
    ))
}

/// The Stage II model of the `idle` opponent.
const IDLE_LATENT: &str = "models/latent-d32";

/// What the specs name: `standing` (the high-stiffness standing
/// controller), `idle` (the idle latent policy: Δz = 0 on
/// models/latent-d32's prior), `clip:NAME[,NAME...]` (the scripted boxer
/// replaying built-in clips in a loop), or a warmup or `learner --task
/// boxing` run folder (its latest checkpoint, frozen).
pub fn corner_spec(spec: &str, boxing: &BoxingConfig, overrides: &[String]) -> Result<CornerSpec> {
    let model = g1();
    if spec == "standing" {
        let (corner, controller) = warmup::standing_opponent(&model);
        return Ok(CornerSpec {
            corner,
            controller,
            name: "standing".into(),
        });
    }
    if spec == "idle" {
        // The idle latent policy: Δz = 0, the Stage II prior's mean latent
        // through the decoder (a calm, upright stance).
        let dir = Path::new(IDLE_LATENT);
        let path = latest_checkpoint(dir).with_context(|| format!("idle: {IDLE_LATENT}"))?;
        let m = LatentModel::load(&Checkpoint::load(&path)?)
            .with_context(|| format!("idle: {}", path.display()))?;
        let dim = m.latent_dim();
        return Ok(CornerSpec {
            corner: Corner::Latent(Arc::new(m)),
            controller: Box::new(ConstantAction(vec![0.0; dim])),
            name: format!("idle latent policy ({IDLE_LATENT}, prior mean)"),
        });
    }
    if let Some(names) = spec.strip_prefix("clip:") {
        let names: Vec<&str> = names.split(',').filter(|n| !n.is_empty()).collect();
        let library = MotionLibrary::builtin(&model);
        let (corner, replayer) = clip_opponent(&model, boxing, &library, &names)?;
        return Ok(CornerSpec {
            corner,
            name: replayer.describe(),
            controller: Box::new(replayer),
        });
    }
    let dir = Path::new(spec);
    if !dir.is_dir() {
        bail!("`{spec}`: not `standing`, `idle`, `clip:NAME[,NAME...]` or a run folder");
    }
    Ok(frozen_policy(dir, None, overrides)?.0)
}

/// A registered participant as a corner: a scripted spec, or a checkpoint
/// whose file must still have the sha256 it was registered with.
pub fn participant_corner(p: &PolicyRecord, boxing: &BoxingConfig) -> Result<CornerSpec> {
    let what = || format!("participant `{}` (id {})", p.name, p.id);
    match p.kind {
        Kind::Scripted => corner_spec(&p.origin, boxing, &[]).with_context(what),
        Kind::Checkpoint => {
            let (Some(file), Some(sha)) = (&p.checkpoint, &p.sha256) else {
                bail!("{}: a checkpoint participant without its file", what());
            };
            let file = Path::new(file);
            let found = striker_league::store::file_sha256(file).with_context(what)?;
            if &found != sha {
                bail!(
                    "{}: {} has sha256 {found}, registered as {sha}: not the policy the league rates",
                    what(),
                    file.display()
                );
            }
            let mut spec = frozen_policy(Path::new(&p.origin), Some(file), &[])
                .with_context(what)?
                .0;
            spec.name = p.name.clone();
            Ok(spec)
        }
    }
}

/// The bout configuration of a tournament: `base` (the server's) with the
/// manifest's engine and `[bout]` settings.
pub fn tournament_bout_config(mut base: BoxingConfig, m: &Manifest) -> Result<BoxingConfig> {
    base.arena.engine = match m.engine.as_str() {
        "mujoco" => striker_sim::arena::EngineKind::Mujoco,
        _ => striker_sim::arena::EngineKind::Rapier,
    };
    let b = &m.bout;
    if let Some(d) = b.spawn_distance {
        base.spawn_distance = d;
    }
    if let Some(t) = b.seconds {
        base.arena.bout.max_seconds = t;
    }
    if let Some(r) = b.randomization {
        base.arena.randomization.enabled = r;
    }
    base.validate()
        .with_context(|| format!("tournament `{}`'s bout configuration", m.name))?;
    Ok(base)
}

/// The engines this binary can run.
pub fn engines() -> Vec<String> {
    let mut v = vec!["rapier".to_string()];
    if cfg!(feature = "mujoco") {
        v.push("mujoco".into());
    }
    v
}

/// This binary's identity, as bouts record it: the package version and
/// the sha256 of the executable file, so that "the same binary" (what a
/// bit-exact re-simulation needs) is checked, not assumed.
pub fn binary_version() -> String {
    static VERSION: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    VERSION
        .get_or_init(|| {
            let digest = std::env::current_exe()
                .ok()
                .and_then(|exe| striker_league::store::file_sha256(&exe).ok())
                .unwrap_or_else(|| "unknown".into());
            format!("striker {} sha256:{digest}", env!("CARGO_PKG_VERSION"))
        })
        .clone()
}

/// Participants loaded once per actor, by policy id and the bout
/// configuration they were built for.
#[derive(Default)]
pub struct Roster {
    corners: BTreeMap<(i64, String), CornerSpec>,
}

impl Roster {
    /// Plays `a`'s bout (the configuration it carries, its seed) and returns
    /// the result to store, played by `actor`; `record`: its MCAP replay.
    pub fn play(
        &mut self,
        a: &Assignment,
        actor: &str,
        record: Option<&Path>,
    ) -> Result<striker_league::BoutRecord> {
        let found = striker_league::store::sha256_hex(a.config.as_bytes());
        if found != a.config_hash {
            bail!(
                "bout {}: its configuration hashes to {found}, not {}",
                self::id(a),
                a.config_hash
            );
        }
        let boxing: BoxingConfig = toml::from_str(&a.config)
            .with_context(|| format!("bout {}: its configuration", self::id(a)))?;
        if boxing.arena.engine.to_string() != a.engine {
            bail!(
                "bout {}: engine `{}` but its configuration runs `{}`",
                self::id(a),
                a.engine,
                boxing.arena.engine
            );
        }
        let model = g1();
        let key = |p: &PolicyRecord| (p.id, a.config_hash.clone());
        for p in [&a.red, &a.blue] {
            if let std::collections::btree_map::Entry::Vacant(e) = self.corners.entry(key(p)) {
                e.insert(participant_corner(p, &boxing)?);
            }
        }
        // A participant against itself needs a second copy of its state.
        let mut red = self.corners.remove(&key(&a.red)).expect("loaded above");
        let mut second;
        let blue = match self.corners.get_mut(&key(&a.blue)) {
            Some(b) => b,
            None => {
                second = participant_corner(&a.blue, &boxing)?;
                &mut second
            }
        };
        let result = (|| -> Result<_> {
            let mut env = BoxingEnv::new(
                &model,
                boxing.clone(),
                [red.corner.clone(), blue.corner.clone()],
                a.seed,
            )?;
            let mut rec = match record {
                Some(p) => Some(Recorder::create(p, &model, &RobotVisual::bout_pair())?),
                None => None,
            };
            let bout = play_bout(
                &mut env,
                [red.controller.as_mut(), blue.controller.as_mut()],
                rec.as_mut(),
            )?;
            if let Some(rec) = rec {
                rec.finish()?;
            }
            Ok(bout)
        })();
        self.corners.insert(key(&a.red), red);
        let bout = result.with_context(|| format!("bout {}", self::id(a)))?;
        let end = &bout.end;
        Ok(striker_league::BoutRecord {
            tournament: a.tournament.clone(),
            pairing: a.pairing,
            round: a.round,
            corner: a.corner,
            red: a.red.id,
            blue: a.blue.id,
            seed: a.seed,
            engine: a.engine.clone(),
            config_hash: a.config_hash.clone(),
            binary_version: binary_version(),
            outcome: match end.winner {
                Some(0) => Outcome::Red,
                Some(_) => Outcome::Blue,
                None => Outcome::Draw,
            },
            fallen: [end.fallen.contains(&0), end.fallen.contains(&1)],
            metrics: bout.metrics,
            duration_s: end.time,
            actor: actor.to_string(),
        })
    }
}

fn id(a: &Assignment) -> String {
    striker_league::bout_id(&a.tournament, a.pairing, a.round, a.corner)
}
