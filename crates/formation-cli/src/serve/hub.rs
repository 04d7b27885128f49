//! What the simulation thread, the WebSocket sessions and the page server share: the
//! channel list, the connected clients and their subscriptions, the last message of each
//! channel, who holds control, and the operator's inputs on their way to the simulation.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, Sender, SyncSender, TrySendError};
use std::sync::{Arc, Mutex, MutexGuard};

use super::control::Arbiter;
use super::protocol::{self, Channel};
use super::topics::id;

/// Frames a client may have queued before newer ones are dropped for it.
const CLIENT_QUEUE: usize = 64;

/// One publish tick's messages, shared by every client.
#[derive(Debug)]
pub struct Batch {
    /// Simulated time (ns): the log time of every message, and the server time.
    pub time_ns: u64,
    /// `(channel id, JSON payload)`.
    pub items: Vec<(u32, Arc<Vec<u8>>)>,
}

/// An operator input on its way to the simulation thread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input {
    /// A checked velocity command (m/s) from the client holding control.
    Velocity([f64; 2]),
    /// The client holding control disconnected.
    OperatorLeft,
}

/// A channel's last message: log time (ns) and payload.
type Kept = Option<(u64, Arc<Vec<u8>>)>;

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic elsewhere must not take the server down with it.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The shared state.
#[derive(Debug)]
pub struct Hub {
    /// `serverInfo`, as sent.
    pub server_info: String,
    /// `advertise`, as sent.
    pub advertise: String,
    /// The scenario's `sim.v_max` (m/s; 0 = none).
    pub v_max: f64,
    /// Who holds control.
    pub arbiter: Arbiter,
    /// Set on Ctrl-C: sessions close, listeners stop.
    pub shutdown: AtomicBool,
    clients: Mutex<Vec<(u64, SyncSender<Arc<Batch>>)>>,
    subscribers: [AtomicUsize; id::COUNT],
    latest: Mutex<[Kept; id::COUNT]>,
    inputs: Mutex<Sender<Input>>,
    next_client: AtomicU64,
    dropped: AtomicU64,
    refused: AtomicU64,
}

impl Hub {
    /// A hub for `channels`; the operator's inputs come out of the returned receiver.
    pub fn new(channels: Vec<Channel>, name: &str, v_max: f64) -> (Self, Receiver<Input>) {
        let (tx, rx) = std::sync::mpsc::channel();
        let session = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_millis().to_string())
            .unwrap_or_default();
        let hub = Self {
            server_info: protocol::server_info(name, &session),
            advertise: protocol::advertise(&channels),
            v_max,
            arbiter: Arbiter::default(),
            shutdown: AtomicBool::new(false),
            clients: Mutex::new(Vec::new()),
            subscribers: std::array::from_fn(|_| AtomicUsize::new(0)),
            latest: Mutex::new(std::array::from_fn(|_| None)),
            inputs: Mutex::new(tx),
            next_client: AtomicU64::new(1),
            dropped: AtomicU64::new(0),
            refused: AtomicU64::new(0),
        };
        (hub, rx)
    }

    /// Registers a client: its id and the queue its batches arrive on.
    pub fn join(&self) -> (u64, Receiver<Arc<Batch>>) {
        let id = self.next_client.fetch_add(1, Ordering::Relaxed);
        let (tx, rx) = std::sync::mpsc::sync_channel(CLIENT_QUEUE);
        lock(&self.clients).push((id, tx));
        (id, rx)
    }

    /// Unregisters client `id`; `subscribed` are the channels it still subscribed to.
    pub fn leave(&self, id: u64, subscribed: impl IntoIterator<Item = u32>) {
        lock(&self.clients).retain(|(c, _)| *c != id);
        for ch in subscribed {
            self.unsubscribed(ch);
        }
        if self.arbiter.release(id) {
            self.send(Input::OperatorLeft);
        }
    }

    /// Connected clients.
    pub fn clients(&self) -> usize {
        lock(&self.clients).len()
    }

    /// Whether `channel` is one of ours.
    pub fn has_channel(&self, channel: u32) -> bool {
        (1..=id::COUNT as u32).contains(&channel)
    }

    /// A client subscribed to `channel`; returns the channel's last message, to send at once.
    pub fn subscribed(&self, channel: u32) -> Kept {
        let k = channel.checked_sub(1)? as usize;
        self.subscribers.get(k)?.fetch_add(1, Ordering::Relaxed);
        lock(&self.latest).get(k).cloned().flatten()
    }

    /// A client unsubscribed from `channel`.
    pub fn unsubscribed(&self, channel: u32) {
        if let Some(n) = channel.checked_sub(1).and_then(|k| self.subscribers.get(k as usize)) {
            let _ = n.fetch_update(Ordering::Relaxed, Ordering::Relaxed, |v| v.checked_sub(1));
        }
    }

    /// Which channels someone subscribes to, by id − 1.
    pub fn wanted(&self) -> [bool; id::COUNT] {
        std::array::from_fn(|k| self.subscribers[k].load(Ordering::Relaxed) > 0)
    }

    /// Remembers `payload` as `channel`'s last message (sent to late subscribers).
    pub fn keep(&self, channel: u32, time_ns: u64, payload: Arc<Vec<u8>>) {
        let mut latest = lock(&self.latest);
        if let Some(slot) = channel.checked_sub(1).and_then(|k| latest.get_mut(k as usize)) {
            *slot = Some((time_ns, payload));
        }
    }

    /// Sends a batch to every client; a client whose queue is full misses it.
    pub fn publish(&self, batch: Batch) {
        for (ch, payload) in &batch.items {
            self.keep(*ch, batch.time_ns, payload.clone());
        }
        let batch = Arc::new(batch);
        let mut clients = lock(&self.clients);
        clients.retain(|(_, tx)| match tx.try_send(batch.clone()) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(TrySendError::Disconnected(_)) => false,
        });
    }

    /// Passes an operator input to the simulation thread.
    pub fn send(&self, input: Input) {
        // The receiver lives as long as the simulation loop; after it, inputs do not matter.
        let _ = lock(&self.inputs).send(input);
    }

    /// Counts a frame dropped for a slow client.
    pub fn dropped_frame(&self) {
        self.dropped.fetch_add(1, Ordering::Relaxed);
    }

    /// Counts a refused command.
    pub fn refused(&self) {
        self.refused.fetch_add(1, Ordering::Relaxed);
    }

    /// `(dropped frames, refused commands)` so far.
    pub fn counters(&self) -> (u64, u64) {
        (self.dropped.load(Ordering::Relaxed), self.refused.load(Ordering::Relaxed))
    }

    /// Whether the server is stopping.
    pub fn stopping(&self) -> bool {
        self.shutdown.load(Ordering::Relaxed)
    }
}
