//! Bout rules: hits, knockdowns and the result.
//!
//! - A *hit* is a contact between an attacker's fist link and a target link
//!   of the opponent whose force exceeds `bout.hit_force` (10 N): the
//!   normal force summed over the contact points between that fist and that
//!   target link, N ([`ContactForce::force`], the same definition on both
//!   engines), the largest over the control step's physics steps. It is counted once, on the
//!   step the contact starts (rising edge per fist), so a fist resting on
//!   the opponent is one hit, not one per step; and a fist's next hit
//!   counts only `bout.hit_refractory_s` (0.3 s) after its last, so a
//!   pressed fist whose contact flickers about the threshold is one hit.
//! - A robot is *down* when any of its links other than the feet touches
//!   the ground. The bout ends on the first step someone is down: if one
//!   robot is down and took a hit within `bout.knockdown_window_s` (2 s)
//!   before, it is knocked down and the other wins; a fall without a hit
//!   (a shove, a slip) is a draw, as is both going down on the same step
//!   or the clock reaching `bout.max_seconds`. With a single robot
//!   (tracking) a fall just ends the episode.

use super::config::BoutConfig;
use super::env::ArenaError;
use crate::physics::{Body, ContactFilter, ContactForce};
use crate::robot::{RobotModel, Shape};
use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// A hit that started this control step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hit {
    pub attacker: usize,
    /// Fist link index of the attacker.
    pub fist_link: usize,
    /// Target link index of the defender.
    pub target_link: usize,
    /// Contact force, N.
    pub force: f64,
}

/// Why a bout ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// One robot went down; the other wins.
    Knockdown,
    /// Both went down on the same step: draw.
    DoubleKnockdown,
    /// The clock ran out: draw.
    Timeout,
    /// The single robot (tracking mode) fell.
    Fall,
    /// A robot went down without a hit within `knockdown_window_s` (a
    /// shove, a slip): draw.
    FallWithoutHit,
}

/// A robot's result.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoutResult {
    Win,
    Loss,
    Draw,
}

/// How a bout ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoutEnd {
    pub reason: EndReason,
    pub winner: Option<usize>,
    /// Robots that were down on the final step.
    pub fallen: Vec<usize>,
    /// Bout time, s.
    pub time: f64,
}

impl BoutEnd {
    /// Result from a robot's point of view.
    pub fn result(&self, robot: usize) -> BoutResult {
        match self.winner {
            Some(w) if w == robot => BoutResult::Win,
            Some(_) => BoutResult::Loss,
            None if self.reason == EndReason::Fall => BoutResult::Loss,
            None => BoutResult::Draw,
        }
    }
}

/// Per-step bout facts, the input to metrics.
#[derive(Clone, Debug, Default)]
pub struct StepFrame {
    pub hits: Vec<Hit>,
    /// Per robot, per fist: (closing speed m/s, distance to the opponent torso m, hit force N if a hit started).
    pub fists: Vec<Vec<(f64, f64, Option<f64>)>>,
    /// Robots down this step.
    pub down: Vec<usize>,
}

/// Link indices and per-bout state of the rules.
#[derive(Clone, Debug)]
pub struct BoutRules {
    pub fists: Vec<usize>,
    pub targets: Vec<usize>,
    pub is_foot: Vec<bool>,
    /// Local points: each fist's collider centre, and the first target's.
    fist_points: Vec<Point3<f64>>,
    target_point: Point3<f64>,
    hit_force: f64,
    refractory: f64,
    knockdown_window: f64,
    in_contact: Vec<Vec<bool>>,
    prev_dist: Vec<Vec<Option<f64>>>,
    /// Bout time of the rules' last update, s.
    time: f64,
    /// Per robot, per fist: when its last hit counted.
    last_hit: Vec<Vec<Option<f64>>>,
    /// Per robot: when it last took a hit.
    last_taken: Vec<Option<f64>>,
}

fn collider_centre(model: &RobotModel, link: usize) -> Point3<f64> {
    let geoms = &model.links[link].geoms;
    if geoms.is_empty() {
        return Point3::origin();
    }
    let sum: Vector3<f64> = geoms
        .iter()
        .map(|g| match g.shape {
            Shape::Sphere { center, .. } => Vector3::from(center),
            Shape::Capsule { from, to, .. } => (Vector3::from(from) + Vector3::from(to)) / 2.0,
        })
        .sum();
    Point3::from(sum / geoms.len() as f64)
}

impl BoutRules {
    pub fn new(model: &RobotModel, cfg: &BoutConfig) -> Result<Self, ArenaError> {
        let find = |names: &[String]| -> Result<Vec<usize>, ArenaError> {
            names
                .iter()
                .map(|n| {
                    model
                        .link_index(n)
                        .ok_or_else(|| ArenaError::MissingLink(n.clone()))
                })
                .collect()
        };
        let fists = find(&cfg.fist_links)?;
        let targets = find(&cfg.target_links)?;
        let feet = find(&cfg.foot_links)?;
        let mut is_foot = vec![false; model.links.len()];
        for f in feet {
            is_foot[f] = true;
        }
        let target_point = targets
            .first()
            .map_or(Point3::origin(), |&t| collider_centre(model, t));
        Ok(BoutRules {
            fist_points: fists.iter().map(|&f| collider_centre(model, f)).collect(),
            fists,
            targets,
            is_foot,
            target_point,
            hit_force: cfg.hit_force,
            refractory: cfg.hit_refractory_s,
            knockdown_window: cfg.knockdown_window_s,
            in_contact: Vec::new(),
            prev_dist: Vec::new(),
            time: 0.0,
            last_hit: Vec::new(),
            last_taken: Vec::new(),
        })
    }

    pub fn num_fists(&self) -> usize {
        self.fists.len()
    }

    /// The contacts these rules read: every fist against every target link
    /// of another robot (hits) and every link but the feet against the
    /// ground (down). The arena has its engine read back only these.
    pub fn contact_filter(&self) -> ContactFilter {
        let mut filter = ContactFilter::none(self.is_foot.len());
        for (g, &foot) in filter.ground.iter_mut().zip(&self.is_foot) {
            *g = !foot;
        }
        for &f in &self.fists {
            for &t in &self.targets {
                filter.pair(f, t);
            }
        }
        filter
    }

    /// World position of a robot's fist `k` (collider centre).
    pub fn fist_position(&self, links: &[Isometry3<f64>], k: usize) -> Point3<f64> {
        links[self.fists[k]] * self.fist_points[k]
    }

    /// World position of a robot's target centre (torso).
    pub fn target_position(&self, links: &[Isometry3<f64>]) -> Point3<f64> {
        links[self.targets[0]] * self.target_point
    }

    pub fn reset(&mut self, robots: usize) {
        self.in_contact = vec![vec![false; self.fists.len()]; robots];
        self.prev_dist = vec![vec![None; self.fists.len()]; robots];
        self.time = 0.0;
        self.last_hit = vec![vec![None; self.fists.len()]; robots];
        self.last_taken = vec![None; robots];
    }

    /// Processes one control step's link poses and contacts.
    pub fn update(
        &mut self,
        links: &[Vec<Isometry3<f64>>],
        contacts: &[ContactForce],
        dt: f64,
    ) -> StepFrame {
        let robots = links.len();
        self.time += dt;
        let mut frame = StepFrame::default();
        let mut force = vec![vec![(0.0f64, 0usize); self.fists.len()]; robots];
        for c in contacts {
            match (c.a, c.b) {
                (Body::Ground, Body::Link { robot, link }) if !self.is_foot[link] => {
                    if !frame.down.contains(&robot) {
                        frame.down.push(robot);
                    }
                }
                (
                    Body::Link {
                        robot: ra,
                        link: la,
                    },
                    Body::Link {
                        robot: rb,
                        link: lb,
                    },
                ) if ra != rb => {
                    for (att, fl, tl) in [(ra, la, lb), (rb, lb, la)] {
                        if let (Some(k), true) = (
                            self.fists.iter().position(|&f| f == fl),
                            self.targets.contains(&tl),
                        ) {
                            if c.force > force[att][k].0 {
                                force[att][k] = (c.force, tl);
                            }
                        }
                    }
                }
                _ => {}
            }
        }
        frame.down.sort_unstable();
        for r in 0..robots {
            let mut row = Vec::with_capacity(self.fists.len());
            for k in 0..self.fists.len() {
                let (f, tl) = force[r][k];
                let touching = f > self.hit_force;
                let rested =
                    self.last_hit[r][k].is_none_or(|t| self.time - t >= self.refractory - 1e-9);
                let started = touching && !self.in_contact[r][k] && rested;
                self.in_contact[r][k] = touching;
                if started {
                    self.last_hit[r][k] = Some(self.time);
                    if robots == 2 {
                        self.last_taken[1 - r] = Some(self.time);
                    }
                    frame.hits.push(Hit {
                        attacker: r,
                        fist_link: self.fists[k],
                        target_link: tl,
                        force: f,
                    });
                }
                if robots == 2 {
                    let d = (self.fist_position(&links[r], k)
                        - self.target_position(&links[1 - r]))
                    .norm();
                    let speed = self.prev_dist[r][k].map_or(0.0, |p| (p - d) / dt);
                    self.prev_dist[r][k] = Some(d);
                    row.push((speed, d, started.then_some(f)));
                } else {
                    row.push((0.0, f64::INFINITY, None));
                }
            }
            frame.fists.push(row);
        }
        frame
    }

    /// The bout result after this step, if it ended.
    pub fn judge(&self, frame: &StepFrame, time: f64, max_seconds: f64) -> Option<BoutEnd> {
        let robots = frame.fists.len();
        let end = |reason, winner| {
            Some(BoutEnd {
                reason,
                winner,
                fallen: frame.down.clone(),
                time,
            })
        };
        let hit_before = |r: usize| {
            self.knockdown_window < 0.0
                || self
                    .last_taken
                    .get(r)
                    .copied()
                    .flatten()
                    .is_some_and(|t| self.time - t <= self.knockdown_window + 1e-9)
        };
        match (robots, frame.down.len()) {
            (1, 1) => end(EndReason::Fall, None),
            (2, 1) if hit_before(frame.down[0]) => {
                end(EndReason::Knockdown, Some(1 - frame.down[0]))
            }
            (2, 1) => end(EndReason::FallWithoutHit, None),
            (2, 2) => end(EndReason::DoubleKnockdown, None),
            _ if time >= max_seconds - 1e-9 => end(EndReason::Timeout, None),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(robots: usize, down: Vec<usize>) -> StepFrame {
        StepFrame {
            hits: vec![],
            fists: vec![vec![]; robots],
            down,
        }
    }

    #[test]
    fn judge_covers_every_ending() {
        let mut rules = BoutRules::new(&crate::robot::g1(), &BoutConfig::default()).unwrap();
        rules.reset(2);
        assert_eq!(rules.judge(&frame(2, vec![]), 1.0, 20.0), None);
        // Down without a hit taken: a shove or a slip, a draw.
        rules.time = 1.0;
        let slip = rules.judge(&frame(2, vec![0]), 1.0, 20.0).unwrap();
        assert_eq!(
            (slip.reason, slip.result(0), slip.result(1)),
            (
                EndReason::FallWithoutHit,
                BoutResult::Draw,
                BoutResult::Draw
            )
        );
        // Hit 3 s before: still no knockdown; 1.5 s before: a knockdown.
        rules.last_taken = vec![Some(-2.0), Some(-2.0)];
        let old = rules.judge(&frame(2, vec![0]), 1.0, 20.0).unwrap();
        assert_eq!(old.reason, EndReason::FallWithoutHit);
        rules.last_taken = vec![Some(-0.5), Some(-0.5)];
        let ko = rules.judge(&frame(2, vec![0]), 1.0, 20.0).unwrap();
        assert_eq!(
            (ko.reason, ko.winner, ko.result(1)),
            (EndReason::Knockdown, Some(1), BoutResult::Win)
        );
        let double = rules.judge(&frame(2, vec![0, 1]), 1.0, 20.0).unwrap();
        assert_eq!(
            (double.reason, double.result(0), double.result(1)),
            (
                EndReason::DoubleKnockdown,
                BoutResult::Draw,
                BoutResult::Draw
            )
        );
        let t = rules.judge(&frame(2, vec![]), 20.0, 20.0).unwrap();
        assert_eq!((t.reason, t.winner), (EndReason::Timeout, None));
        // A knockdown on the last step still counts as a knockdown.
        assert_eq!(
            rules.judge(&frame(2, vec![1]), 20.0, 20.0).unwrap().reason,
            EndReason::Knockdown
        );
        assert_eq!(
            rules.judge(&frame(1, vec![0]), 1.0, 20.0).unwrap().reason,
            EndReason::Fall
        );
        // With the rule off every fall is a knockdown.
        let cfg = BoutConfig {
            knockdown_window_s: -1.0,
            ..BoutConfig::default()
        };
        let mut off = BoutRules::new(&crate::robot::g1(), &cfg).unwrap();
        off.reset(2);
        let ko = off.judge(&frame(2, vec![1]), 1.0, 20.0).unwrap();
        assert_eq!((ko.reason, ko.winner), (EndReason::Knockdown, Some(0)));
    }

    #[test]
    fn hits_count_once_per_contact_and_need_the_force_threshold() {
        let m = crate::robot::g1();
        let mut rules = BoutRules::new(&m, &BoutConfig::default()).unwrap();
        rules.reset(2);
        let links = vec![vec![Isometry3::identity(); m.links.len()]; 2];
        let (fist, torso) = (
            m.link_index("right_wrist_yaw_link").unwrap(),
            m.link_index("torso_link").unwrap(),
        );
        let c = |force| ContactForce {
            a: Body::Link {
                robot: 0,
                link: torso,
            },
            b: Body::Link {
                robot: 1,
                link: fist,
            },
            force,
        };
        assert!(rules.update(&links, &[c(9.0)], 0.02).hits.is_empty());
        let f = rules.update(&links, &[c(25.0)], 0.02);
        assert_eq!(
            f.hits,
            vec![Hit {
                attacker: 1,
                fist_link: fist,
                target_link: torso,
                force: 25.0
            }]
        );
        assert!(
            rules.update(&links, &[c(30.0)], 0.02).hits.is_empty(),
            "held contact is one hit"
        );
        assert!(rules.update(&links, &[], 0.02).hits.is_empty());
        assert!(
            rules.update(&links, &[c(12.0)], 0.02).hits.is_empty(),
            "a flicker within the refractory time is the same hit"
        );
        for _ in 0..15 {
            rules.update(&links, &[], 0.02);
        }
        assert_eq!(
            rules.update(&links, &[c(12.0)], 0.02).hits.len(),
            1,
            "a new contact after the refractory time is a new hit"
        );
        // Feet on the ground are fine, a knee is not.
        let foot = m.link_index("left_ankle_roll_link").unwrap();
        let knee = m.link_index("left_knee_link").unwrap();
        let g = |link| ContactForce {
            a: Body::Ground,
            b: Body::Link { robot: 1, link },
            force: 100.0,
        };
        assert!(rules.update(&links, &[g(foot)], 0.02).down.is_empty());
        assert_eq!(
            rules.update(&links, &[g(foot), g(knee)], 0.02).down,
            vec![1]
        );
    }
}
