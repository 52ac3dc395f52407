//! Tasks by name: the typed, versioned [`TaskSpec`] that a learner
//! publishes and actors build their environments from, the [`Task`] trait
//! a new task implements, and the [`TaskRegistry`] that holds them.
//!
//! A spec is `name` + `version` + `engine` + the task's whole config table,
//! defaults filled in by [`Task::spec`], so two specs that build the same
//! environments are equal and have the same [`TaskSpec::hash`] (FNV-1a 64
//! over the canonical TOML text: keys sorted, every value written). The
//! handshake compares hashes: an actor with another task, config, version
//! or engine is refused with both hashes and names in the reason.
//!
//! Adding a task: implement [`Task`] (parse and validate the table, build
//! an [`EnvMaker`]) and [`TaskRegistry::register`] it; nothing in the
//! protocol, the actor's worker or the learner's core changes.
//!
//! | task | version | engine | config keys |
//! |---|---|---|---|
//! | `cartpole` | 1 | `none` | none |
//! | `pendulum` | 1 | `none` | none |
//! | `duel` | 1 | `none` | none ([`crate::Duel`]: two seats) |
//! | `tracker` | 1 | `rapier` or `mujoco` | `motions`, `clip_seconds`, `motions_digest`, `tracker` (the `[tracker]` table) |
//! | `distill` | 1 | `rapier` or `mujoco` | `tracking` (a `tracker` table: the teacher's), `teacher` ([`TeacherRef`]: checkpoint path, digest, network widths) |
//!
//! | `boxing` | 1 | `rapier` or `mujoco` | `boxing` ([`BoxingConfig`](crate::boxing::BoxingConfig)), `action` (`raw` / `latent`), `opponent` (`standing` / `idle` / `league`), `latent` ([`ModelRef`]) |
//! | `circle` | 1 | `none` | `opponent` (`league` / `uniform`) ([`crate::circle`]) |
//!
//! A `boxing` env is one learner seat (red) against a bound opponent (blue
//! holding a zero action: the standing controller, or the default pose;
//! or, for `league`, a corner like red's played by the opponents a league
//! assigns, [`OpponentPool`]). A `circle` env is red against a bound blue
//! (the league's opponents, or the uniform equilibrium).
//! A `distill` env is a [`TeacherLabelled`](crate::latent::TeacherLabelled)
//! tracker: the actor hosting it runs the frozen teacher's forward pass,
//! and its chunks carry the labels in the observations.

use crate::OpponentPool;
use crate::classic::Classic;
use crate::duel::Duel;
use crate::env::Env;
use crate::tracker::{TrackerConfig, TrackerEnv};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use striker_sim::arena::EngineKind;
use striker_sim::motion::{BuiltinSplit, MotionLibrary};
use striker_sim::robot::RobotModel;

/// What environments to build: a task, its version, the physics engine and
/// the task's whole config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    pub name: String,
    /// The task's [`Task::version`] when the spec was made.
    pub version: u32,
    /// `rapier`, `mujoco`, or `none` for tasks without physics.
    pub engine: String,
    /// The task's settings, every default written out.
    pub config: toml::Table,
}

/// A spec that cannot be made or built; names the task and the key.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    #[error("unknown task `{name}` (known: {known})")]
    Unknown { name: String, known: String },
    #[error("a task named `{0}` is registered already")]
    Duplicate(String),
    #[error("task `{name}`: spec version {found}, this build has version {expected}")]
    Version {
        name: String,
        expected: u32,
        found: u32,
    },
    #[error("task `{name}`: `{key}`: {problem}")]
    Config {
        name: String,
        key: String,
        problem: String,
    },
    #[error("task spec: {0}")]
    Parse(String),
}

impl TaskSpec {
    /// The canonical TOML text (what travels in a policy snapshot).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a spec is plain TOML data")
    }

    /// Reads what [`to_toml`](Self::to_toml) wrote.
    pub fn from_toml(text: &str) -> Result<Self, TaskError> {
        toml::from_str(text).map_err(|e| TaskError::Parse(e.to_string()))
    }

    /// FNV-1a 64 of the canonical text: equal specs, equal hashes.
    pub fn hash(&self) -> u64 {
        fnv1a(self.to_toml().as_bytes())
    }
}

/// FNV-1a, 64-bit.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The seed of env `index` of a run seeded `seed`, as every built-in task
/// (and `striker train`) seeds its envs.
pub fn env_seed(seed: u64, index: usize) -> u64 {
    seed.wrapping_mul(1_000_003).wrapping_add(index as u64)
}

/// Builds the environments of one spec.
pub trait EnvMaker: Send + Sync {
    /// The environment with global index `index` of a run seeded `seed`.
    fn env(&self, seed: u64, index: usize) -> Box<dyn Env>;
    /// Whether the envs' opponents come from a league ([`OpponentPool`]):
    /// then [`set_opponents`](Self::set_opponents) comes before any
    /// [`env`](Self::env). None by default.
    fn league_opponents(&self) -> bool {
        false
    }
    /// The pool that league opponents are drawn from (once; later calls
    /// are ignored).
    fn set_opponents(&self, _pool: Arc<dyn OpponentPool>) {}
}

/// A maker's league pool, set once by the actor hosting its envs.
#[derive(Default)]
struct LeagueSlot(std::sync::OnceLock<Arc<dyn OpponentPool>>);

impl LeagueSlot {
    fn set(&self, pool: Arc<dyn OpponentPool>) {
        let _ = self.0.set(pool);
    }

    /// Env `index`'s league seat (zero actions, no results, while no pool
    /// is set: a host probing the env's seats, such as the learner).
    fn controller(&self, seed: u64, index: usize) -> Box<dyn crate::SeatController> {
        struct NoPool;
        impl OpponentPool for NoPool {
            fn draw(&self, _u: f64) -> Option<(Arc<str>, Arc<crate::policy::Policy>)> {
                None
            }
            fn finished(&self, _opponent: &str, _seat: usize, _outcome: &crate::Outcome) {}
        }
        let pool = self.0.get().cloned().unwrap_or_else(|| Arc::new(NoPool));
        // Its own stream of draws, apart from the env's.
        let seed = env_seed(seed, index) ^ 0x1ea9_0e00_0000_0001;
        Box::new(crate::PoolOpponent::new(pool, seed))
    }
}

/// A named family of environments.
pub trait Task: Send + Sync {
    /// The name in specs and on the command line.
    fn name(&self) -> &'static str;
    /// Raised whenever observations, actions or rewards change meaning.
    fn version(&self) -> u32;
    /// The full spec for a user's (possibly partial) config table and
    /// engine: defaults filled in, validated.
    fn spec(&self, config: &toml::Table, engine: EngineKind) -> Result<TaskSpec, TaskError>;
    /// The environments of a spec of this task (name and version already
    /// checked by the registry).
    fn build(&self, spec: &TaskSpec) -> Result<Box<dyn EnvMaker>, TaskError>;
}

/// The tasks this process can build.
pub struct TaskRegistry {
    tasks: BTreeMap<&'static str, Box<dyn Task>>,
}

impl TaskRegistry {
    /// No tasks.
    pub fn empty() -> Self {
        TaskRegistry {
            tasks: BTreeMap::new(),
        }
    }

    /// `cartpole`, `pendulum`, `duel`, `tracker`, `distill`, `boxing` and `circle`.
    pub fn builtin() -> Self {
        let mut r = Self::empty();
        for t in [
            Box::new(ClassicTask(Classic::CartPole)) as Box<dyn Task>,
            Box::new(ClassicTask(Classic::Pendulum)),
            Box::new(DuelTask),
            Box::new(TrackerTask),
            Box::new(DistillTask),
            Box::new(BoxingTask),
            Box::new(CircleTask),
        ] {
            r.register(t).expect("built-in names are distinct");
        }
        r
    }

    /// Adds a task; a second task of the same name is refused.
    pub fn register(&mut self, task: Box<dyn Task>) -> Result<(), TaskError> {
        let name = task.name();
        if self.tasks.contains_key(name) {
            return Err(TaskError::Duplicate(name.into()));
        }
        self.tasks.insert(name, task);
        Ok(())
    }

    /// The registered names, sorted.
    pub fn names(&self) -> Vec<&'static str> {
        self.tasks.keys().copied().collect()
    }

    /// The task called `name`.
    pub fn get(&self, name: &str) -> Result<&dyn Task, TaskError> {
        self.tasks
            .get(name)
            .map(|t| t.as_ref())
            .ok_or_else(|| TaskError::Unknown {
                name: name.into(),
                known: self.names().join(", "),
            })
    }

    /// [`Task::spec`] of the task called `name`.
    pub fn spec(
        &self,
        name: &str,
        config: &toml::Table,
        engine: EngineKind,
    ) -> Result<TaskSpec, TaskError> {
        self.get(name)?.spec(config, engine)
    }

    /// The environments of `spec`, after checking its task and version.
    pub fn build(&self, spec: &TaskSpec) -> Result<Box<dyn EnvMaker>, TaskError> {
        let task = self.get(&spec.name)?;
        if task.version() != spec.version {
            return Err(TaskError::Version {
                name: spec.name.clone(),
                expected: task.version(),
                found: spec.version,
            });
        }
        task.build(spec)
    }
}

/// A setting of task `name` that cannot be used: its key and why.
fn config_error(name: &str, key: &str, problem: impl ToString) -> TaskError {
    TaskError::Config {
        name: name.into(),
        key: key.into(),
        problem: problem.to_string(),
    }
}

/// The spec of `task` on `engine` whose config table is `c` (every default written).
fn spec_of<T: Serialize>(
    task: &dyn Task,
    engine: EngineKind,
    c: &T,
) -> Result<TaskSpec, TaskError> {
    let config = toml::Table::try_from(c).map_err(|e| config_error(task.name(), "config", e))?;
    Ok(TaskSpec {
        name: task.name().into(),
        version: task.version(),
        engine: engine.to_string(),
        config,
    })
}

fn no_config(name: &str, config: &toml::Table) -> Result<(), TaskError> {
    match config.keys().next() {
        None => Ok(()),
        Some(key) => Err(TaskError::Config {
            name: name.into(),
            key: key.clone(),
            problem: "this task has no settings".into(),
        }),
    }
}

fn physics_free_spec(task: &dyn Task, config: &toml::Table) -> Result<TaskSpec, TaskError> {
    no_config(task.name(), config)?;
    Ok(TaskSpec {
        name: task.name().into(),
        version: task.version(),
        engine: "none".into(),
        config: toml::Table::new(),
    })
}

struct ClassicTask(Classic);

impl Task for ClassicTask {
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn version(&self) -> u32 {
        1
    }
    fn spec(&self, config: &toml::Table, _engine: EngineKind) -> Result<TaskSpec, TaskError> {
        physics_free_spec(self, config)
    }
    fn build(&self, spec: &TaskSpec) -> Result<Box<dyn EnvMaker>, TaskError> {
        no_config(&spec.name, &spec.config)?;
        Ok(Box::new(self.0))
    }
}

impl EnvMaker for Classic {
    fn env(&self, seed: u64, index: usize) -> Box<dyn Env> {
        Classic::env(*self, seed, index)
    }
}

struct DuelTask;

impl Task for DuelTask {
    fn name(&self) -> &'static str {
        "duel"
    }
    fn version(&self) -> u32 {
        1
    }
    fn spec(&self, config: &toml::Table, _engine: EngineKind) -> Result<TaskSpec, TaskError> {
        physics_free_spec(self, config)
    }
    fn build(&self, spec: &TaskSpec) -> Result<Box<dyn EnvMaker>, TaskError> {
        no_config(&spec.name, &spec.config)?;
        Ok(Box::new(DuelTask))
    }
}

impl EnvMaker for DuelTask {
    fn env(&self, seed: u64, index: usize) -> Box<dyn Env> {
        Box::new(Duel::new(env_seed(seed, index)))
    }
}

/// The circle game's config table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CircleTaskConfig {
    /// Blue: `league` (opponents the league assigns) or `uniform` (moves
    /// uniform round the circle: the equilibrium).
    #[serde(default = "league")]
    opponent: String,
}

fn league() -> String {
    "league".into()
}

/// [`crate::Circle`], red learning against a bound blue.
struct CircleTask;

struct CircleMaker {
    league: bool,
    pool: LeagueSlot,
}

/// Blue of the `uniform` circle: the equilibrium, from its own seeded stream.
struct UniformMoves(rand_chacha::ChaCha8Rng);

impl crate::SeatController for UniformMoves {
    fn describe(&self) -> String {
        "uniform moves".into()
    }
    fn act(&mut self, _obs: &[f32], action: &mut [f32]) {
        use rand::Rng;
        let t = self
            .0
            .random_range(-std::f64::consts::PI..std::f64::consts::PI);
        action[0] = t.cos() as f32;
        action[1] = t.sin() as f32;
    }
}

impl CircleTask {
    fn parse(config: &toml::Table) -> Result<CircleTaskConfig, TaskError> {
        let c = CircleTaskConfig::deserialize(config.clone())
            .map_err(|e| config_error("circle", "config", e.message()))?;
        if !["league", "uniform"].contains(&c.opponent.as_str()) {
            let problem = format!("`{}`: league or uniform", c.opponent);
            return Err(config_error("circle", "opponent", problem));
        }
        Ok(c)
    }
}

impl Task for CircleTask {
    fn name(&self) -> &'static str {
        "circle"
    }
    fn version(&self) -> u32 {
        1
    }
    fn spec(&self, config: &toml::Table, _engine: EngineKind) -> Result<TaskSpec, TaskError> {
        let c = Self::parse(config)?;
        let mut spec = spec_of(self, EngineKind::Rapier, &c)?;
        spec.engine = "none".into();
        Ok(spec)
    }
    fn build(&self, spec: &TaskSpec) -> Result<Box<dyn EnvMaker>, TaskError> {
        let c = Self::parse(&spec.config)?;
        Ok(Box::new(CircleMaker {
            league: c.opponent == "league",
            pool: LeagueSlot::default(),
        }))
    }
}

impl EnvMaker for CircleMaker {
    fn env(&self, seed: u64, index: usize) -> Box<dyn Env> {
        let blue: Box<dyn crate::SeatController> = if self.league {
            self.pool.controller(seed, index)
        } else {
            let rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(env_seed(
                seed, index,
            ));
            Box::new(UniformMoves(rng))
        };
        Box::new(crate::Controlled::new(
            Box::new(crate::Circle::new()),
            vec![None, Some(blue)],
        ))
    }
    fn league_opponents(&self) -> bool {
        self.league
    }
    fn set_opponents(&self, pool: Arc<dyn OpponentPool>) {
        self.pool.set(pool);
    }
}

/// The tracker task's config table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrackerTaskConfig {
    /// `builtin`, a LAFAN-style G1 CSV, or a folder of them (mirrors added).
    #[serde(default = "builtin")]
    motions: String,
    /// Clips chained to this length (`MotionLibrary::chained`).
    #[serde(default)]
    clip_seconds: Option<f64>,
    /// [`library_digest`] of the loaded clips, filled in by `spec`: an actor
    /// whose files differ refuses to build.
    #[serde(default)]
    motions_digest: Option<String>,
    /// The `[tracker]` table; its `arena.engine` is the spec's engine.
    #[serde(default)]
    tracker: TrackerConfig,
}

fn builtin() -> String {
    "builtin".into()
}

/// The motion library a `motions` source names: the part `split` of the
/// built-in set (`builtin`), or a CSV file or folder (with their mirrors);
/// optionally chained to `clip_seconds`.
pub fn load_library(
    source: &str,
    split: BuiltinSplit,
    clip_seconds: Option<f64>,
    model: &RobotModel,
) -> Result<MotionLibrary, striker_sim::motion::MotionError> {
    let lib = if source == "builtin" {
        MotionLibrary::builtin_split(model, split)
    } else {
        MotionLibrary::load(Path::new(source), model)?.with_mirrors(model)
    };
    match clip_seconds {
        Some(s) => lib.chained(s),
        None => Ok(lib),
    }
}

/// FNV-1a 64 over every clip's name, frame rate and frames (bits), hex.
pub fn library_digest(lib: &MotionLibrary) -> String {
    let mut bytes = Vec::new();
    for clip in &lib.clips {
        bytes.extend_from_slice(clip.name.as_bytes());
        bytes.push(0);
        bytes.extend_from_slice(&clip.fps.to_le_bytes());
        for f in &clip.frames {
            let q = f.root_quat.coords;
            for v in f
                .root_pos
                .iter()
                .chain(q.iter())
                .chain(&f.joints)
                .chain(f.root_lin_vel.iter())
                .chain(f.root_ang_vel.iter())
                .chain(&f.joint_vel)
            {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    format!("{:016x}", fnv1a(&bytes))
}

struct TrackerTask;

struct TrackerMaker {
    model: RobotModel,
    library: Arc<MotionLibrary>,
    config: TrackerConfig,
}

impl TrackerTask {
    fn config_error(key: &str, problem: impl ToString) -> TaskError {
        config_error("tracker", key, problem)
    }

    fn parse(config: &toml::Table) -> Result<TrackerTaskConfig, TaskError> {
        TrackerTaskConfig::deserialize(config.clone())
            .map_err(|e| Self::config_error("config", e.message()))
    }
}

impl TrackerTask {
    /// Validates `c` and loads its clips, checking them against
    /// `motions_digest` when one is given.
    fn load(
        c: &TrackerTaskConfig,
        model: &RobotModel,
    ) -> Result<(MotionLibrary, String), TaskError> {
        c.tracker
            .validate()
            .map_err(|e| Self::config_error("tracker", e))?;
        let lib = load_library(&c.motions, c.tracker.train_clips, c.clip_seconds, model)
            .map_err(|e| Self::config_error("motions", e))?;
        let digest = library_digest(&lib);
        match &c.motions_digest {
            Some(d) if *d != digest => Err(Self::config_error(
                "motions_digest",
                format!(
                    "the spec says {d}, the clips of `{}` here hash to {digest}",
                    c.motions
                ),
            )),
            _ => Ok((lib, digest)),
        }
    }
}

impl Task for TrackerTask {
    fn name(&self) -> &'static str {
        "tracker"
    }
    fn version(&self) -> u32 {
        1
    }

    fn spec(&self, config: &toml::Table, engine: EngineKind) -> Result<TaskSpec, TaskError> {
        let mut c = Self::parse(config)?;
        c.tracker.arena.engine = engine;
        let (_, digest) = Self::load(&c, &striker_sim::robot::g1())?;
        c.motions_digest = Some(digest);
        spec_of(self, engine, &c)
    }

    fn build(&self, spec: &TaskSpec) -> Result<Box<dyn EnvMaker>, TaskError> {
        let c = Self::parse(&spec.config)?;
        if c.motions_digest.is_none() {
            return Err(Self::config_error(
                "motions_digest",
                "missing (make specs with `Task::spec`)",
            ));
        }
        if c.tracker.arena.engine.to_string() != spec.engine {
            return Err(Self::config_error(
                "tracker.arena.engine",
                format!(
                    "`{}`, the spec's engine is `{}`",
                    c.tracker.arena.engine, spec.engine
                ),
            ));
        }
        let model = striker_sim::robot::g1();
        let library = Arc::new(Self::load(&c, &model)?.0);
        // Fail here, not in an actor's env thread.
        TrackerEnv::new(&model, library.clone(), c.tracker.clone(), 0)
            .map_err(|e| Self::config_error("tracker", e))?;
        Ok(Box::new(TrackerMaker {
            model,
            library,
            config: c.tracker,
        }))
    }
}

impl EnvMaker for TrackerMaker {
    fn env(&self, seed: u64, index: usize) -> Box<dyn Env> {
        let seed = env_seed(seed, index);
        let env = TrackerEnv::new(&self.model, self.library.clone(), self.config.clone(), seed)
            .expect("the spec was built with these settings");
        Box::new(env)
    }
}

/// A file's bytes and FNV-1a 64 digest (hex), refused (naming `task` and
/// `key.checkpoint` / `key.digest`) when it cannot be read or its digest
/// is not `want`.
fn checked_file(
    task: &str,
    key: &str,
    path: &str,
    want: Option<&str>,
) -> Result<(Vec<u8>, String), TaskError> {
    let err = |k: &str, problem: String| config_error(task, &format!("{key}.{k}"), problem);
    let bytes = std::fs::read(path).map_err(|e| err("checkpoint", format!("{path}: {e}")))?;
    let digest = format!("{:016x}", fnv1a(&bytes));
    match want {
        Some(d) if d != digest => Err(err(
            "digest",
            format!("the spec says {d}, {path} here hashes to {digest}"),
        )),
        _ => Ok((bytes, digest)),
    }
}

/// The frozen teacher of a `distill` spec: its checkpoint file (a path
/// that every actor host must have), the file's digest, and the shape of
/// its networks (its run's `[ppo]` keys of the same names).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeacherRef {
    pub checkpoint: String,
    /// FNV-1a 64 of the checkpoint file, hex; filled in by `spec`, checked
    /// by every build (an actor with another file refuses to start).
    #[serde(default)]
    pub digest: Option<String>,
    pub actor_hidden: Vec<usize>,
    pub critic_hidden: Vec<usize>,
    #[serde(default = "elu")]
    pub activation: String,
    #[serde(default = "yes")]
    pub normalize_observations: bool,
}

fn elu() -> String {
    "elu".into()
}
fn yes() -> bool {
    true
}

/// The distill task's config table: the teacher's tracker task and the teacher.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DistillTaskConfig {
    /// The tracker the teacher was trained on (`[tracker]` with its
    /// reference action offset; the env switches to the default offset).
    tracking: TrackerTaskConfig,
    teacher: TeacherRef,
}

/// The teacher's tracker config and the teacher of a `distill` spec.
pub fn distill_parts(spec: &TaskSpec) -> Result<(TrackerConfig, TeacherRef), TaskError> {
    let c = DistillTask::parse(&spec.config)?;
    Ok((c.tracking.tracker, c.teacher))
}

/// Online DAgger's environments: [`TeacherLabelled`](crate::latent::TeacherLabelled)
/// trackers, whose observations end with the frozen teacher's action.
struct DistillTask;

struct DistillMaker {
    model: RobotModel,
    library: Arc<MotionLibrary>,
    config: TrackerConfig,
    teacher: Arc<crate::policy::Policy>,
}

impl DistillTask {
    fn error(key: &str, problem: impl ToString) -> TaskError {
        config_error("distill", key, problem)
    }

    fn parse(config: &toml::Table) -> Result<DistillTaskConfig, TaskError> {
        DistillTaskConfig::deserialize(config.clone())
            .map_err(|e| Self::error("config", e.message()))
    }

    /// The teacher file's bytes and digest, checked against the spec's.
    fn teacher_file(t: &TeacherRef) -> Result<(Vec<u8>, String), TaskError> {
        checked_file("distill", "teacher", &t.checkpoint, t.digest.as_deref())
    }

    /// The teacher's policy for `tracker`'s observation.
    fn teacher(
        t: &TeacherRef,
        bytes: &[u8],
        model: &RobotModel,
        library: Arc<MotionLibrary>,
        tracker: &TrackerConfig,
    ) -> Result<crate::policy::Policy, TaskError> {
        let ck = striker_nn::Checkpoint::from_bytes(bytes, &t.checkpoint)
            .map_err(|e| Self::error("teacher.checkpoint", e))?;
        let probe = TrackerEnv::new(model, library, tracker.clone(), 0)
            .map_err(|e| Self::error("tracking.tracker", e))?;
        let net = crate::policy::NetSpec {
            actor_hidden: t.actor_hidden.clone(),
            critic_hidden: t.critic_hidden.clone(),
            activation: t.activation.clone(),
            normalize_observations: t.normalize_observations,
            init_noise_std: 1.0,
        };
        if t.actor_hidden.len() > 8 || t.critic_hidden.len() > 8 {
            return Err(Self::error("teacher", "more than 8 hidden layers"));
        }
        if let Some(w) = t
            .actor_hidden
            .iter()
            .chain(&t.critic_hidden)
            .find(|&&w| w == 0 || w > 4096)
        {
            return Err(Self::error(
                "teacher",
                format!("hidden width {w} (1..=4096)"),
            ));
        }
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        let mut policy = crate::policy::Policy::new(&net, &probe.seats()[0], &mut rng);
        policy
            .load(&ck)
            .map_err(|e| Self::error("teacher.checkpoint", e))?;
        Ok(policy)
    }
}

impl Task for DistillTask {
    fn name(&self) -> &'static str {
        "distill"
    }
    fn version(&self) -> u32 {
        1
    }

    fn spec(&self, config: &toml::Table, engine: EngineKind) -> Result<TaskSpec, TaskError> {
        let mut c = Self::parse(config)?;
        c.tracking.tracker.arena.engine = engine;
        let model = striker_sim::robot::g1();
        let (lib, digest) = TrackerTask::load(&c.tracking, &model)?;
        c.tracking.motions_digest = Some(digest);
        let (bytes, teacher_digest) = Self::teacher_file(&c.teacher)?;
        Self::teacher(
            &c.teacher,
            &bytes,
            &model,
            Arc::new(lib),
            &c.tracking.tracker,
        )?;
        c.teacher.digest = Some(teacher_digest);
        spec_of(self, engine, &c)
    }

    fn build(&self, spec: &TaskSpec) -> Result<Box<dyn EnvMaker>, TaskError> {
        let c = Self::parse(&spec.config)?;
        for (key, missing) in [
            (
                "tracking.motions_digest",
                c.tracking.motions_digest.is_none(),
            ),
            ("teacher.digest", c.teacher.digest.is_none()),
        ] {
            if missing {
                return Err(Self::error(key, "missing (make specs with `Task::spec`)"));
            }
        }
        if c.tracking.tracker.arena.engine.to_string() != spec.engine {
            return Err(Self::error(
                "tracking.tracker.arena.engine",
                format!("the spec's engine is `{}`", spec.engine),
            ));
        }
        let model = striker_sim::robot::g1();
        let library = Arc::new(TrackerTask::load(&c.tracking, &model)?.0);
        let (bytes, _) = Self::teacher_file(&c.teacher)?;
        let config = c.tracking.tracker;
        let teacher = Arc::new(Self::teacher(
            &c.teacher,
            &bytes,
            &model,
            library.clone(),
            &config,
        )?);
        // Fail here, not in an actor's env thread.
        crate::latent::TeacherLabelled::new(&model, library.clone(), &config, teacher.clone(), 0)
            .map_err(|e| Self::error("tracking.tracker", e))?;
        Ok(Box::new(DistillMaker {
            model,
            library,
            config,
            teacher,
        }))
    }
}

impl EnvMaker for DistillMaker {
    fn env(&self, seed: u64, index: usize) -> Box<dyn Env> {
        let env = crate::latent::TeacherLabelled::new(
            &self.model,
            self.library.clone(),
            &self.config,
            self.teacher.clone(),
            env_seed(seed, index),
        )
        .expect("the spec was built with these settings");
        Box::new(env)
    }
}

/// A frozen model file a spec names: its path (every actor host needs
/// the file there) and digest (filled in by `spec`, checked by `build`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelRef {
    pub checkpoint: String,
    #[serde(default)]
    pub digest: Option<String>,
}

/// The boxing task's config table: the bout, the learner's corner (red)
/// and the opponent (blue, bound to its controller).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxingTaskConfig {
    #[serde(default)]
    boxing: crate::boxing::BoxingConfig,
    /// Red's actions: `raw` (29 PD targets) or `latent` (a residual on the
    /// prior through the decoder of `latent`).
    #[serde(default = "raw")]
    action: String,
    /// Blue: `standing` (the high-stiffness standing controller), `idle`
    /// (a raw corner holding the default pose on the nominal gains) or
    /// `league` (a corner like red's, played by the opponents a league
    /// assigns: self-play).
    #[serde(default = "standing")]
    opponent: String,
    /// The Stage II latent model (`latent` action), a checkpoint file.
    #[serde(default)]
    latent: Option<ModelRef>,
}

fn raw() -> String {
    "raw".into()
}
fn standing() -> String {
    "standing".into()
}

/// One learner seat (red) against a bound opponent in a
/// [`BoxingEnv`](crate::boxing::BoxingEnv).
struct BoxingTask;

struct BoxingMaker {
    model: RobotModel,
    config: crate::boxing::BoxingConfig,
    red: crate::boxing::Corner,
    blue: crate::boxing::Corner,
    /// Blue is played by league opponents.
    league: Option<LeagueSlot>,
}

impl BoxingTask {
    fn error(key: &str, problem: impl ToString) -> TaskError {
        config_error("boxing", key, problem)
    }

    fn parse(config: &toml::Table) -> Result<BoxingTaskConfig, TaskError> {
        BoxingTaskConfig::deserialize(config.clone())
            .map_err(|e| Self::error("config", e.message()))
    }

    /// The corners, the latent model loaded (and its digest).
    fn corners(
        c: &BoxingTaskConfig,
    ) -> Result<(crate::boxing::Corner, crate::boxing::Corner, Option<String>), TaskError> {
        use crate::boxing::Corner;
        let (red, digest) = match c.action.as_str() {
            "raw" => (Corner::Raw, None),
            "latent" => {
                let Some(r) = &c.latent else {
                    return Err(Self::error("latent", "the latent action needs a model"));
                };
                let (bytes, digest) =
                    checked_file("boxing", "latent", &r.checkpoint, r.digest.as_deref())?;
                let ck = striker_nn::Checkpoint::from_bytes(&bytes, &r.checkpoint)
                    .map_err(|e| Self::error("latent.checkpoint", e))?;
                let m = crate::latent::LatentModel::load(&ck)
                    .map_err(|e| Self::error("latent.checkpoint", e))?;
                (Corner::Latent(Arc::new(m)), Some(digest))
            }
            other => {
                return Err(Self::error("action", format!("`{other}`: raw or latent")));
            }
        };
        let blue = match c.opponent.as_str() {
            "standing" => Corner::Standing,
            "idle" => Corner::Raw,
            "league" => red.clone(),
            other => {
                return Err(Self::error(
                    "opponent",
                    format!("`{other}`: standing, idle or league"),
                ));
            }
        };
        Ok((red, blue, digest))
    }
}

impl Task for BoxingTask {
    fn name(&self) -> &'static str {
        "boxing"
    }
    fn version(&self) -> u32 {
        1
    }

    fn spec(&self, config: &toml::Table, engine: EngineKind) -> Result<TaskSpec, TaskError> {
        let mut c = Self::parse(config)?;
        c.boxing.arena.engine = engine;
        c.boxing.validate().map_err(|e| Self::error("boxing", e))?;
        let (_, _, digest) = Self::corners(&c)?;
        if let (Some(r), Some(d)) = (&mut c.latent, digest) {
            r.digest = Some(d);
        }
        spec_of(self, engine, &c)
    }

    fn build(&self, spec: &TaskSpec) -> Result<Box<dyn EnvMaker>, TaskError> {
        let c = Self::parse(&spec.config)?;
        if c.action == "latent" && c.latent.as_ref().is_none_or(|r| r.digest.is_none()) {
            return Err(Self::error(
                "latent.digest",
                "missing (make specs with `Task::spec`)",
            ));
        }
        if c.boxing.arena.engine.to_string() != spec.engine {
            return Err(Self::error(
                "boxing.arena.engine",
                format!("the spec's engine is `{}`", spec.engine),
            ));
        }
        let (red, blue, _) = Self::corners(&c)?;
        let model = striker_sim::robot::g1();
        // Fail here, not in an actor's env thread.
        crate::boxing::BoxingEnv::new(&model, c.boxing.clone(), [red.clone(), blue.clone()], 0)
            .map_err(|e| Self::error("boxing", e))?;
        Ok(Box::new(BoxingMaker {
            model,
            config: c.boxing,
            red,
            blue,
            league: (c.opponent == "league").then(LeagueSlot::default),
        }))
    }
}

impl EnvMaker for BoxingMaker {
    fn env(&self, seed: u64, index: usize) -> Box<dyn Env> {
        let corners = [self.red.clone(), self.blue.clone()];
        let env = crate::boxing::BoxingEnv::new(
            &self.model,
            self.config.clone(),
            corners,
            env_seed(seed, index),
        )
        .expect("the spec was built with these settings");
        let blue: Box<dyn crate::SeatController> = match &self.league {
            Some(slot) => slot.controller(seed, index),
            None => {
                let width = env.seats()[1].action_space.dim();
                Box::new(crate::ConstantAction(vec![0.0; width]))
            }
        };
        Box::new(crate::Controlled::new(
            Box::new(env),
            vec![None, Some(blue)],
        ))
    }
    fn league_opponents(&self) -> bool {
        self.league.is_some()
    }
    fn set_opponents(&self, pool: Arc<dyn OpponentPool>) {
        if let Some(slot) = &self.league {
            slot.set(pool);
        }
    }
}
