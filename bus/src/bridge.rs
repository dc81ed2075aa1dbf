//! The bridge: forwards a set of topics between the local iceoryx2 bus and zenoh, both ways.
//!
//! Why not the iceoryx2 zenoh tunnel crates (`iceoryx2-tunnel`, `iceoryx2-tunnel-zenoh`)?
//! They map iceoryx2 services onto zenoh keys derived from the service *hash* and forward
//! the raw shared-memory bytes, so a plain zenoh application (a lab's Python script) can
//! neither find a topic by a readable key nor decode its payload without our Rust layout;
//! they also call themselves prototypes and would pin us to their release cadence. Our
//! bridge costs a hundred lines, uses the same readable keys `sailbench/<rig>/<topic>` and
//! the documented postcard envelope as every other zenoh participant, and counts bad input
//! like every other subscriber.
//!
//! No echo: the zenoh side subscribes with `Locality::Remote`, so it never receives what this
//! bridge put on zenoh, and the iceoryx2 side ignores samples of the bridge's own iceoryx2
//! publishers. Headers are forwarded untouched, so time, sequence and source survive.

use std::time::Duration;

use sailbench_bus_schema::{dispatch_topic, topic_by_name, Message, NodeStateCode, Topic};

use crate::port::{Publisher, Subscriber};
use crate::{BackendKind, Bus, BusError, Node};

/// Forwarded counts per topic.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BridgeCounts {
    /// Topic name.
    pub topic: &'static str,
    /// iceoryx2 -> zenoh.
    pub to_zenoh: u64,
    /// zenoh -> iceoryx2.
    pub to_iceoryx2: u64,
}

trait Link: Send {
    fn pump(&mut self) -> Result<usize, BusError>;
    fn counts(&self) -> BridgeCounts;
}

struct TopicLink<M: Message> {
    topic: Topic<M>,
    from_iox: Subscriber<M>,
    to_zenoh: Publisher<M>,
    from_zenoh: Subscriber<M>,
    to_iox: Publisher<M>,
    counts: BridgeCounts,
}

impl<M: Message> Link for TopicLink<M> {
    fn pump(&mut self) -> Result<usize, BusError> {
        let mut moved = 0;
        while let Some(m) = self.from_iox.try_recv()? {
            self.to_zenoh.forward(&m)?;
            self.counts.to_zenoh += 1;
            moved += 1;
        }
        while let Some(m) = self.from_zenoh.try_recv()? {
            self.to_iox.forward(&m)?;
            self.counts.to_iceoryx2 += 1;
            moved += 1;
        }
        Ok(moved)
    }

    fn counts(&self) -> BridgeCounts {
        BridgeCounts {
            topic: self.topic.name(),
            ..self.counts.clone()
        }
    }
}

fn link<M: Message>(topic: Topic<M>, iox: &Node, zenoh: &Node) -> Result<Box<dyn Link>, BusError> {
    let to_iox = iox.publisher(topic)?;
    let mut from_iox = iox.subscriber(topic)?;
    from_iox.ignore_publisher(&to_iox);
    Ok(Box::new(TopicLink {
        topic,
        from_iox,
        to_zenoh: zenoh.publisher(topic)?,
        from_zenoh: zenoh.make_subscriber(topic, true)?,
        to_iox,
        counts: BridgeCounts::default(),
    }))
}

/// Forwards topics between an iceoryx2 bus and a zenoh bus.
pub struct Bridge {
    links: Vec<Box<dyn Link>>,
    _nodes: (Node, Node),
}

impl std::fmt::Debug for Bridge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bridge")
            .field("links", &self.links.len())
            .finish()
    }
}

impl Bridge {
    /// A bridge for the named topics (all topics but the lockstep ones if `topics` is empty).
    pub fn new(iox: &Bus, zenoh: &Bus, name: &str, topics: &[String]) -> Result<Self, BusError> {
        if iox.kind() != BackendKind::Iceoryx2 || zenoh.kind() != BackendKind::Zenoh {
            return Err(BusError::Config {
                key: "bridge".into(),
                value: format!("{} <-> {}", iox.kind().name(), zenoh.kind().name()),
                expected: "an iceoryx2 bus and a zenoh bus".into(),
            });
        }
        let iox_node = Node::new(iox, name)?;
        let zenoh_node = Node::new(zenoh, name)?;
        let names: Vec<&str> = if topics.is_empty() {
            sailbench_bus_schema::TOPICS
                .iter()
                .filter(|t| !t.name.starts_with("sys/"))
                .map(|t| t.name)
                .collect()
        } else {
            topics.iter().map(String::as_str).collect()
        };
        let mut links = Vec::with_capacity(names.len());
        for name in names {
            let info = topic_by_name(name).ok_or_else(|| BusError::Config {
                key: "bridge.topics".into(),
                value: name.into(),
                expected: format!(
                    "a topic of the schema ({})",
                    sailbench_bus_schema::topic_names()
                ),
            })?;
            let made = dispatch_topic!(info.index, |topic| link(topic, &iox_node, &zenoh_node));
            if let Some(l) = made {
                links.push(l?);
            }
        }
        Ok(Self {
            links,
            _nodes: (iox_node, zenoh_node),
        })
    }

    /// Forwards what is waiting on every link; returns how many messages moved.
    pub fn pump(&mut self) -> Result<usize, BusError> {
        let mut moved = 0;
        for l in &mut self.links {
            moved += l.pump()?;
        }
        Ok(moved)
    }

    /// Pumps until `stop` returns true, backing off from spinning to short sleeps when idle.
    /// Sends a heartbeat on both sides each wall-clock second.
    pub fn run(&mut self, mut stop: impl FnMut() -> bool) -> Result<(), BusError> {
        let mut idle: u32 = 0;
        let start = std::time::Instant::now();
        let mut beats = 0u64;
        while !stop() {
            let elapsed = start.elapsed();
            if elapsed.as_secs() >= beats {
                let t = elapsed.as_nanos() as u64;
                self._nodes.0.heartbeat(t, NodeStateCode::Running, false)?;
                self._nodes.1.heartbeat(t, NodeStateCode::Running, false)?;
                beats += 1;
            }
            if self.pump()? > 0 {
                idle = 0;
                continue;
            }
            idle = idle.saturating_add(1);
            // Yield rather than spin: on a 2-core machine the zenoh runtime threads need the
            // core to move the data we are waiting for.
            if idle < 20_000 {
                std::thread::yield_now();
            } else {
                std::thread::sleep(Duration::from_micros(100));
            }
        }
        Ok(())
    }

    /// Forwarded counts per topic.
    pub fn counts(&self) -> Vec<BridgeCounts> {
        self.links.iter().map(|l| l.counts()).collect()
    }
}
