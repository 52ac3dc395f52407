//! The whole-program configuration: the embedded, commented default
//! (`config/default.toml`), an optional user file on top, then `--set`
//! overrides by key path. Parse, then validate, then run.
//!
//! `[learner.ppo]` follows `learner.task`: the default file holds the
//! CartPole preset; when the file or an override picks another task, that
//! task's preset replaces it before the file's and the overrides' own
//! `learner.ppo` keys apply.

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use striker_actor::ActorConfig;
use striker_learner::distill::DistillConfig;
use striker_learner::ppo::PpoConfig;
use striker_learner::service::{LearnerServiceConfig, task_preset};
use striker_learner::warmup::WarmupConfig;
use striker_proto::transport::{TransportConfig, TransportKind};
use striker_sim::arena::ArenaConfig;
use striker_sim::record::RecorderConfig;
use striker_tasks::TaskRegistry;
use striker_tasks::boxing::BoxingConfig;
use striker_tasks::tracker::TrackerConfig;

/// The default configuration, embedded in the binary.
pub const DEFAULT_CONFIG: &str = include_str!("../config/default.toml");

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    pub arena: ArenaConfig,
    pub record: RecorderConfig,
    pub tracker: TrackerConfig,
    pub ppo: PpoConfig,
    /// Stage II: `striker train distill`.
    pub distill: DistillConfig,
    /// The boxing bout (spawn, reward weights; its arena is `[arena]`).
    pub boxing: BoxingConfig,
    /// Stage IIIa: `striker train warmup`.
    pub warmup: WarmupConfig,
    /// `striker learner` and the learner of `striker train ... --actors N`.
    pub learner: LearnerServiceConfig,
    /// `striker actor` (and the actors `striker train --actors` spawns).
    pub actor: ActorConfig,
    /// Sizes, names and security of the transports between them.
    pub transport: TransportConfig,
    /// Stage IIIb: the league server's self-play agent (`striker league
    /// serve --selfplay`).
    pub selfplay: striker_league::population::SelfPlayConfig,
    /// The deployment runtime (`striker deploy run`).
    pub deploy: striker_deploy::runtime::RuntimeConfig,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            arena: ArenaConfig::default(),
            record: RecorderConfig::default(),
            tracker: TrackerConfig::default(),
            ppo: PpoConfig {
                num_envs: 64,
                steps_per_env: 32,
                env_threads: 2,
                init_noise_std: 0.5,
                lr_min: 1e-4,
                ..PpoConfig::default()
            },
            distill: DistillConfig::default(),
            boxing: BoxingConfig::default(),
            warmup: WarmupConfig::default(),
            learner: LearnerServiceConfig::default(),
            actor: ActorConfig::default(),
            selfplay: Default::default(),
            deploy: Default::default(),
            transport: TransportConfig {
                kind: TransportKind::Iceoryx2,
                ..TransportConfig::default()
            },
        }
    }
}

/// Keys the default file leaves out because their default is "none";
/// `--set` may add them (and the tables under them).
const OPTIONAL_KEYS: &[&str] = &[
    "learner.target_return",
    "learner.amp",
    "transport.zenoh.tls",
    "transport.zenoh.user",
    "transport.zenoh.password",
    "transport.zenoh.password_file",
    "transport.zenoh.users_file",
    "transport.zenoh.acl",
];

fn optional(path: &str) -> bool {
    OPTIONAL_KEYS
        .iter()
        .any(|o| path == *o || path.strip_prefix(o).is_some_and(|r| r.starts_with('.')))
}

/// Merges `over` into `base` table by table.
fn merge(base: &mut toml::Value, over: toml::Value) {
    match (base, over) {
        (toml::Value::Table(b), toml::Value::Table(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// Applies one `key.path=value` override.
fn set(root: &mut toml::Value, assignment: &str) -> Result<()> {
    let (path, raw) = assignment
        .split_once('=')
        .with_context(|| format!("--set `{assignment}`: expected key.path=value"))?;
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").expect("parsed key"),
        // Bare words are strings: `--set arena.spawn_keyframe=knees_bent`.
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let mut node = root;
    let path = path.trim();
    let may_add = optional(path);
    let keys: Vec<&str> = path.split('.').collect();
    for (i, key) in keys.iter().enumerate() {
        let table = node
            .as_table_mut()
            .with_context(|| format!("--set `{path}`: `{}` is not a table", keys[..i].join(".")))?;
        if i + 1 == keys.len() {
            if !table.contains_key(*key) && !may_add {
                bail!("--set `{path}`: unknown key `{key}` (see config/default.toml)");
            }
            table.insert(key.to_string(), value);
            return Ok(());
        }
        if may_add && !table.contains_key(*key) {
            table.insert(key.to_string(), toml::Value::Table(toml::Table::new()));
        }
        node = table
            .get_mut(*key)
            .with_context(|| format!("--set `{path}`: unknown section `{key}`"))?;
    }
    unreachable!("split yields at least one key")
}

/// The default, with `[learner.ppo]` replaced by `task`'s preset when
/// `task` is given and known.
fn defaults(task: Option<&str>) -> Result<toml::Value> {
    let mut root: toml::Value =
        toml::from_str(DEFAULT_CONFIG).context("embedded default config")?;
    if let Some(preset) = task.and_then(task_preset) {
        let preset = toml::Value::try_from(preset).context("a task preset as TOML")?;
        root.get_mut("learner")
            .and_then(|l| l.as_table_mut())
            .context("embedded default config: [learner]")?
            .insert("ppo".into(), preset);
    }
    Ok(root)
}

/// The default (for `task`), then the user file, then the overrides.
fn layered(
    task: Option<&str>,
    user: Option<&toml::Value>,
    overrides: &[String],
) -> Result<toml::Value> {
    let mut root = defaults(task)?;
    if let Some(user) = user {
        merge(&mut root, user.clone());
    }
    for o in overrides {
        set(&mut root, o)?;
    }
    Ok(root)
}

/// Loads the default, a user file (if any) and overrides, then validates.
pub fn load(file: Option<&std::path::Path>, overrides: &[String]) -> Result<Config> {
    let user = match file {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading config {}", path.display()))?;
            Some(
                toml::from_str::<toml::Value>(&text)
                    .with_context(|| format!("parsing config {}", path.display()))?,
            )
        }
        None => None,
    };
    let mut root = layered(None, user.as_ref(), overrides)?;
    let task = root
        .get("learner")
        .and_then(|l| l.get("task"))
        .and_then(|t| t.as_str())
        .map(str::to_owned);
    let default_task = LearnerServiceConfig::default().task;
    if let Some(task) = task.filter(|t| *t != default_task) {
        root = layered(Some(&task), user.as_ref(), overrides)?;
    }
    let config: Config = root.try_into().context("configuration")?;
    config.validate()?;
    Ok(config)
}

impl Config {
    /// The tracker's config: the `[tracker]` table run on the `[arena]` one.
    pub fn tracker_config(&self) -> TrackerConfig {
        let mut t = self.tracker.clone();
        t.arena = self.arena.clone();
        t
    }

    /// The bout's config: the `[boxing]` table on the `[arena]` one.
    pub fn boxing_config(&self) -> BoxingConfig {
        let mut b = self.boxing.clone();
        b.arena = self.arena.clone();
        b
    }

    /// Checks every section's ranges and names (the Zenoh section's files
    /// are checked when a transport opens).
    pub fn validate(&self) -> Result<()> {
        self.arena.validate()?;
        self.tracker.validate()?;
        self.ppo.validate()?;
        self.distill.validate()?;
        self.boxing_config().validate()?;
        self.warmup.validate()?;
        self.learner.validate()?;
        let registry = TaskRegistry::builtin();
        registry.get(&self.learner.task)?;
        if !self.actor.task.is_empty() {
            registry.get(&self.actor.task)?;
        }
        self.transport.iceoryx2.validate()?;
        self.transport.inproc.validate()?;
        self.selfplay.validate().map_err(anyhow::Error::msg)?;
        self.deploy.validate()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_file_matches_the_code_defaults() {
        let from_file = load(None, &[]).unwrap();
        let code = Config::default();
        assert_eq!(from_file.arena, code.arena);
        assert_eq!(from_file.record, code.record);
        assert_eq!(from_file.tracker, code.tracker);
        assert_eq!(from_file.ppo, code.ppo);
        assert_eq!(from_file.distill, code.distill);
        assert_eq!(from_file.boxing, code.boxing);
        assert_eq!(from_file.warmup, code.warmup);
        assert_eq!(from_file.learner, code.learner);
        assert_eq!(from_file.actor, code.actor);
        assert_eq!(from_file.transport, code.transport);
        assert_eq!(from_file.selfplay, code.selfplay);
        assert_eq!(from_file.deploy, code.deploy);
    }

    #[test]
    fn the_learner_ppo_follows_the_task_and_overrides_apply_on_top() {
        let c = load(None, &["learner.task=pendulum".into()]).unwrap();
        assert_eq!(c.learner.ppo, task_preset("pendulum").unwrap());
        let c = load(
            None,
            &[
                "learner.task=pendulum".into(),
                "learner.ppo.num_envs=4".into(),
            ],
        )
        .unwrap();
        assert_eq!(c.learner.ppo.num_envs, 4);
        assert_eq!(c.learner.ppo.steps_per_env, 256, "the pendulum preset's");
        let e = load(None, &["learner.task=chess".into()]).unwrap_err();
        assert!(format!("{e:#}").contains("chess"), "{e:#}");
    }

    #[test]
    fn optional_keys_can_be_set() {
        let c = load(None, &["learner.target_return=475".into()]).unwrap();
        assert_eq!(c.learner.target_return, Some(475.0));
        let c = load(
            None,
            &[
                "transport.iceoryx2.prefix=run-7".into(),
                "actor.envs=2".into(),
            ],
        )
        .unwrap();
        assert_eq!(c.transport.iceoryx2.prefix, "run-7");
        assert_eq!(c.actor.envs, 2);
        let c = load(
            None,
            &[
                "transport.zenoh.tls.root_ca=ca.pem".into(),
                "transport.zenoh.tls.mtls=true".into(),
            ],
        )
        .unwrap();
        let tls = c.transport.zenoh.tls.unwrap();
        assert_eq!(tls.root_ca, std::path::PathBuf::from("ca.pem"));
        assert!(tls.mtls);
        let e = load(None, &["learner.target_retrun=1".into()]).unwrap_err();
        assert!(e.to_string().contains("target_retrun"), "{e}");
    }

    #[test]
    fn overrides_by_key_path() {
        let c = load(
            None,
            &[
                "arena.start_distance=0.8".into(),
                "arena.randomization.enabled=true".into(),
                "arena.spawn_keyframe=knees_bent".into(),
                "arena.bout.engage_distance=[0.4, 1.0]".into(),
            ],
        )
        .unwrap();
        assert_eq!(c.arena.start_distance, 0.8);
        assert!(c.arena.randomization.enabled);
        assert_eq!(c.arena.spawn_keyframe, "knees_bent");
        assert_eq!(c.arena.bout.engage_distance, [0.4, 1.0]);
    }

    #[test]
    fn bad_overrides_name_the_key() {
        let e = load(None, &["arena.start_distanse=1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("start_distanse"), "{e}");
        let e = load(None, &["arena.robots=3".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("arena.robots"), "{e}");
        let e = load(None, &["arena.physics_dt=\"fast\"".into()]).unwrap_err();
        assert!(format!("{e:#}").contains("physics_dt"), "{e:#}");
    }
}
