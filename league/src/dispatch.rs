//! Handing a tournament's bouts to actors: [`Dispatcher`] keeps the bouts
//! not yet stored in a queue, lends each to one actor at a time, and puts
//! a lent bout back at the front of the queue when its actor is gone (its
//! liveliness token vanished) or its lease ran out. The store, not the
//! dispatcher, is the progress: a restarted server builds a new dispatcher
//! from [`crate::tournament::pending`], and a bout played twice (lent again
//! while its first actor was only slow) is stored once.

use crate::tournament::Scheduled;
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::time::{Duration, Instant};

/// A lent bout.
#[derive(Clone, Debug)]
struct Loan {
    bout: Scheduled,
    actor: String,
    since: Instant,
}

/// The bouts of one tournament between the store and the actors.
#[derive(Debug)]
pub struct Dispatcher {
    queue: VecDeque<Scheduled>,
    lent: BTreeMap<String, Loan>,
    /// Pairings stopped early (SPRT): their bouts are no longer lent.
    stopped: BTreeSet<u32>,
    lease: Duration,
    /// Loans taken back (actor gone or lease over).
    pub reassigned: u64,
}

/// What [`Dispatcher::next`] gives an actor.
#[derive(Clone, Debug, PartialEq)]
pub enum Next {
    Bout(Scheduled),
    /// Every remaining bout is lent to another actor: ask again later
    /// (one may come back).
    Wait,
    /// Nothing is left to play.
    Done,
}

impl Dispatcher {
    /// `pending`: the bouts to play, in the order to lend them; `lease`:
    /// how long a loan may last before it is lent again.
    pub fn new(pending: Vec<Scheduled>, lease: Duration) -> Self {
        Dispatcher {
            queue: pending.into(),
            lent: BTreeMap::new(),
            stopped: BTreeSet::new(),
            lease,
            reassigned: 0,
        }
    }

    /// The next bout for `actor` (lent to it from `now`).
    pub fn next(&mut self, actor: &str, now: Instant) -> Next {
        self.expire(now);
        while let Some(bout) = self.queue.pop_front() {
            if self.stopped.contains(&bout.pairing) || self.lent.contains_key(&bout.id) {
                continue;
            }
            self.lent.insert(
                bout.id.clone(),
                Loan {
                    bout: bout.clone(),
                    actor: actor.to_string(),
                    since: now,
                },
            );
            return Next::Bout(bout);
        }
        if self.lent.is_empty() {
            Next::Done
        } else {
            Next::Wait
        }
    }

    /// Bout `id` is stored: neither lent nor queued any more.
    pub fn stored(&mut self, id: &str) {
        self.lent.remove(id);
        self.queue.retain(|b| b.id != id);
    }

    /// `actor` is gone: its loans go back to the front of the queue (by
    /// round, pairing, corner); how many.
    pub fn actor_gone(&mut self, actor: &str) -> usize {
        let ids: Vec<String> = self
            .lent
            .iter()
            .filter(|(_, l)| l.actor == actor)
            .map(|(id, _)| id.clone())
            .collect();
        self.take_back(&ids);
        ids.len()
    }

    /// Loans older than the lease go back to the queue; how many.
    pub fn expire(&mut self, now: Instant) -> usize {
        let ids: Vec<String> = self
            .lent
            .iter()
            .filter(|(_, l)| now.duration_since(l.since) > self.lease)
            .map(|(id, _)| id.clone())
            .collect();
        self.take_back(&ids);
        ids.len()
    }

    fn take_back(&mut self, ids: &[String]) {
        let mut back: Vec<Scheduled> = ids
            .iter()
            .filter_map(|id| self.lent.remove(id))
            .map(|l| l.bout)
            .collect();
        back.sort_by_key(|b| (b.round, b.pairing, b.corner));
        for b in back.into_iter().rev() {
            self.queue.push_front(b);
        }
        self.reassigned += ids.len() as u64;
    }

    /// Stops pairing `p`: its queued bouts are dropped (lent ones may still
    /// come back with results).
    pub fn stop_pairing(&mut self, p: u32) {
        self.stopped.insert(p);
        self.queue.retain(|b| b.pairing != p);
    }

    /// Bouts queued and lent.
    pub fn queued(&self) -> usize {
        self.queue.len()
    }
    pub fn lent(&self) -> usize {
        self.lent.len()
    }

    /// Per actor, the bouts lent to it.
    pub fn loans(&self) -> BTreeMap<String, usize> {
        let mut m = BTreeMap::new();
        for l in self.lent.values() {
            *m.entry(l.actor.clone()).or_insert(0) += 1;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bouts(n: u32) -> Vec<Scheduled> {
        (0..n)
            .map(|r| Scheduled {
                id: format!("t/0/{r}/0"),
                pairing: r % 2,
                round: r,
                corner: 0,
                red: "a".into(),
                blue: "b".into(),
                seed: r as u64,
            })
            .collect()
    }

    fn id(n: &Next) -> &str {
        match n {
            Next::Bout(b) => &b.id,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_gone_actors_bouts_are_lent_again_first_and_each_is_stored_once() {
        let t = Instant::now();
        let mut d = Dispatcher::new(bouts(4), Duration::from_secs(60));
        let a0 = d.next("a", t);
        let b0 = d.next("b", t);
        let a1 = d.next("a", t);
        assert_eq!(
            [id(&a0), id(&b0), id(&a1)],
            ["t/0/0/0", "t/0/1/0", "t/0/2/0"]
        );
        assert_eq!(d.actor_gone("a"), 2);
        assert_eq!(d.reassigned, 2);
        // Back at the front, in schedule order.
        assert_eq!(id(&d.next("b", t)), "t/0/0/0");
        assert_eq!(id(&d.next("b", t)), "t/0/2/0");
        // A result of the gone actor arriving late is still stored once.
        d.stored("t/0/2/0");
        d.stored("t/0/0/0");
        d.stored("t/0/1/0");
        assert_eq!(id(&d.next("b", t)), "t/0/3/0");
        assert_eq!(d.next("c", t), Next::Wait);
        d.stored("t/0/3/0");
        assert_eq!(d.next("c", t), Next::Done);
    }

    #[test]
    fn an_expired_lease_lends_the_bout_again() {
        let t = Instant::now();
        let mut d = Dispatcher::new(bouts(1), Duration::from_secs(10));
        assert_eq!(id(&d.next("a", t)), "t/0/0/0");
        assert_eq!(d.next("b", t + Duration::from_secs(5)), Next::Wait);
        assert_eq!(id(&d.next("b", t + Duration::from_secs(11))), "t/0/0/0");
        assert_eq!(d.loans(), BTreeMap::from([("b".to_string(), 1)]));
    }

    #[test]
    fn a_stopped_pairing_lends_nothing_more() {
        let t = Instant::now();
        let mut d = Dispatcher::new(bouts(4), Duration::from_secs(10));
        d.stop_pairing(0);
        assert_eq!(id(&d.next("a", t)), "t/0/1/0");
        assert_eq!(id(&d.next("a", t)), "t/0/3/0");
        assert_eq!(d.queued(), 0);
        assert_eq!(d.lent(), 2);
    }
}
