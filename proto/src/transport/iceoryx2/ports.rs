//! The ports behind [`super::Iceoryx2Transport`]: a reliable publisher
//! (trajectory, control), a latest-value publisher (policy) and one
//! subscriber type for all three channels.

use super::{ChannelServices, Ipc};
use crate::transport::{Channel, Iceoryx2Config, Publisher, Received, Subscriber, TransportError};
use ::iceoryx2::port::listener::{Listener, ListenerWaitError};
use ::iceoryx2::port::notifier::Notifier;
use ::iceoryx2::port::update_connections::UpdateConnections;
use ::iceoryx2::port::{BackpressureAction, BackpressureInfo, SendError};
use ::iceoryx2::prelude::{AllocationStrategy, BackpressureStrategy, PortFactory};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

type DataPublisher = ::iceoryx2::port::publisher::Publisher<Ipc, [u8], ()>;
type DataSubscriber = ::iceoryx2::port::subscriber::Subscriber<Ipc, [u8], ()>;

fn open_err(channel: Channel, what: &str, e: impl std::fmt::Debug) -> TransportError {
    TransportError::Open {
        channel,
        reason: format!("iceoryx2 {what}: {e:?}"),
    }
}

/// Loans `len` bytes of the publisher's shared memory, lets `fill` write
/// them in place and sends them; the number of subscribers reached.
/// `UnableToDeliver` (the backpressure handler gave up) becomes
/// [`TransportError::Backpressure`], waited since `start`.
fn loan_fill_send(
    publisher: &DataPublisher,
    channel: Channel,
    max: usize,
    (len, start): (usize, Instant),
    fill: &mut dyn FnMut(&mut [u8]),
) -> Result<usize, TransportError> {
    if len > max {
        return Err(TransportError::TooLarge { channel, len, max });
    }
    let mut sample = publisher
        .loan_slice_uninit(len)
        .map_err(|e| TransportError::Io {
            channel,
            reason: format!("loaning {len} bytes of shared memory: {e:?}"),
        })?;
    let payload = sample.payload_mut();
    // SAFETY: `payload` is `len` bytes of a mapped shared-memory segment;
    // the kernel zero-filled its pages and earlier messages overwrote
    // them, so every byte holds a value (stale ones, as the trait's
    // `fill` contract says). `[MaybeUninit<u8>]` and `[u8]` share layout.
    let bytes = unsafe { std::slice::from_raw_parts_mut(payload.as_mut_ptr().cast::<u8>(), len) };
    fill(bytes);
    // SAFETY: every byte is initialised (see above).
    let sample = unsafe { sample.assume_init() };
    sample.send().map_err(|e| match e {
        SendError::UnableToDeliver => TransportError::Backpressure {
            channel,
            waited: start.elapsed(),
        },
        e => TransportError::Io {
            channel,
            reason: format!("sending {len} bytes: {e:?}"),
        },
    })
}

/// Trajectory and control: waits for room, never overflows.
pub(super) struct ReliablePublisher {
    services: Arc<ChannelServices>,
    publisher: DataPublisher,
    sent: Notifier<Ipc>,
    /// `…/taken`: a subscriber took a message (shared with the
    /// backpressure handler).
    taken: Arc<Listener<Ipc>>,
    timeout: Duration,
    max_bytes: usize,
}

impl ReliablePublisher {
    pub(super) fn new(
        services: &Arc<ChannelServices>,
        config: &Iceoryx2Config,
    ) -> Result<Self, TransportError> {
        let channel = services.channel;
        let taken = Arc::new(
            services
                .back
                .listener_builder()
                .create()
                .map_err(|e| open_err(channel, "listener on …/taken", e))?,
        );
        let timeout = config.publish_timeout();
        // iceoryx2 calls this while a connected subscriber's buffer is
        // full, again after each `Retry` while it still is. Sleeping on
        // `…/taken` makes the wait event-driven; the timeout bounds it.
        let on_full = {
            let taken = taken.clone();
            move |info: &BackpressureInfo| {
                if info.elapsed_time >= timeout {
                    return BackpressureAction::DiscardDataAndFail;
                }
                // An interrupted or failed wait just means looking again.
                let _ = taken.timed_wait(|_| {}, timeout - info.elapsed_time);
                BackpressureAction::Retry
            }
        };
        let publisher = services
            .data
            .publisher_builder()
            .initial_max_slice_len(config.initial_message_bytes)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_loaned_samples(1)
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .set_backpressure_handler(on_full)
            .create()
            .map_err(|e| open_err(channel, "publisher", e))?;
        let sent = services
            .sent
            .notifier_builder()
            .create()
            .map_err(|e| open_err(channel, "notifier on …/sent", e))?;
        Ok(ReliablePublisher {
            services: services.clone(),
            publisher,
            sent,
            taken,
            timeout,
            max_bytes: config.max_message_bytes,
        })
    }
}

impl Publisher for ReliablePublisher {
    fn publish(
        &mut self,
        len: usize,
        fill: &mut dyn FnMut(&mut [u8]),
    ) -> Result<(), TransportError> {
        let channel = self.services.channel;
        let start = Instant::now();
        loop {
            let subscribers = || self.services.data.dynamic_config().number_of_subscribers();
            let before = subscribers();
            let reached =
                loan_fill_send(&self.publisher, channel, self.max_bytes, (len, start), fill)?;
            // A lost wake-up only delays the message (it is in the
            // buffers) until the subscriber's next look; iceoryx2 reports
            // per-listener failures itself.
            let _ = self.sent.notify();
            // Subscribers that came or went during the send do not count.
            if reached >= before.min(subscribers()) {
                return Ok(());
            }
            // A subscriber connects its end of a connection only when it
            // next receives; until then iceoryx2 fills its buffer and then
            // skips it (no backpressure handler call). Wait until it takes
            // a message, then send again (with several subscribers, the
            // others get this message twice).
            let waited = start.elapsed();
            if waited >= self.timeout {
                return Err(TransportError::Backpressure { channel, waited });
            }
            let _ = self.taken.timed_wait(|_| {}, self.timeout - waited);
        }
    }
}

/// Policy: overflows (never waits); a helper thread hands the latest
/// snapshot to subscribers that join later.
pub(super) struct PolicyPublisher {
    publisher: Arc<DataPublisher>,
    sent: Arc<Notifier<Ipc>>,
    stop: Arc<AtomicBool>,
    /// Wakes the helper (on `policy/joined`) to stop it.
    wake_helper: Notifier<Ipc>,
    helper: Option<JoinHandle<()>>,
    max_bytes: usize,
}

impl PolicyPublisher {
    pub(super) fn new(
        services: &ChannelServices,
        config: &Iceoryx2Config,
    ) -> Result<Self, TransportError> {
        let channel = services.channel;
        let joined = services
            .back
            .listener_builder()
            .create()
            .map_err(|e| open_err(channel, "listener on policy/joined", e))?;
        let publisher = Arc::new(
            services
                .data
                .publisher_builder()
                .initial_max_slice_len(config.initial_message_bytes)
                .allocation_strategy(AllocationStrategy::PowerOfTwo)
                .max_loaned_samples(1)
                .create()
                .map_err(|e| open_err(channel, "publisher", e))?,
        );
        let notifier = || {
            services
                .sent
                .notifier_builder()
                .create()
                .map_err(|e| open_err(channel, "notifier", e))
        };
        let sent = Arc::new(notifier()?);
        let wake_helper = services
            .back
            .notifier_builder()
            .create()
            .map_err(|e| open_err(channel, "notifier on policy/joined", e))?;
        let stop = Arc::new(AtomicBool::new(false));
        let helper = {
            let (publisher, sent, stop) = (publisher.clone(), sent.clone(), stop.clone());
            std::thread::Builder::new()
                .name("policy-history".into())
                .spawn(move || hand_over_history(&joined, &publisher, &sent, &stop))
                .map_err(|e| open_err(channel, "policy history thread", e))?
        };
        Ok(PolicyPublisher {
            publisher,
            sent,
            stop,
            wake_helper,
            helper: Some(helper),
            max_bytes: config.max_message_bytes,
        })
    }
}

/// iceoryx2 delivers a publisher's history to a new subscriber when the
/// publisher next updates its connections, which it otherwise only does
/// when it sends. A joining subscriber notifies `policy/joined`; this
/// connects it (handing over the latest snapshot) and wakes it.
fn hand_over_history(
    joined: &Listener<Ipc>,
    publisher: &DataPublisher,
    sent: &Notifier<Ipc>,
    stop: &AtomicBool,
) {
    while !stop.load(Ordering::Acquire) {
        match joined.blocking_wait(|_| {}) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
            // A broken listener: late subscribers get the next snapshot.
            Err(_) => return,
        }
        if stop.load(Ordering::Acquire) {
            return;
        }
        let _ = publisher.update_connections();
        let _ = sent.notify();
    }
}

impl Publisher for PolicyPublisher {
    fn publish(
        &mut self,
        len: usize,
        fill: &mut dyn FnMut(&mut [u8]),
    ) -> Result<(), TransportError> {
        let start = Instant::now();
        loan_fill_send(
            &self.publisher,
            Channel::Policy,
            self.max_bytes,
            (len, start),
            fill,
        )?;
        let _ = self.sent.notify();
        Ok(())
    }
}

impl Drop for PolicyPublisher {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        // Join only a helper that was woken; one that could not be is
        // left blocked (it holds nothing but reference counts).
        if self.wake_helper.notify().is_ok()
            && let Some(helper) = self.helper.take()
        {
            let _ = helper.join();
        }
    }
}

/// A subscriber on any channel; sleeps on `…/sent` between messages.
pub(super) struct IoxSubscriber {
    channel: Channel,
    subscriber: DataSubscriber,
    wake: Listener<Ipc>,
    /// Trajectory/control: tells blocked publishers a message was taken.
    taken: Option<Notifier<Ipc>>,
}

impl IoxSubscriber {
    pub(super) fn new(
        services: &ChannelServices,
        config: &Iceoryx2Config,
    ) -> Result<Self, TransportError> {
        let channel = services.channel;
        let policy = channel == Channel::Policy;
        let subscriber = services
            .data
            .subscriber_builder()
            .buffer_size(if policy { 1 } else { config.subscriber_buffer })
            .create()
            .map_err(|e| open_err(channel, "subscriber", e))?;
        let wake = services
            .sent
            .listener_builder()
            .create()
            .map_err(|e| open_err(channel, "listener on …/sent", e))?;
        let back = services
            .back
            .notifier_builder()
            .create()
            .map_err(|e| open_err(channel, "notifier", e))?;
        let taken = if policy {
            // Publishers hand this subscriber the latest snapshot.
            back.notify()
                .map_err(|e| open_err(channel, "notifying policy/joined", e))?;
            None
        } else {
            Some(back)
        };
        Ok(IoxSubscriber {
            channel,
            subscriber,
            wake,
            taken,
        })
    }
}

impl Subscriber for IoxSubscriber {
    fn recv(
        &mut self,
        timeout: Duration,
        f: &mut dyn FnMut(Received<'_>),
    ) -> Result<bool, TransportError> {
        let deadline = Instant::now() + timeout;
        loop {
            let sample = self.subscriber.receive().map_err(|e| TransportError::Io {
                channel: self.channel,
                reason: format!("receiving: {e:?}"),
            })?;
            if let Some(sample) = sample {
                // The buffer slot is free now: a blocked publisher may go
                // on while `f` reads.
                if let Some(taken) = &self.taken {
                    let _ = taken.notify();
                }
                f(Received {
                    bytes: sample.payload(),
                    from_actor: None,
                });
                return Ok(true);
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(false);
            }
            match self.wake.timed_wait(|_| {}, deadline - now) {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => {
                    return Err(TransportError::Io {
                        channel: self.channel,
                        reason: format!("waiting for a message: {e:?}"),
                    });
                }
            }
        }
    }
}
