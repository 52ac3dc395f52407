//! The whole-program configuration: the embedded, commented default
//! (`config/default.toml`), an optional user file on top, then `--set`
//! overrides by key path. Parse, then validate, then run.

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use striker_learner::ppo::PpoConfig;
use striker_learner::tasks::tracker::TrackerConfig;
use striker_sim::arena::ArenaConfig;
use striker_sim::record::RecorderConfig;

/// The default configuration, embedded in the binary.
pub const DEFAULT_CONFIG: &str = include_str!("../config/default.toml");

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    pub arena: ArenaConfig,
    pub record: RecorderConfig,
    pub tracker: TrackerConfig,
    pub ppo: PpoConfig,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            arena: ArenaConfig::default(),
            record: RecorderConfig::default(),
            tracker: TrackerConfig::default(),
            ppo: PpoConfig {
                num_envs: 32,
                env_threads: 2,
                init_noise_std: 0.5,
                ..PpoConfig::default()
            },
        }
    }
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
    let keys: Vec<&str> = path.trim().split('.').collect();
    for (i, key) in keys.iter().enumerate() {
        let table = node
            .as_table_mut()
            .with_context(|| format!("--set `{path}`: `{}` is not a table", keys[..i].join(".")))?;
        if i + 1 == keys.len() {
            if !table.contains_key(*key) {
                bail!("--set `{path}`: unknown key `{key}` (see config/default.toml)");
            }
            table.insert(key.to_string(), value);
            return Ok(());
        }
        node = table
            .get_mut(*key)
            .with_context(|| format!("--set `{path}`: unknown section `{key}`"))?;
    }
    unreachable!("split yields at least one key")
}

/// Loads the default, a user file (if any) and overrides, then validates.
pub fn load(file: Option<&std::path::Path>, overrides: &[String]) -> Result<Config> {
    let mut root: toml::Value =
        toml::from_str(DEFAULT_CONFIG).context("embedded default config")?;
    if let Some(path) = file {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading config {}", path.display()))?;
        let user: toml::Value =
            toml::from_str(&text).with_context(|| format!("parsing config {}", path.display()))?;
        merge(&mut root, user);
    }
    for o in overrides {
        set(&mut root, o)?;
    }
    let config: Config = root.try_into().context("configuration")?;
    config.arena.validate()?;
    config.tracker.validate()?;
    config.ppo.validate()?;
    Ok(config)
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
