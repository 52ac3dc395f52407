//! The Zenoh subscribers.
//!
//! - Reliable channels: a zenoh subscriber on `{prefix}/traj/*` (or
//!   `control/*`) with a bounded FIFO of `receive_queue` samples. When it is
//!   full, zenoh's receive task blocks in the callback, the link stops being
//!   read, TCP's window closes and the publishers' `put`s block: that is the
//!   backpressure. (The blocked task is one of zenoh's receive threads, two
//!   per process by default, `ZENOH_RUNTIME='(rx: (worker_threads: N))'`
//!   raises it; other messages on the same link wait too.)
//! - Policy: a callback keeping only the newest snapshot (a ring of one,
//!   ordered by the publisher's attachment tag, so a late query answer
//!   never replaces a newer put), plus a query of the publisher's
//!   queryable whenever one appears (zenoh's matching status of a querier),
//!   so a late joiner gets the current snapshot without waiting for the
//!   next one, and a subscriber made before the publisher gets the
//!   snapshots the publisher sent before it knew of the subscriber.
//!   Before `recv` hands a snapshot over it asks the publisher (query with
//!   `newer_than`, bounded by the time left of `recv`'s timeout) whether a
//!   newer one exists, so a reader that fell behind gets the newest even
//!   while newer puts are still in flight: one round trip per received
//!   snapshot; `recv` with a zero timeout skips it.

use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use ::zenoh::Wait;
use ::zenoh::bytes::ZBytes;
use ::zenoh::handlers::{FifoChannel, FifoChannelHandler};
use ::zenoh::query::ConsolidationMode;
use ::zenoh::sample::Sample;

use super::publisher::{NEWER_THAN, Seq, format_seq, is_newer, seq_from_bytes};
use crate::transport::{Channel, Received, Subscriber, TransportError};

/// A reliable-channel [`Subscriber`] over every actor's key.
pub(crate) struct FifoSubscriber {
    channel: Channel,
    /// `{prefix}/traj/` (or `control/`): the actor id follows.
    key_base: String,
    sub: ::zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
}

impl FifoSubscriber {
    pub(crate) fn open(
        session: &::zenoh::Session,
        channel: Channel,
        key_base: String,
        capacity: usize,
    ) -> Result<Self, TransportError> {
        let key = format!("{key_base}*");
        let sub = session
            .declare_subscriber(key.clone())
            .with(FifoChannel::new(capacity))
            .wait()
            .map_err(|e| TransportError::Open {
                channel,
                reason: format!("subscriber on `{key}`: {e}"),
            })?;
        Ok(Self {
            channel,
            key_base,
            sub,
        })
    }
}

impl Subscriber for FifoSubscriber {
    fn recv(
        &mut self,
        timeout: Duration,
        f: &mut dyn FnMut(Received<'_>),
    ) -> Result<bool, TransportError> {
        // A timeout too long for an Instant (Duration::MAX) waits forever.
        let got = match Instant::now().checked_add(timeout) {
            Some(deadline) => self.sub.recv_deadline(deadline),
            None => self.sub.recv().map(Some),
        };
        match got {
            Ok(Some(sample)) => {
                let from_actor = sample
                    .key_expr()
                    .as_str()
                    .strip_prefix(&self.key_base)
                    .and_then(|id| id.parse::<u32>().ok());
                let bytes = sample.payload().to_bytes();
                f(Received {
                    bytes: &bytes,
                    from_actor,
                });
                Ok(true)
            }
            Ok(None) => Ok(false),
            Err(_) => Err(TransportError::Closed {
                channel: self.channel,
            }),
        }
    }
}

#[derive(Default)]
struct Latest {
    value: Option<ZBytes>,
    /// The newest tag offered so far (delivered or waiting).
    newest: Option<Seq>,
    /// A policy queryable appeared: the next `recv` asks it.
    query_wanted: bool,
}

/// The newest policy snapshot, filled by the subscriber callback and the
/// snapshot queries.
#[derive(Default)]
struct LatestSlot {
    state: Mutex<Latest>,
    cv: Condvar,
}

impl LatestSlot {
    fn lock(&self) -> std::sync::MutexGuard<'_, Latest> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Keeps `bytes` unless a snapshot at least as new from the same
    /// publisher was already offered (a query's answer can arrive after a
    /// newer put, or repeat one). A different epoch is a restarted learner
    /// and is taken as newest whatever its clock says, and so are untagged
    /// snapshots, which cannot be ordered.
    fn offer(&self, seq: Option<Seq>, bytes: ZBytes) {
        let mut st = self.lock();
        if let (Some(seq), Some(newest)) = (seq, st.newest)
            && !is_newer(seq, newest)
        {
            return;
        }
        st.newest = seq.or(st.newest);
        st.value = Some(bytes);
        self.cv.notify_all();
    }

    #[cfg(test)]
    fn take(&self) -> Option<ZBytes> {
        self.state
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .value
            .take()
    }
}

/// How long a `recv` without deadline waits for the freshness answer.
const CONFIRM_WAIT: Duration = Duration::from_secs(10);

fn query_error(e: ::zenoh::Error) -> TransportError {
    TransportError::Io {
        channel: Channel::Policy,
        reason: format!("snapshot query: {e}"),
    }
}

/// The latest-value policy [`Subscriber`].
pub(crate) struct LatestSubscriber {
    slot: Arc<LatestSlot>,
    /// Asks the policy publisher's queryable for its current snapshot.
    querier: ::zenoh::query::Querier<'static>,
    _sub: ::zenoh::pubsub::Subscriber<()>,
    /// Sets `Latest::query_wanted` whenever a queryable appears.
    _listener: ::zenoh::matching::MatchingListener<()>,
}

impl LatestSubscriber {
    pub(crate) fn open(
        session: &::zenoh::Session,
        key: String,
        query_timeout: Duration,
    ) -> Result<Self, TransportError> {
        let open_err = |what: &str, e: ::zenoh::Error| TransportError::Open {
            channel: Channel::Policy,
            reason: format!("{what} on `{key}`: {e}"),
        };
        let slot = Arc::new(LatestSlot::default());
        let s = slot.clone();
        let sub = session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                s.offer(
                    seq_from_bytes(sample.attachment()),
                    sample.payload().clone(),
                )
            })
            .wait()
            .map_err(|e| open_err("subscriber", e))?;
        let querier = session
            .declare_querier(key.clone())
            .consolidation(ConsolidationMode::None)
            .timeout(query_timeout)
            .wait()
            .map_err(|e| open_err("querier", e))?;
        // The publisher's queryable may be known only later (it is remote,
        // or made after this subscriber): query whenever one appears. The
        // query itself is sent by `recv`, which owns the querier.
        let s = slot.clone();
        let listener = querier
            .matching_listener()
            .callback(move |status| {
                if status.matching() {
                    s.lock().query_wanted = true;
                    s.cv.notify_all();
                }
            })
            .wait()
            .map_err(|e| open_err("matching listener", e))?;
        let this = Self {
            slot,
            querier,
            _sub: sub,
            _listener: listener,
        };
        if this
            .querier
            .matching_status()
            .wait()
            .map_err(|e| open_err("matching status", e))?
            .matching()
        {
            this.slot.lock().query_wanted = false;
            this.query()?;
        }
        Ok(this)
    }

    /// Sends one snapshot query; its answer lands in the slot.
    fn query(&self) -> Result<(), TransportError> {
        let s = self.slot.clone();
        self.querier
            .get()
            .callback(move |reply| {
                if let Ok(sample) = reply.result() {
                    s.offer(
                        seq_from_bytes(sample.attachment()),
                        sample.payload().clone(),
                    );
                }
            })
            .wait()
            .map_err(query_error)
    }

    /// Asks the publisher for a snapshot newer than `have` and waits for
    /// the answer until `deadline` (an answer lands in the slot).
    fn query_newer(&self, have: Seq, deadline: Instant) -> Result<(), TransportError> {
        let replies = self
            .querier
            .get()
            .parameters(format!("{NEWER_THAN}={}", format_seq(have)))
            .wait()
            .map_err(query_error)?;
        // Ends when the query is done (no answer means nothing newer).
        while let Ok(Some(reply)) = replies.recv_deadline(deadline) {
            if let Ok(sample) = reply.result() {
                self.slot.offer(
                    seq_from_bytes(sample.attachment()),
                    sample.payload().clone(),
                );
            }
        }
        Ok(())
    }
}

impl Subscriber for LatestSubscriber {
    fn recv(
        &mut self,
        timeout: Duration,
        f: &mut dyn FnMut(Received<'_>),
    ) -> Result<bool, TransportError> {
        // A timeout too long for an Instant (Duration::MAX) waits forever.
        let deadline = Instant::now().checked_add(timeout);
        let value = {
            let mut st = self.slot.lock();
            loop {
                if st.query_wanted {
                    st.query_wanted = false;
                    drop(st);
                    self.query()?;
                    st = self.slot.lock();
                    continue;
                }
                if let Some(v) = st.value.take() {
                    // With time left, confirm with the publisher that no
                    // newer snapshot is on its way (a put still in flight
                    // when this one arrived).
                    let confirm = match (st.newest, deadline) {
                        (Some(have), Some(d)) if d > Instant::now() => Some((have, d)),
                        (Some(have), None) => Some((have, Instant::now() + CONFIRM_WAIT)),
                        _ => None,
                    };
                    drop(st);
                    let Some((have, until)) = confirm else {
                        break v;
                    };
                    self.query_newer(have, until)?;
                    st = self.slot.lock();
                    break st.value.take().unwrap_or(v);
                }
                st = match deadline {
                    Some(deadline) => {
                        let now = Instant::now();
                        if now >= deadline {
                            return Ok(false);
                        }
                        self.slot
                            .cv
                            .wait_timeout(st, deadline - now)
                            .unwrap_or_else(|e| e.into_inner())
                            .0
                    }
                    None => self.slot.cv.wait(st).unwrap_or_else(|e| e.into_inner()),
                };
            }
        };
        let bytes = value.to_bytes();
        f(Received {
            bytes: &bytes,
            from_actor: None,
        });
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn offer(slot: &LatestSlot, seq: Option<Seq>, v: u8) {
        slot.offer(seq, ZBytes::from(vec![v]));
    }

    fn take(slot: &LatestSlot) -> Option<u8> {
        slot.take().map(|b| b.to_bytes()[0])
    }

    #[test]
    fn only_the_newest_snapshot_is_kept() {
        let slot = LatestSlot::default();
        for c in 1..=5 {
            offer(&slot, Some((7, c)), c as u8);
        }
        assert_eq!(take(&slot), Some(5));
        assert_eq!(take(&slot), None);
    }

    #[test]
    fn an_older_or_repeated_snapshot_of_the_same_publisher_is_dropped() {
        let slot = LatestSlot::default();
        offer(&slot, Some((7, 3)), 3);
        assert_eq!(take(&slot), Some(3));
        // The start-up query's answer (2) and a duplicate of 3 arriving late.
        offer(&slot, Some((7, 2)), 2);
        offer(&slot, Some((7, 3)), 3);
        assert_eq!(take(&slot), None);
        offer(&slot, Some((7, 4)), 4);
        assert_eq!(take(&slot), Some(4));
    }

    #[test]
    fn a_restarted_publisher_is_taken_even_with_an_earlier_clock() {
        let slot = LatestSlot::default();
        offer(&slot, Some((100, 9)), 9);
        offer(&slot, Some((50, 1)), 1);
        assert_eq!(take(&slot), Some(1));
        offer(&slot, None, 0);
        assert_eq!(take(&slot), Some(0));
    }
}
