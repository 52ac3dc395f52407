//! [`LeagueLink`]: an actor's connection to a league server's self-play
//! side, for tasks whose opponents the league assigns (`opponent =
//! "league"`).
//!
//! - **Opponents.** Every 50 ms it asks `league/matchup` for the
//!   opponent mixture of the league's method and fetches the policies of
//!   entries it has not seen (`league/policy`); each env's league seat
//!   draws its opponent from that mixture per episode (the policies of
//!   entries that left the mixture are dropped)
//!   ([`OpponentPool`]). Until the first matchup arrives the seat plays
//!   zero actions, and its episodes are not reported.
//! - **Samples.** With a method that keeps a reservoir (LS-NFSP), every
//!   chunk's (observation, action) pairs of the learning seat, all played
//!   by the best response, go to `league/samples` as
//!   [`ReservoirSamples`].
//! - **Results.** The episodes against league opponents go to
//!   `league/match` as [`MatchResult`]s, summed per opponent between
//!   chunks.
//! - **Pace.** Before each chunk the actor waits (up to 10 s) while
//!   [`SAMPLES_HIGH`] reservoir batches are queued, so that the league's
//!   reservoir and average policy keep pace with the best response.
//!
//! Samples and results are numbered per actor run from 1 when they are
//! queued and sent in order, each until the server acknowledges it (it
//! stores each once), the batches first. The queues hold at most
//! [`MAX_QUEUED`] messages; what arrives while one is full is dropped
//! (counted) before it gets a number, so the numbers the server sees have
//! no gaps.

use std::collections::{BTreeMap, VecDeque};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use striker_proto::codec::{Encode, Message, decode};
use striker_proto::transport::zenoh::ZenohTransport;
use striker_proto::{MatchResult, ReservoirSamples, Shutdown, TrajectoryChunk};
use striker_tasks::policy::{Policy, policy_from_snapshot};
use striker_tasks::{OpponentPool, Outcome};

/// Reservoir batches and match results waiting for the league server, at most.
pub const MAX_QUEUED: [usize; 2] = [64, 4096];
const SAMPLES: usize = 0;
/// Reservoir batches queued at which the actor waits before its next chunk.
pub const SAMPLES_HIGH: usize = 4;
const MATCHES: usize = 1;
const REQUEST_TIMEOUT: Duration = Duration::from_secs(5);
const REFRESH: Duration = Duration::from_millis(50);

/// What the link has done, for the actor's report.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LeagueCounts {
    pub matchups: u64,
    pub policies_fetched: u64,
    pub samples_sent: u64,
    pub matches_sent: u64,
    /// Refused by the server (logged), or dropped on a full queue.
    pub refused: u64,
    pub dropped: u64,
    /// Chunks held back for the league to take the samples queued.
    pub waits: u64,
}

/// Episodes against one opponent, summed.
#[derive(Default)]
struct Aggregate {
    episodes: u32,
    score: f64,
    steps: f64,
    figures: Vec<(String, [f64; 2])>,
}

struct Mixture {
    agent: String,
    reservoir: bool,
    /// (entry id, cumulative probability, policy).
    entries: Vec<(Arc<str>, f64, Arc<Policy>)>,
}

/// The actor's side of the league (module docs).
pub struct LeagueLink {
    t: ZenohTransport,
    mixture: Mutex<Mixture>,
    cache: Mutex<BTreeMap<String, Arc<Policy>>>,
    /// Reservoir batches, then match results: each sent in order, the
    /// batches first (the average policy's data before the curves).
    queues: [Mutex<VecDeque<Vec<u8>>>; 2],
    next_seq: Mutex<(u64, u64)>,
    actor_id: AtomicU64,
    run_id: AtomicU64,
    learner_version: AtomicU64,
    /// Episodes ended since the last chunk, by (opponent, learner
    /// version, learning seat).
    pending: Mutex<BTreeMap<(String, u64, u32), Aggregate>>,
    counts: Mutex<LeagueCounts>,
}

impl LeagueLink {
    /// A link over the client session `t` (connected to the league server).
    pub fn new(t: ZenohTransport) -> Arc<Self> {
        Arc::new(LeagueLink {
            t,
            mixture: Mutex::new(Mixture {
                agent: String::new(),
                reservoir: false,
                entries: Vec::new(),
            }),
            cache: Mutex::new(BTreeMap::new()),
            queues: [Mutex::new(VecDeque::new()), Mutex::new(VecDeque::new())],
            next_seq: Mutex::new((1, 1)),
            actor_id: AtomicU64::new(0),
            run_id: AtomicU64::new(0),
            learner_version: AtomicU64::new(0),
            pending: Mutex::new(BTreeMap::new()),
            counts: Mutex::new(LeagueCounts::default()),
        })
    }

    fn count(&self, f: impl FnOnce(&mut LeagueCounts)) {
        f(&mut self.counts.lock().unwrap_or_else(|e| e.into_inner()))
    }

    pub fn counts(&self) -> LeagueCounts {
        self.counts
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// Whether a matchup has arrived.
    pub fn ready(&self) -> bool {
        !self
            .mixture
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .entries
            .is_empty()
    }

    /// The actor run the messages come from.
    pub fn start_run(&self, actor_id: u32, run_id: u64) {
        self.actor_id.store(actor_id as u64, Ordering::Relaxed);
        self.run_id.store(run_id, Ordering::Relaxed);
    }

    /// The learner's policy version now playing the learning seat.
    pub fn set_learner_version(&self, v: u64) {
        self.learner_version.store(v, Ordering::Relaxed);
    }

    fn enqueue(&self, which: usize, make: impl FnOnce(u64) -> Vec<u8>) {
        let mut q = self.queues[which].lock().unwrap_or_else(|e| e.into_inner());
        if q.len() >= MAX_QUEUED[which] {
            self.count(|c| c.dropped += 1);
            return;
        }
        let mut seqs = self.next_seq.lock().unwrap_or_else(|e| e.into_inner());
        let seq = if which == SAMPLES {
            &mut seqs.0
        } else {
            &mut seqs.1
        };
        q.push_back(make(*seq));
        *seq += 1;
    }

    /// Queues the results of the episodes ended since the last call, one
    /// [`MatchResult`] per opponent (and learner version, seat).
    fn flush_results(&self) {
        let pending = std::mem::take(&mut *self.pending.lock().unwrap_or_else(|e| e.into_inner()));
        if pending.is_empty() {
            return;
        }
        let agent = self
            .mixture
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .agent
            .clone();
        let (actor_id, run_id) = (
            self.actor_id.load(Ordering::Relaxed) as u32,
            self.run_id.load(Ordering::Relaxed),
        );
        for ((opponent, learner_version, learner_seat), a) in pending {
            let m = MatchResult {
                actor_id,
                run_id,
                seq: 0,
                agent: agent.clone(),
                learner_version,
                learner_seat,
                opponent,
                episodes: a.episodes,
                score: (a.score / a.episodes as f64) as f32,
                steps: a.steps.max(a.episodes as f64) as u32,
                figures: a
                    .figures
                    .into_iter()
                    .map(|(n, v)| (n, [v[0] as f32, v[1] as f32]))
                    .collect(),
            };
            self.enqueue(MATCHES, |seq| MatchResult { seq, ..m }.encode_to_vec());
        }
    }

    /// Waits (up to `max`) while the reservoir batches queued are at
    /// [`SAMPLES_HIGH`] or more: the league's pace holds the actor back
    /// rather than its best response's samples being dropped.
    pub fn wait_for_room(&self, shutdown: &Shutdown, max: Duration) {
        let deadline = std::time::Instant::now() + max;
        let mut waited = false;
        while self.queues[SAMPLES]
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .len()
            >= SAMPLES_HIGH
            && std::time::Instant::now() < deadline
        {
            waited = true;
            if shutdown.wait_timeout(Duration::from_millis(2)) {
                return;
            }
        }
        if waited {
            self.count(|c| c.waits += 1);
        }
    }

    /// After a chunk is published: queues the learning seat's samples (if
    /// the league keeps a reservoir) and the results of the episodes
    /// ended meanwhile.
    pub fn chunk(&self, chunk: &TrajectoryChunk) {
        self.flush_results();
        let (agent, wanted) = {
            let m = self.mixture.lock().unwrap_or_else(|e| e.into_inner());
            (m.agent.clone(), m.reservoir)
        };
        if !wanted {
            return;
        }
        let (actor_id, run_id) = (chunk.actor_id, chunk.run_id);
        self.enqueue(SAMPLES, |seq| {
            ReservoirSamples {
                actor_id,
                run_id,
                seq,
                agent,
                policy_version: chunk.policy_version,
                obs_dim: chunk.obs_dim,
                action_dim: chunk.action_dim,
                obs: chunk.obs.clone(),
                actions: chunk.actions.clone(),
            }
            .encode_to_vec()
        });
    }

    /// Asks for the matchup and fetches the policies it names.
    fn refresh(&self) -> Result<(), String> {
        let reply = self
            .t
            .request("league/matchup", Vec::new(), REQUEST_TIMEOUT)
            .map_err(|e| e.to_string())?
            .ok_or("no matchup reply")?;
        let v: serde_json::Value =
            serde_json::from_slice(&reply).map_err(|e| format!("matchup reply: {e}"))?;
        if let Some(e) = v.get("error") {
            return Err(format!("matchup: {e}"));
        }
        let agent = v["agent"].as_str().unwrap_or_default().to_string();
        let reservoir = v["reservoir"].as_bool().unwrap_or(false);
        let listed = v["opponents"].as_array().cloned().unwrap_or_default();
        let mut entries = Vec::new();
        let mut total = 0.0;
        for item in &listed {
            let (Some(id), Some(p)) = (item[0].as_str(), item[1].as_f64()) else {
                return Err(format!(
                    "matchup entry {item}: not [id, probability, sha256]"
                ));
            };
            if !(p.is_finite() && p >= 0.0) {
                return Err(format!("matchup entry {id}: probability {p}"));
            }
            total += p;
            entries.push((Arc::<str>::from(id), total, self.policy(id)?));
        }
        if !entries.is_empty() && (total - 1.0).abs() > 1e-6 {
            return Err(format!("matchup: probabilities sum to {total}"));
        }
        // Policies that left the mixture are dropped (the cache holds what
        // the episodes can draw, not the whole population).
        self.cache
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .retain(|id, _| entries.iter().any(|(e, _, _)| **e == **id));
        *self.mixture.lock().unwrap_or_else(|e| e.into_inner()) = Mixture {
            agent,
            reservoir,
            entries,
        };
        self.count(|c| c.matchups += 1);
        Ok(())
    }

    /// Entry `id`'s policy, fetched once.
    fn policy(&self, id: &str) -> Result<Arc<Policy>, String> {
        if let Some(p) = self.cache.lock().unwrap_or_else(|e| e.into_inner()).get(id) {
            return Ok(p.clone());
        }
        let bytes = self
            .t
            .request("league/policy", id.as_bytes().to_vec(), REQUEST_TIMEOUT)
            .map_err(|e| e.to_string())?
            .ok_or_else(|| format!("no reply for policy `{id}`"))?;
        let snap = match decode(&bytes) {
            Ok(Message::Policy(p)) => p,
            Ok(m) => return Err(format!("policy `{id}`: a {:?} message", m.kind())),
            Err(_) => {
                let text = String::from_utf8_lossy(&bytes);
                return Err(format!("policy `{id}`: {text:.200}"));
            }
        };
        let (p, _) = policy_from_snapshot(&snap).map_err(|e| format!("policy `{id}`: {e}"))?;
        let p = Arc::new(p);
        self.cache
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(id.to_string(), p.clone());
        self.count(|c| c.policies_fetched += 1);
        Ok(p)
    }

    /// Sends the front of the first non-empty queue until acknowledged;
    /// false when both are empty or the server did not answer.
    fn send_one(&self) -> bool {
        for (which, key) in [(SAMPLES, "league/samples"), (MATCHES, "league/match")] {
            let q = &self.queues[which];
            let Some(bytes) = q.lock().unwrap_or_else(|e| e.into_inner()).front().cloned() else {
                continue;
            };
            let Ok(Some(reply)) = self.t.request(key, bytes, REQUEST_TIMEOUT) else {
                return false;
            };
            let v: serde_json::Value = serde_json::from_slice(&reply).unwrap_or_default();
            match v.get("error") {
                Some(e) => {
                    eprintln!("league: {key} refused: {e}");
                    self.count(|c| c.refused += 1);
                }
                None if which == SAMPLES => self.count(|c| c.samples_sent += 1),
                None => self.count(|c| c.matches_sent += 1),
            }
            q.lock().unwrap_or_else(|e| e.into_inner()).pop_front();
            return true;
        }
        false
    }

    /// Runs the link's refresh and sending until `shutdown`, then sends
    /// what is queued for up to 5 s more.
    pub fn spawn(self: &Arc<Self>, shutdown: Shutdown) -> std::thread::JoinHandle<()> {
        let link = self.clone();
        std::thread::spawn(move || {
            let mut last_refresh = std::time::Instant::now() - REFRESH;
            while !shutdown.is_triggered() {
                if last_refresh.elapsed() >= REFRESH {
                    last_refresh = std::time::Instant::now();
                    if let Err(e) = link.refresh() {
                        eprintln!("league: {e}");
                    }
                }
                if !link.send_one() {
                    shutdown.wait_timeout(Duration::from_millis(50));
                }
            }
            link.flush_results();
            let deadline = std::time::Instant::now() + Duration::from_secs(5);
            while std::time::Instant::now() < deadline && link.send_one() {}
        })
    }
}

impl OpponentPool for LeagueLink {
    fn draw(&self, u: f64) -> Option<(Arc<str>, Arc<Policy>)> {
        let m = self.mixture.lock().unwrap_or_else(|e| e.into_inner());
        let last = m.entries.last()?;
        let (id, _, p) = m
            .entries
            .iter()
            .find(|(_, cum, _)| u < *cum)
            .unwrap_or(last);
        Some((id.clone(), p.clone()))
    }

    fn finished(&self, opponent: &str, seat: usize, outcome: &Outcome) {
        // The learning seat is the other one; outcomes are seat 0's.
        let learner = 1 - seat.min(1);
        let score = if learner == 0 {
            outcome.score
        } else {
            1.0 - outcome.score
        };
        let key = (
            opponent.to_string(),
            self.learner_version.load(Ordering::Relaxed),
            learner as u32,
        );
        let mut pending = self.pending.lock().unwrap_or_else(|e| e.into_inner());
        let a = pending.entry(key).or_default();
        a.episodes += 1;
        a.score += score.clamp(0.0, 1.0);
        for (name, v) in &outcome.figures {
            let (l, o) = (v[learner], v[1 - learner]);
            match a.figures.iter_mut().find(|(n, _)| n == name) {
                Some((_, sum)) => {
                    sum[0] += l;
                    sum[1] += o;
                }
                None => a.figures.push((name.to_string(), [l, o])),
            }
            if *name == "steps" {
                a.steps += v[0];
            }
        }
    }
}
