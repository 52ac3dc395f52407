//! The Zenoh publisher: a one-slot handoff to a sender thread that does the
//! blocking zenoh `put`.
//!
//! ```text
//! publish(len, fill) ──► [slot: ≤ 1 message] ──► sender thread ──► put (CongestionControl::Block)
//!   waits ≤ publish_timeout          (trajectory/control: waits for a
//!   for the slot to empty             matching subscriber before putting)
//! ```
//!
//! Reliable channels (trajectory, control): `publish` waits while the slot
//! is full, i.e. while the previous message is still not handed to zenoh
//! because zenoh's link queue is full (the receiver is not draining); after
//! `publish_timeout` it fails with [`TransportError::Backpressure`] and the
//! new message is not sent, so a retry cannot duplicate it. At most two
//! messages per publisher are ever held here (one in the slot, one inside
//! the blocked `put`).
//!
//! Without a subscriber (zenoh's matching status; remote subscriptions
//! become known a moment after they are made):
//!
//! - before the first one appears, the slot's message waits for it, so
//!   `publish` reports backpressure meanwhile and nothing is lost when an
//!   actor starts before the learner subscribes;
//! - once one has been seen and is gone again (the learner left), `publish`
//!   never waits: the slot keeps only the newest message, sent to the next
//!   subscriber.
//!
//! Latest-value channel (policy): `publish` never waits; a newer message
//! replaces one still in the slot, and becomes the answer of the policy
//! queryable at once (late joiners get it; a query with
//! `newer_than=<epoch>.<counter>` is answered only if there is news). Each message carries a
//! 16-byte attachment `(epoch_ns: u64 LE, counter: u64 LE)` (epoch: the
//! publisher's creation time) so subscribers can drop a snapshot older than
//! one they already have from the same publisher.

use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use ::zenoh::Wait;
use ::zenoh::bytes::ZBytes;
use ::zenoh::qos::CongestionControl;

use crate::transport::{Channel, Publisher, TransportError};

/// The ordering tag of one policy snapshot.
pub(crate) type Seq = (u64, u64);

pub(crate) fn seq_to_bytes(seq: Seq) -> [u8; 16] {
    let mut b = [0u8; 16];
    b[..8].copy_from_slice(&seq.0.to_le_bytes());
    b[8..].copy_from_slice(&seq.1.to_le_bytes());
    b
}

pub(crate) fn seq_from_bytes(attachment: Option<&ZBytes>) -> Option<Seq> {
    let bytes = attachment?.to_bytes();
    let b: &[u8; 16] = bytes.as_ref().try_into().ok()?;
    Some((
        u64::from_le_bytes(b[..8].try_into().ok()?),
        u64::from_le_bytes(b[8..].try_into().ok()?),
    ))
}

/// The query parameter a subscriber sends with the tag it already has.
pub(crate) const NEWER_THAN: &str = "newer_than";

/// `seq` supersedes `have`: a later counter of the same publisher, or
/// another publisher (a restarted learner) whatever its clock says.
pub(crate) fn is_newer(seq: Seq, have: Seq) -> bool {
    seq.0 != have.0 || seq.1 > have.1
}

pub(crate) fn format_seq(seq: Seq) -> String {
    format!("{}.{}", seq.0, seq.1)
}

pub(crate) fn parse_seq(text: &str) -> Option<Seq> {
    let (e, c) = text.split_once('.')?;
    Some((e.parse().ok()?, c.parse().ok()?))
}

/// The policy publisher's newest snapshot, shared with its queryable.
pub(crate) type LatestValue = Arc<Mutex<Option<(Seq, ZBytes)>>>;

struct Outgoing {
    bytes: ZBytes,
    seq: Option<Seq>,
}

#[derive(Default)]
struct State {
    /// The message waiting for the sender thread.
    pending: Option<Outgoing>,
    /// The sender thread is inside `put`.
    busy: bool,
    /// A matching subscriber exists (only waited for on reliable channels).
    matching: bool,
    /// One has existed since the publisher was made.
    ever_matched: bool,
    /// The publisher was dropped: the sender thread exits.
    closed: bool,
    /// A `put` failed (the session is closed); reported by the next
    /// `publish`.
    failed: Option<String>,
}

struct Shared {
    state: Mutex<State>,
    cv: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic elsewhere cannot leave State inconsistent (plain fields).
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// A [`Publisher`] on one Zenoh key.
pub(crate) struct ZenohPublisher {
    channel: Channel,
    shared: Arc<Shared>,
    publish_timeout: Duration,
    max_message_bytes: usize,
    /// Policy only: the queryable's value and the ordering tag source.
    latest: Option<(LatestValue, u64, u64)>,
    /// Policy only: answers late joiners with `latest`.
    _queryable: Option<::zenoh::query::Queryable<()>>,
}

pub(crate) struct PublisherParams {
    pub channel: Channel,
    pub key: String,
    pub publish_timeout: Duration,
    pub max_message_bytes: usize,
}

impl ZenohPublisher {
    /// A reliable publisher (trajectory, control).
    pub(crate) fn reliable(
        session: &::zenoh::Session,
        p: PublisherParams,
    ) -> Result<Self, TransportError> {
        Self::open(session, p, true, None)
    }

    /// The latest-value policy publisher, with its queryable.
    pub(crate) fn latest(
        session: &::zenoh::Session,
        p: PublisherParams,
    ) -> Result<Self, TransportError> {
        let latest: LatestValue = Arc::new(Mutex::new(None));
        let value = latest.clone();
        let reply_key = p.key.clone();
        let queryable = session
            .declare_queryable(p.key.clone())
            .callback(move |query| {
                let current = value.lock().unwrap_or_else(|e| e.into_inner()).clone();
                // `newer_than=<epoch>.<counter>`: answer only with news.
                let have = query.parameters().get(NEWER_THAN).and_then(parse_seq);
                if let Some((seq, bytes)) = current
                    && have.is_none_or(|h| is_newer(seq, h))
                {
                    // A failed reply (the querier left) needs no retry: the
                    // querier also gets every later put.
                    let _ = query
                        .reply(reply_key.clone(), bytes)
                        .attachment(seq_to_bytes(seq).to_vec())
                        .wait();
                }
            })
            .wait()
            .map_err(|e| TransportError::Open {
                channel: p.channel,
                reason: format!("queryable on `{}`: {e}", p.key),
            })?;
        let epoch = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        Self::open(session, p, false, Some((latest, epoch, queryable)))
    }

    fn open(
        session: &::zenoh::Session,
        p: PublisherParams,
        wait_for_match: bool,
        latest: Option<(LatestValue, u64, ::zenoh::query::Queryable<()>)>,
    ) -> Result<Self, TransportError> {
        let open_err = |what: &str, e: ::zenoh::Error| TransportError::Open {
            channel: p.channel,
            reason: format!("{what} on `{}`: {e}", p.key),
        };
        let publisher = session
            .declare_publisher(p.key.clone())
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(|e| open_err("publisher", e))?;
        let shared = Arc::new(Shared {
            state: Mutex::new(State::default()),
            cv: Condvar::new(),
        });
        let listener = if wait_for_match {
            let s = shared.clone();
            let listener = publisher
                .matching_listener()
                .callback(move |status| {
                    let mut st = s.lock();
                    st.matching = status.matching();
                    st.ever_matched |= st.matching;
                    s.cv.notify_all();
                })
                .wait()
                .map_err(|e| open_err("matching listener", e))?;
            let now = publisher
                .matching_status()
                .wait()
                .map_err(|e| open_err("matching status", e))?;
            let mut st = shared.lock();
            st.matching |= now.matching();
            st.ever_matched |= st.matching;
            Some(listener)
        } else {
            None
        };
        let s = shared.clone();
        thread::Builder::new()
            .name(format!("zenoh-pub {}", p.key))
            .spawn(move || {
                let _listener = listener;
                send_loop(&publisher, &s, wait_for_match)
            })
            .map_err(|e| TransportError::Open {
                channel: p.channel,
                reason: format!("sender thread for `{}`: {e}", p.key),
            })?;
        let (latest, queryable) = match latest {
            Some((value, epoch, q)) => (Some((value, epoch, 0)), Some(q)),
            None => (None, None),
        };
        Ok(Self {
            channel: p.channel,
            shared,
            publish_timeout: p.publish_timeout,
            max_message_bytes: p.max_message_bytes,
            latest,
            _queryable: queryable,
        })
    }

    fn check_failed(&self, st: &mut State) -> Result<(), TransportError> {
        match st.failed.take() {
            Some(reason) => Err(TransportError::Io {
                channel: self.channel,
                reason: format!("an earlier message was not sent: {reason}"),
            }),
            None => Ok(()),
        }
    }
}

fn send_loop(publisher: &::zenoh::pubsub::Publisher<'static>, s: &Shared, wait_for_match: bool) {
    loop {
        let out = {
            let mut st = s.lock();
            loop {
                if st.closed {
                    return;
                }
                if st.pending.is_some() && (st.matching || !wait_for_match) {
                    break;
                }
                st = s.cv.wait(st).unwrap_or_else(|e| e.into_inner());
            }
            st.busy = true;
            let out = st.pending.take().expect("checked above");
            s.cv.notify_all();
            out
        };
        let mut put = publisher.put(out.bytes);
        if let Some(seq) = out.seq {
            put = put.attachment(seq_to_bytes(seq).to_vec());
        }
        let result = put.wait();
        let mut st = s.lock();
        st.busy = false;
        if let Err(e) = result {
            st.failed = Some(e.to_string());
        }
        s.cv.notify_all();
    }
}

impl Publisher for ZenohPublisher {
    fn publish(
        &mut self,
        len: usize,
        fill: &mut dyn FnMut(&mut [u8]),
    ) -> Result<(), TransportError> {
        if len > self.max_message_bytes {
            return Err(TransportError::TooLarge {
                channel: self.channel,
                len,
                max: self.max_message_bytes,
            });
        }
        let start = Instant::now();
        {
            let mut st = self.shared.lock();
            self.check_failed(&mut st)?;
            if self.latest.is_none() {
                // A subscriber that is gone is not waited for (see above).
                while st.pending.is_some() && (st.matching || !st.ever_matched) {
                    let waited = start.elapsed();
                    if waited >= self.publish_timeout {
                        return Err(TransportError::Backpressure {
                            channel: self.channel,
                            waited,
                        });
                    }
                    st = self
                        .shared
                        .cv
                        .wait_timeout(st, self.publish_timeout - waited)
                        .unwrap_or_else(|e| e.into_inner())
                        .0;
                    self.check_failed(&mut st)?;
                }
            }
        }
        // Only this (exclusively borrowed) publisher fills the slot, so it
        // stays empty while the message is written outside the lock.
        let mut buf = vec![0u8; len];
        fill(&mut buf);
        let bytes = ZBytes::from(buf);
        let seq = match &mut self.latest {
            Some((value, epoch, counter)) => {
                *counter += 1;
                let seq = (*epoch, *counter);
                *value.lock().unwrap_or_else(|e| e.into_inner()) = Some((seq, bytes.clone()));
                Some(seq)
            }
            None => None,
        };
        // A message still in the slot here is superseded: a policy snapshot
        // (latest value), or one no subscriber is there for.
        let mut st = self.shared.lock();
        st.pending = Some(Outgoing { bytes, seq });
        self.shared.cv.notify_all();
        Ok(())
    }
}

impl Drop for ZenohPublisher {
    /// Gives the last message up to `publish_timeout` to reach zenoh
    /// (unless the subscribers have come and gone), then stops the sender
    /// thread (which finishes a `put` it is inside).
    fn drop(&mut self) {
        let deadline = Instant::now().checked_add(self.publish_timeout);
        let mut st = self.shared.lock();
        // Waits only while something can still go out: not for a
        // subscriber that has come and gone.
        while st.busy
            || (st.pending.is_some() && (st.matching || !st.ever_matched || self.latest.is_some()))
        {
            let now = Instant::now();
            let Some(deadline) = deadline.filter(|d| now < *d) else {
                break;
            };
            st = self
                .shared
                .cv
                .wait_timeout(st, deadline - now)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        st.closed = true;
        self.shared.cv.notify_all();
    }
}
