//! Playing boxing bouts between two [`SeatController`]s (a frozen policy,
//! the [`crate::ClipReplayer`], a constant action for the standing
//! opponent): one bout from reset to its end, optionally into an MCAP
//! replay, and a [`Tally`] of a series of bouts per seat (the figures the
//! warmup's evaluations and the league's cross-play report).

use crate::boxing::{BoxingConfig, BoxingEnv, Corner, Terms};
use crate::env::{Env, Step};
use crate::seats::{ClipReplayer, ScriptError, SeatController};
use serde::{Deserialize, Serialize};
use striker_sim::arena::{BoutEnd, BoutResult, Hit};
use striker_sim::metrics::BoutMetrics;
use striker_sim::motion::MotionLibrary;
use striker_sim::record::{RecordError, Recorder};
use striker_sim::robot::RobotModel;

/// The scripted boxer as a corner: `names` (clips of `library`) played in
/// a loop by a [`ClipReplayer`] in the `Scripted` corner's action units.
pub fn clip_opponent(
    model: &RobotModel,
    config: &BoxingConfig,
    library: &MotionLibrary,
    names: &[&str],
) -> Result<(Corner, ClipReplayer), ScriptError> {
    let (_, default_q) = striker_sim::arena::spawn_pose(model, &config.arena)?;
    let a = &config.arena;
    let replayer = ClipReplayer::new(model, library, names, a.physics_dt * a.decimation as f64)?
        .in_action_units(&default_q, config.action_scale);
    Ok((Corner::Scripted, replayer))
}

/// How one bout went.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoutRecord {
    pub end: BoutEnd,
    /// Per robot (red, blue): the arena's bout metrics.
    pub metrics: [BoutMetrics; 2],
    /// Per seat: the unweighted reward terms summed over the bout.
    pub terms: [Terms; 2],
    /// Every hit, in order.
    pub hits: Vec<Hit>,
}

/// Plays one bout of `env` from a reset to its end (knockdown or clock),
/// seat `i` acting through `controllers[i]` (reset first). With `rec`,
/// every step's link poses, reward terms and metrics go into it, and each
/// hit and the end as an event.
pub fn play_bout(
    env: &mut BoxingEnv,
    controllers: [&mut dyn SeatController; 2],
    mut rec: Option<&mut Recorder>,
) -> Result<BoutRecord, RecordError> {
    let w = env.seats()[0].obs_dim;
    let a = env.seats()[0].action_space.dim();
    let mut obs = vec![0.0; env.obs_dim()];
    let mut act = vec![0.0; env.action_dim()];
    let mut steps = [Step::default(); 2];
    let [red, blue] = controllers;
    red.reset();
    blue.reset();
    env.reset(&mut obs);
    let mut hits = Vec::new();
    loop {
        let (a0, a1) = act.split_at_mut(a);
        red.act(&obs[..w], a0);
        blue.act(&obs[w..], a1);
        env.step(&act, &mut obs, &mut steps);
        hits.extend_from_slice(env.last_hits());
        if let Some(rec) = rec.as_deref_mut() {
            record_step(env, rec)?;
        }
        if steps[0].done() {
            break;
        }
    }
    let end = env
        .arena()
        .end()
        .cloned()
        .expect("a boxing episode ends with the bout");
    Ok(BoutRecord {
        end,
        metrics: [env.arena().metrics(0), env.arena().metrics(1)],
        terms: [*env.episode_terms(0), *env.episode_terms(1)],
        hits,
    })
}

fn record_step(env: &BoxingEnv, rec: &mut Recorder) -> Result<(), RecordError> {
    let ar = env.arena();
    let time = ar.time();
    rec.write_frame(time, &[ar.link_poses(0), ar.link_poses(1)])?;
    let value = serde_json::json!({
        "terms": [env.terms(0), env.terms(1)],
        "robots": [ar.metrics(0), ar.metrics(1)],
    });
    rec.write_metrics(time, &value)?;
    for h in env.last_hits() {
        let corner = ["red", "blue"][h.attacker];
        rec.write_event(time, &format!("hit: {corner} ({:.0} N)", h.force))?;
    }
    if let Some(e) = ar.end() {
        rec.write_event(
            time,
            &format!(
                "bout over: {:?}, winner {:?}, down {:?}",
                e.reason, e.winner, e.fallen
            ),
        )?;
    }
    Ok(())
}

/// One seat's figures over a series of bouts.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SeatFigures {
    pub wins: usize,
    pub draws: usize,
    pub losses: usize,
    /// Hits landed per bout and per minute of bout time.
    pub hits_per_bout: f64,
    pub hits_per_minute: f64,
    /// η_hit = attempts landed / attempts, over all bouts (0 with none).
    pub landing_rate: f64,
    /// ER, BOS and TS_τ (N·m): means over bouts.
    pub engagement_rate: f64,
    pub base_stability: f64,
    pub torque_smoothness: f64,
    /// Bouts in which the seat went down.
    pub falls: usize,
}

/// Accumulates [`BoutRecord`]s into per-seat [`SeatFigures`].
#[derive(Clone, Debug, Default)]
pub struct Tally {
    pub bouts: usize,
    /// Bout time summed, s.
    pub seconds: f64,
    seats: [SeatSums; 2],
}

#[derive(Clone, Debug, Default)]
struct SeatSums {
    results: [usize; 3],
    hits: u64,
    attempts: u64,
    landed: u64,
    engagement: f64,
    stability: f64,
    smoothness: f64,
    falls: usize,
}

impl Tally {
    pub fn add(&mut self, b: &BoutRecord) {
        self.bouts += 1;
        self.seconds += b.end.time;
        for (r, s) in self.seats.iter_mut().enumerate() {
            let m = &b.metrics[r];
            s.results[match b.end.result(r) {
                BoutResult::Win => 0,
                BoutResult::Draw => 1,
                BoutResult::Loss => 2,
            }] += 1;
            s.hits += m.hits as u64;
            s.attempts += m.attempts as u64;
            s.landed += m.landed as u64;
            s.engagement += m.engagement_rate;
            s.stability += m.base_stability;
            s.smoothness += m.torque_smoothness;
            s.falls += b.end.fallen.contains(&r) as usize;
        }
    }

    /// Mean bout length, s.
    pub fn mean_bout_s(&self) -> f64 {
        self.seconds / self.bouts.max(1) as f64
    }

    /// Seat `seat`'s figures so far.
    pub fn seat(&self, seat: usize) -> SeatFigures {
        let s = &self.seats[seat];
        let n = self.bouts.max(1) as f64;
        SeatFigures {
            wins: s.results[0],
            draws: s.results[1],
            losses: s.results[2],
            hits_per_bout: s.hits as f64 / n,
            hits_per_minute: s.hits as f64 / (self.seconds / 60.0).max(1e-9),
            landing_rate: if s.attempts > 0 {
                s.landed as f64 / s.attempts as f64
            } else {
                0.0
            },
            engagement_rate: s.engagement / n,
            base_stability: s.stability / n,
            torque_smoothness: s.smoothness / n,
            falls: s.falls,
        }
    }
}
