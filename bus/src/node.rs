//! A node: one service's presence on the bus, the factory of its ports, its heartbeat.

use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use sailbench_bus_schema::{
    fnv1a64, Header, Heartbeat, Message, NodeStateCode, Topic, HEARTBEAT, TOPIC_SLOTS,
};

use crate::port::{Publisher, Subscriber};
use crate::{Bus, BusError};

/// The 32-bit node id carried in every header: FNV-1a of the node name, folded.
pub fn node_id(name: &str) -> u32 {
    let h = fnv1a64(0xcbf2_9ce4_8422_2325, name.as_bytes());
    (h ^ (h >> 32)) as u32
}

/// State shared between a node and its ports.
#[derive(Debug)]
pub(crate) struct NodeShared {
    published: [AtomicU64; TOPIC_SLOTS],
    watermarks: [AtomicU64; TOPIC_SLOTS],
    pub_mask: AtomicU32,
    sub_mask: AtomicU32,
    /// Published topics whose publisher knows a matching subscriber.
    matched_mask: AtomicU32,
    lockstep: AtomicBool,
    timeout_ms: AtomicU64,
}

impl NodeShared {
    fn new() -> Self {
        Self {
            published: std::array::from_fn(|_| AtomicU64::new(0)),
            watermarks: std::array::from_fn(|_| AtomicU64::new(0)),
            pub_mask: AtomicU32::new(0),
            sub_mask: AtomicU32::new(0),
            matched_mask: AtomicU32::new(0),
            lockstep: AtomicBool::new(false),
            timeout_ms: AtomicU64::new(10_000),
        }
    }

    pub(crate) fn count_published(&self, topic: usize) {
        self.published[topic].fetch_add(1, Ordering::Relaxed);
    }

    #[inline]
    pub(crate) fn watermark(&self, topic: usize) -> u64 {
        if self.lockstep.load(Ordering::Relaxed) {
            self.watermarks[topic].load(Ordering::Relaxed)
        } else {
            0
        }
    }

    /// Marks whether the publisher of `topic` knows a matching subscriber.
    pub(crate) fn set_matched(&self, topic: usize, matched: bool) {
        if matched {
            self.matched_mask.fetch_or(1 << topic, Ordering::Relaxed);
        } else {
            self.matched_mask
                .fetch_and(!(1 << topic), Ordering::Relaxed);
        }
    }

    pub(crate) fn lockstep_timeout(&self) -> Duration {
        Duration::from_millis(self.timeout_ms.load(Ordering::Relaxed))
    }
}

/// One service's presence on the bus.
pub struct Node {
    name: String,
    id: u32,
    bus: Bus,
    shared: Arc<NodeShared>,
    heartbeat: Publisher<Heartbeat>,
}

impl std::fmt::Debug for Node {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Node")
            .field("name", &self.name)
            .field("id", &format_args!("{:08x}", self.id))
            .finish()
    }
}

impl Node {
    /// Joins the bus as `name` (at most 32 bytes, unique per run).
    pub fn new(bus: &Bus, name: &str) -> Result<Self, BusError> {
        if name.is_empty() || name.len() > 32 {
            return Err(BusError::Config {
                key: "node name".into(),
                value: name.into(),
                expected: "1 to 32 bytes".into(),
            });
        }
        let shared = Arc::new(NodeShared::new());
        let id = node_id(name);
        let heartbeat =
            Publisher::new(HEARTBEAT, bus.pub_port(HEARTBEAT)?, id, Arc::clone(&shared));
        shared
            .pub_mask
            .fetch_or(1 << HEARTBEAT.index, Ordering::Relaxed);
        Ok(Self {
            name: name.to_string(),
            id,
            bus: bus.clone(),
            shared,
            heartbeat,
        })
    }

    /// Node name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Node id (see [`node_id`]).
    pub fn id(&self) -> u32 {
        self.id
    }

    /// The bus this node is on.
    pub fn bus(&self) -> &Bus {
        &self.bus
    }

    /// A publisher on `topic`.
    pub fn publisher<M: Message>(&self, topic: Topic<M>) -> Result<Publisher<M>, BusError> {
        let mut inner = self.bus.pub_port(topic)?;
        self.shared
            .pub_mask
            .fetch_or(1 << topic.index, Ordering::Relaxed);
        // zenoh routes a message only to subscribers its tables already hold; the lockstep
        // clock starts once every publisher has seen its subscribers.
        let shared = Arc::clone(&self.shared);
        let index = topic.index;
        inner.watch_routes(move |routed| shared.set_matched(index, routed))?;
        Ok(Publisher::new(
            topic,
            inner,
            self.id,
            Arc::clone(&self.shared),
        ))
    }

    /// A subscriber on `topic`.
    pub fn subscriber<M: Message>(&self, topic: Topic<M>) -> Result<Subscriber<M>, BusError> {
        self.make_subscriber(topic, false)
    }

    pub(crate) fn make_subscriber<M: Message>(
        &self,
        topic: Topic<M>,
        remote_only: bool,
    ) -> Result<Subscriber<M>, BusError> {
        let inner = self.bus.sub_port(topic, remote_only)?;
        self.shared
            .sub_mask
            .fetch_or(1 << topic.index, Ordering::Relaxed);
        let mut sub = Subscriber::new(
            topic,
            inner,
            Arc::clone(self.bus.stats()),
            Arc::clone(&self.shared),
        );
        sub.set_loss(self.bus.loss_for(topic.index, self.id));
        Ok(sub)
    }

    /// Sends a heartbeat stamped `time_ns`.
    pub fn heartbeat(
        &mut self,
        time_ns: u64,
        state: NodeStateCode,
        lockstep: bool,
    ) -> Result<(), BusError> {
        let mut node_name = [0u8; 32];
        node_name[..self.name.len()].copy_from_slice(self.name.as_bytes());
        let hb = Heartbeat {
            header: Header::at(time_ns),
            node_name,
            pid: std::process::id(),
            publishes: self.shared.pub_mask.load(Ordering::Relaxed),
            subscribes: self.shared.sub_mask.load(Ordering::Relaxed),
            state: state.code(),
            lockstep,
        };
        self.heartbeat.publish(time_ns, hb)
    }

    /// Bits per topic index: published, subscribed, and published with a known subscriber.
    pub fn masks(&self) -> (u32, u32, u32) {
        (
            self.shared.pub_mask.load(Ordering::Relaxed),
            self.shared.sub_mask.load(Ordering::Relaxed),
            self.shared.matched_mask.load(Ordering::Relaxed),
        )
    }

    /// Per topic, messages this node published since it started.
    pub fn published_counts(&self) -> [u64; TOPIC_SLOTS] {
        std::array::from_fn(|i| self.shared.published[i].load(Ordering::Relaxed))
    }

    /// Enters lockstep: [`Subscriber::drain`] waits for the watermarks set per tick.
    pub(crate) fn set_lockstep(&self, on: bool, timeout: Duration) {
        self.shared.lockstep.store(on, Ordering::Relaxed);
        self.shared
            .timeout_ms
            .store(timeout.as_millis() as u64, Ordering::Relaxed);
    }

    pub(crate) fn set_watermarks(&self, watermarks: &[u64; TOPIC_SLOTS]) {
        for (slot, w) in self.shared.watermarks.iter().zip(watermarks) {
            slot.store(*w, Ordering::Relaxed);
        }
    }
}

/// The name carried in a heartbeat, as text.
pub fn heartbeat_name(hb: &Heartbeat) -> String {
    let end = hb.node_name.iter().position(|&b| b == 0).unwrap_or(32);
    String::from_utf8_lossy(&hb.node_name[..end]).into_owned()
}
