//! The in-process transport: the threads of one process share one
//! [`InProcTransport`] (a handle; clones share the same channels).
//!
//! | channel | storage | publish | receive |
//! |---|---|---|---|
//! | Trajectory, Control | one bounded FIFO per subscriber (`trajectory_capacity` / `control_capacity` messages) | waits while any subscriber's FIFO is full, up to `publish_timeout_ms`, then [`TransportError::Backpressure`] (queued nowhere) | oldest first, every message exactly once |
//! | Policy | one latest-value slot | replaces the slot, never waits | the newest message this subscriber has not seen (a new subscriber: the current one) |
//!
//! Waiting is a `Condvar` wait with a deadline (no spinning). A message is
//! one `Arc<[u8]>` shared by all subscribers: the one copy is `fill`
//! writing into it. [`Received::from_actor`] is the publisher's `actor_id`
//! (the process vouches for its own threads).

use super::{Channel, Publisher, Received, Subscriber, Transport, TransportError};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// Sizes and timeouts of an [`InProcTransport`].
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InProcConfig {
    /// Trajectory messages each subscriber buffers before publishers wait.
    /// Default 8.
    pub trajectory_capacity: usize,
    /// Control messages each subscriber buffers before publishers wait.
    /// Default 8.
    pub control_capacity: usize,
    /// How long a trajectory/control publish waits for room before it
    /// fails with [`TransportError::Backpressure`], ms. Default 2000.
    pub publish_timeout_ms: u64,
}

impl Default for InProcConfig {
    fn default() -> Self {
        InProcConfig {
            trajectory_capacity: 8,
            control_capacity: 8,
            publish_timeout_ms: 2000,
        }
    }
}

impl InProcConfig {
    /// Checks ranges; run after parsing and overrides.
    pub fn validate(&self) -> Result<(), TransportError> {
        for (key, value) in [
            ("trajectory_capacity", self.trajectory_capacity),
            ("control_capacity", self.control_capacity),
        ] {
            if value == 0 {
                return Err(TransportError::Setup {
                    reason: format!("transport.inproc.{key} = 0: must be >= 1"),
                });
            }
        }
        Ok(())
    }
}

/// One process's channels; clone the handle (or the `Arc<dyn Transport>`)
/// to share them between threads.
#[derive(Clone)]
pub struct InProcTransport {
    shared: Arc<Shared>,
}

struct Shared {
    trajectory: Fifo,
    control: Fifo,
    policy: Latest,
}

impl InProcTransport {
    /// Fresh channels, isolated from every other `InProcTransport::new`.
    pub fn new(config: InProcConfig) -> Result<Self, TransportError> {
        config.validate()?;
        let timeout = Duration::from_millis(config.publish_timeout_ms);
        Ok(InProcTransport {
            shared: Arc::new(Shared {
                trajectory: Fifo::new(Channel::Trajectory, config.trajectory_capacity, timeout),
                control: Fifo::new(Channel::Control, config.control_capacity, timeout),
                policy: Latest::default(),
            }),
        })
    }
}

impl Transport for InProcTransport {
    fn publisher(
        &self,
        channel: Channel,
        actor_id: Option<u32>,
    ) -> Result<Box<dyn Publisher>, TransportError> {
        Ok(Box::new(InProcPublisher {
            shared: self.shared.clone(),
            channel,
            actor_id,
        }))
    }

    fn subscriber(&self, channel: Channel) -> Result<Box<dyn Subscriber>, TransportError> {
        Ok(match channel {
            Channel::Policy => Box::new(PolicySubscriber {
                shared: self.shared.clone(),
                seen: 0,
            }),
            Channel::Trajectory | Channel::Control => {
                let fifo = self.shared.fifo(channel);
                let mut state = lock(&fifo.state);
                let id = state.next_id;
                state.next_id += 1;
                state.queues.push((id, VecDeque::new()));
                Box::new(FifoSubscriber {
                    shared: self.shared.clone(),
                    channel,
                    id,
                })
            }
        })
    }
}

impl Shared {
    fn fifo(&self, channel: Channel) -> &Fifo {
        match channel {
            Channel::Trajectory => &self.trajectory,
            Channel::Control => &self.control,
            Channel::Policy => unreachable!("the policy channel is a latest-value slot"),
        }
    }
}

/// A message and the actor that published it.
type Message = (Option<u32>, Arc<[u8]>);

/// Bounded FIFOs, one per subscriber.
struct Fifo {
    channel: Channel,
    capacity: usize,
    timeout: Duration,
    state: Mutex<FifoState>,
    /// Signalled when a message arrives.
    data: Condvar,
    /// Signalled when a subscriber takes a message or goes away.
    room: Condvar,
}

#[derive(Default)]
struct FifoState {
    next_id: u64,
    queues: Vec<(u64, VecDeque<Message>)>,
}

impl Fifo {
    fn new(channel: Channel, capacity: usize, timeout: Duration) -> Self {
        Fifo {
            channel,
            capacity,
            timeout,
            state: Mutex::new(FifoState::default()),
            data: Condvar::new(),
            room: Condvar::new(),
        }
    }

    fn publish(&self, message: Message) -> Result<(), TransportError> {
        let start = Instant::now();
        let deadline = start + self.timeout;
        let mut state = lock(&self.state);
        while state.queues.iter().any(|(_, q)| q.len() >= self.capacity) {
            let now = Instant::now();
            if now >= deadline {
                return Err(TransportError::Backpressure {
                    channel: self.channel,
                    waited: now - start,
                });
            }
            state = self
                .room
                .wait_timeout(state, deadline - now)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        for (_, queue) in &mut state.queues {
            queue.push_back(message.clone());
        }
        drop(state);
        self.data.notify_all();
        Ok(())
    }

    fn recv(&self, id: u64, timeout: Duration) -> Option<Message> {
        let deadline = Instant::now() + timeout;
        let mut state = lock(&self.state);
        loop {
            let queue = &mut state
                .queues
                .iter_mut()
                .find(|(i, _)| *i == id)
                .expect("a live subscriber keeps its queue")
                .1;
            if let Some(message) = queue.pop_front() {
                drop(state);
                self.room.notify_all();
                return Some(message);
            }
            let now = Instant::now();
            if now >= deadline {
                return None;
            }
            state = self
                .data
                .wait_timeout(state, deadline - now)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
    }
}

/// The policy channel's latest-value slot; `version` counts publishes.
#[derive(Default)]
struct Latest {
    slot: Mutex<(u64, Option<Message>)>,
    changed: Condvar,
}

/// A poisoned lock only means another thread panicked while holding it;
/// the queues themselves are always consistent.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

struct InProcPublisher {
    shared: Arc<Shared>,
    channel: Channel,
    actor_id: Option<u32>,
}

impl Publisher for InProcPublisher {
    fn publish(
        &mut self,
        len: usize,
        fill: &mut dyn FnMut(&mut [u8]),
    ) -> Result<(), TransportError> {
        let mut bytes = vec![0u8; len];
        fill(&mut bytes);
        let message = (self.actor_id, Arc::from(bytes));
        match self.channel {
            Channel::Policy => {
                let latest = &self.shared.policy;
                let mut slot = lock(&latest.slot);
                slot.0 += 1;
                slot.1 = Some(message);
                drop(slot);
                latest.changed.notify_all();
                Ok(())
            }
            channel => self.shared.fifo(channel).publish(message),
        }
    }
}

struct FifoSubscriber {
    shared: Arc<Shared>,
    channel: Channel,
    id: u64,
}

impl Subscriber for FifoSubscriber {
    fn recv(
        &mut self,
        timeout: Duration,
        f: &mut dyn FnMut(Received<'_>),
    ) -> Result<bool, TransportError> {
        match self.shared.fifo(self.channel).recv(self.id, timeout) {
            Some((from_actor, bytes)) => {
                f(Received {
                    bytes: &bytes,
                    from_actor,
                });
                Ok(true)
            }
            None => Ok(false),
        }
    }
}

impl Drop for FifoSubscriber {
    fn drop(&mut self) {
        let fifo = self.shared.fifo(self.channel);
        lock(&fifo.state).queues.retain(|(i, _)| *i != self.id);
        // Publishers waiting for this subscriber's room may go on.
        fifo.room.notify_all();
    }
}

struct PolicySubscriber {
    shared: Arc<Shared>,
    /// The version last lent to the callback (0: none yet).
    seen: u64,
}

impl Subscriber for PolicySubscriber {
    fn recv(
        &mut self,
        timeout: Duration,
        f: &mut dyn FnMut(Received<'_>),
    ) -> Result<bool, TransportError> {
        let latest = &self.shared.policy;
        let deadline = Instant::now() + timeout;
        let mut slot = lock(&latest.slot);
        loop {
            if let (version, Some(message)) = &*slot
                && *version > self.seen
            {
                self.seen = *version;
                let (from_actor, bytes) = message.clone();
                drop(slot);
                f(Received {
                    bytes: &bytes,
                    from_actor,
                });
                return Ok(true);
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(false);
            }
            slot = latest
                .changed
                .wait_timeout(slot, deadline - now)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
    }
}
