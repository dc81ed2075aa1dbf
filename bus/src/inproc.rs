//! In-process backend: per-subscriber queues in one process, no shared memory, deterministic.

use std::any::Any;
use std::collections::VecDeque;
use std::sync::{Arc, Mutex, Weak};

use sailbench_bus_schema::{Message, TOPIC_SLOTS};

/// A subscriber queue holds at most this many messages; older ones are dropped first.
const QUEUE_LIMIT: usize = 1 << 16;

type Queue<M> = Arc<Mutex<VecDeque<M>>>;

/// The in-process switchboard: for each topic, the queues of its subscribers.
#[derive(Default)]
pub(crate) struct Hub {
    topics: Mutex<Vec<Vec<Box<dyn Any + Send>>>>,
}

impl std::fmt::Debug for Hub {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Hub")
    }
}

impl Hub {
    pub(crate) fn new() -> Self {
        Self {
            topics: Mutex::new((0..TOPIC_SLOTS).map(|_| Vec::new()).collect()),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<Vec<Box<dyn Any + Send>>>> {
        self.topics.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// Publishing end on one topic.
#[derive(Debug)]
pub(crate) struct PubPort {
    hub: Arc<Hub>,
    topic: usize,
}

impl PubPort {
    pub(crate) fn new(hub: &Arc<Hub>, topic: usize) -> Self {
        Self {
            hub: Arc::clone(hub),
            topic,
        }
    }

    pub(crate) fn send<M: Message>(&self, msg: &M) {
        let mut topics = self.hub.lock();
        let subs = &mut topics[self.topic];
        let mut dead = false;
        for q in subs.iter() {
            match q
                .downcast_ref::<Weak<Mutex<VecDeque<M>>>>()
                .and_then(Weak::upgrade)
            {
                Some(q) => {
                    let mut q = q.lock().unwrap_or_else(|p| p.into_inner());
                    if q.len() >= QUEUE_LIMIT {
                        q.pop_front();
                    }
                    q.push_back(*msg);
                }
                None => dead = true,
            }
        }
        // Dropped subscribers are swept only when one is found gone, not on every send.
        if dead {
            subs.retain(|q| {
                q.downcast_ref::<Weak<Mutex<VecDeque<M>>>>()
                    .is_some_and(|w| w.strong_count() > 0)
            });
        }
    }
}

/// Receiving end on one topic.
#[derive(Debug)]
pub(crate) struct SubPort<M> {
    queue: Queue<M>,
}

impl<M: Message> SubPort<M> {
    pub(crate) fn new(hub: &Arc<Hub>, topic: usize) -> Self {
        let queue: Queue<M> = Arc::new(Mutex::new(VecDeque::new()));
        hub.lock()[topic].push(Box::new(Arc::downgrade(&queue)));
        Self { queue }
    }

    /// Moves every queued message to the end of `into` under one lock.
    pub(crate) fn take_all(&self, into: &mut VecDeque<M>) -> usize {
        let mut q = self.queue.lock().unwrap_or_else(|p| p.into_inner());
        let n = q.len();
        into.extend(q.drain(..));
        n
    }

    pub(crate) fn try_recv(&self) -> Option<M> {
        self.queue
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .pop_front()
    }
}
