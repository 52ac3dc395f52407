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
//!   ordered by the publisher's attachment tag), plus one query of the
//!   publisher's queryable at creation so a late joiner gets the current
//!   snapshot without waiting for the next one.

use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use ::zenoh::Wait;
use ::zenoh::bytes::ZBytes;
use ::zenoh::handlers::{FifoChannel, FifoChannelHandler};
use ::zenoh::query::ConsolidationMode;
use ::zenoh::sample::Sample;

use super::publisher::{Seq, seq_from_bytes};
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
}

/// The newest policy snapshot, filled by the subscriber callback and the
/// start-up query.
#[derive(Default)]
struct LatestSlot {
    state: Mutex<Latest>,
    cv: Condvar,
}

impl LatestSlot {
    /// Keeps `bytes` unless a snapshot at least as new from the same
    /// publisher was already offered (the start-up query's answer can
    /// arrive after a newer put). A different epoch is a restarted learner
    /// and is taken as newest whatever its clock says, and so are untagged
    /// snapshots, which cannot be ordered.
    fn offer(&self, seq: Option<Seq>, bytes: ZBytes) {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        if let (Some((epoch, counter)), Some((newest_epoch, newest_counter))) = (seq, st.newest)
            && epoch == newest_epoch
            && counter <= newest_counter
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

/// The latest-value policy [`Subscriber`].
pub(crate) struct LatestSubscriber {
    slot: Arc<LatestSlot>,
    _sub: ::zenoh::pubsub::Subscriber<()>,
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
        let s = slot.clone();
        session
            .get(key.clone())
            .consolidation(ConsolidationMode::None)
            .timeout(query_timeout)
            .callback(move |reply| {
                if let Ok(sample) = reply.result() {
                    s.offer(
                        seq_from_bytes(sample.attachment()),
                        sample.payload().clone(),
                    );
                }
            })
            .wait()
            .map_err(|e| open_err("snapshot query", e))?;
        Ok(Self { slot, _sub: sub })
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
            let mut st = self.slot.state.lock().unwrap_or_else(|e| e.into_inner());
            loop {
                if let Some(v) = st.value.take() {
                    break v;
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
