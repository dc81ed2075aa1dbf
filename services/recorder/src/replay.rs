//! Putting a recording back on the bus.

use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx};
use sailbench_bus_schema::{
    dispatch_topic, topic_by_name, Message, Topic, HEARTBEAT, STEP_DONE, TICK, TOPICS, TOPIC_COUNT,
};

use crate::read::Recording;

/// Why a replay failed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A topic filter names no topic of the schema.
    #[error("--topic '{topic}': not a topic of the schema (expected one of {list})", list = TOPICS.iter().map(|t| t.name).collect::<Vec<_>>().join(", "))]
    UnknownTopic {
        /// The name given.
        topic: String,
    },
    /// A topic filter names a clock topic, which a replay never publishes.
    #[error(
        "--topic '{topic}': clock and heartbeat topics are not replayed (the live clock owns them)"
    )]
    ClockTopic {
        /// The name given.
        topic: String,
    },
    /// A recorded payload does not decode as its topic's message.
    #[error("topic '{topic}', message {index} (log time {log_time} ns): {reason}")]
    Decode {
        /// Topic name.
        topic: String,
        /// Index of the message in the file.
        index: usize,
        /// Its log time.
        log_time: u64,
        /// What is wrong.
        reason: String,
    },
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
}

/// Which recorded messages a replay publishes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReplayFilter {
    /// Topic names; empty: every recorded topic except the clock's and heartbeats.
    pub topics: Vec<String>,
    /// Node ids (`sailbench_bus::node_id`) whose messages are left out, e.g. the services
    /// under test, whose outputs the replay must not duplicate.
    pub exclude_sources: Vec<u32>,
}

fn never_replayed(index: usize) -> bool {
    index == TICK.index || index == STEP_DONE.index || index == HEARTBEAT.index
}

impl ReplayFilter {
    /// The topic indices to publish.
    pub fn topic_indices(&self) -> Result<Vec<usize>, ReplayError> {
        if self.topics.is_empty() {
            return Ok((0..TOPIC_COUNT).filter(|&i| !never_replayed(i)).collect());
        }
        let mut out = Vec::new();
        for name in &self.topics {
            let t = topic_by_name(name).ok_or_else(|| ReplayError::UnknownTopic {
                topic: name.clone(),
            })?;
            if never_replayed(t.index) {
                return Err(ReplayError::ClockTopic {
                    topic: name.clone(),
                });
            }
            out.push(t.index);
        }
        Ok(out)
    }
}

/// A publisher of some topic, its type erased (a `Publisher<M>`).
type AnyPort = Box<dyn std::any::Any + Send>;

/// A decoded message ready to go out on its topic's port.
trait Ready: Send {
    fn source(&self) -> u32;
    fn publish(&self, port: &mut AnyPort) -> Result<(), BusError>;
}

impl<M: Message> Ready for M {
    fn source(&self) -> u32 {
        self.header().source
    }
    fn publish(&self, port: &mut AnyPort) -> Result<(), BusError> {
        match port.downcast_mut::<Publisher<M>>() {
            Some(p) => p.republish(self),
            None => Ok(()),
        }
    }
}

/// Decodes a payload of the given message encoding.
type Decoder = fn(&str, &[u8]) -> Result<Box<dyn Ready>, String>;

fn decode_as<M: Message>(encoding: &str, data: &[u8]) -> Result<Box<dyn Ready>, String> {
    let m: M = crate::cdr::decode(encoding, data)?;
    Ok(Box::new(m))
}

fn port_of<M: Message>(node: &Node, topic: Topic<M>) -> Result<(AnyPort, Decoder), BusError> {
    Ok((Box::new(node.publisher(topic)?), decode_as::<M>))
}

/// Publishes recorded messages with their original headers (time, source, sequence).
///
/// In lockstep, [`Service::step`] of step k publishes the messages whose log time lies in
/// `[now, now + dt)`: those the original run published in step k, so the services under
/// test see each in the same step as in the recording. [`Replayer::publish_until`] serves
/// free-running replays paced by the caller.
pub struct Replayer {
    ports: Vec<Option<AnyPort>>,
    queue: Vec<(u64, usize, Box<dyn Ready>)>,
    next: usize,
}

impl std::fmt::Debug for Replayer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Replayer")
            .field("messages", &self.queue.len())
            .field("next", &self.next)
            .finish()
    }
}

impl Replayer {
    /// A replayer on `node` of the messages of `rec` that pass `filter`, every payload
    /// decoded up front (a bad one fails here, naming it).
    pub fn new(node: &Node, rec: &Recording, filter: &ReplayFilter) -> Result<Self, ReplayError> {
        let wanted = filter.topic_indices()?;
        let mut ports: Vec<Option<AnyPort>> = (0..TOPIC_COUNT).map(|_| None).collect();
        let mut decoders: Vec<Option<Decoder>> = vec![None; TOPIC_COUNT];
        let mut by_channel = std::collections::BTreeMap::new();
        for c in rec.channels.values() {
            let Some(t) = topic_by_name(&c.topic) else {
                continue;
            };
            if !wanted.contains(&t.index) {
                continue;
            }
            if ports[t.index].is_none() {
                if let Some(made) = dispatch_topic!(t.index, |topic| port_of(node, topic)) {
                    let (port, decoder) = made?;
                    ports[t.index] = Some(port);
                    decoders[t.index] = Some(decoder);
                }
            }
            by_channel.insert(c.id, (t.index, c.message_encoding.as_str()));
        }
        let mut queue = Vec::new();
        for (index, m) in rec.messages.iter().enumerate() {
            let Some(&(topic, encoding)) = by_channel.get(&m.channel_id) else {
                continue;
            };
            let Some(decode) = decoders[topic] else {
                continue;
            };
            let ready = decode(encoding, &m.data).map_err(|reason| ReplayError::Decode {
                topic: TOPICS[topic].name.to_string(),
                index,
                log_time: m.log_time,
                reason,
            })?;
            if filter.exclude_sources.contains(&ready.source()) {
                continue;
            }
            queue.push((m.log_time, topic, ready));
        }
        // Stable: messages of one time keep their recorded order.
        queue.sort_by_key(|(t, _, _)| *t);
        Ok(Self {
            ports,
            queue,
            next: 0,
        })
    }

    /// Messages to publish in all.
    pub fn len(&self) -> usize {
        self.queue.len()
    }

    /// True when there is nothing to publish.
    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }

    /// Messages published so far.
    pub fn published(&self) -> usize {
        self.next
    }

    /// Log time of the next message, if any is left.
    pub fn next_time(&self) -> Option<u64> {
        self.queue.get(self.next).map(|(t, _, _)| *t)
    }

    /// Log time of the last message.
    pub fn last_time(&self) -> Option<u64> {
        self.queue.last().map(|(t, _, _)| *t)
    }

    /// Publishes every message with a log time before `end_ns` not published yet; returns
    /// how many.
    pub fn publish_until(&mut self, end_ns: u64) -> Result<usize, BusError> {
        let start = self.next;
        while let Some((t, topic, ready)) = self.queue.get(self.next) {
            if *t >= end_ns {
                break;
            }
            if let Some(port) = self.ports[*topic].as_mut() {
                ready.publish(port)?;
            }
            self.next += 1;
        }
        Ok(self.next - start)
    }
}

impl Service for Replayer {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        self.publish_until(ctx.now_ns.saturating_add(ctx.dt_ns))?;
        Ok(())
    }
}
