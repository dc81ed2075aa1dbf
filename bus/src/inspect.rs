//! Looking at a running bench, as `iox2`'s verbs look at an iceoryx2 system: the live nodes
//! (from their heartbeats, and on zenoh their links), the topics' traffic over a window, and
//! the messages of one topic. What `sailbench nodes`, `topics` and `echo` print; they only
//! parse their flags and print these.
//!
//! Tools measure the wall clock (a window to listen for); services never do.
#![allow(clippy::disallowed_methods)]

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use sailbench_bus_schema::{
    dispatch_topic, Heartbeat, Message, NodeStateCode, Topic, HEARTBEAT, TOPICS,
};

use crate::link::LinkEvent;
use crate::{heartbeat_name, Bus, BusError, Node, Subscriber};

/// A node that sent heartbeats during the window.
#[derive(Debug, Clone, serde::Serialize)]
pub struct NodeRow {
    /// Node name.
    pub name: String,
    /// Node id, hex.
    pub id: String,
    /// OS process id.
    pub pid: u32,
    /// Its state's name.
    pub state: &'static str,
    /// Whether it steps under the lockstep clock.
    pub lockstep: bool,
    /// Since its last heartbeat, ms.
    pub last_seen_ms: u64,
    /// Heartbeats heard.
    pub heartbeats: u64,
    /// Topics it publishes.
    pub publishes: Vec<&'static str>,
    /// Topics it subscribes to.
    pub subscribes: Vec<&'static str>,
    /// zenoh: the process's link ("up": its liveliness token is live; "lost": it went
    /// away while listening), its host, the ping round trip and its deadline misses.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkInfo>,
}

/// A process's link (zenoh).
#[derive(Debug, Clone, serde::Serialize)]
pub struct LinkInfo {
    /// "up" or "lost".
    pub state: &'static str,
    /// Process name.
    pub process: String,
    /// Host name.
    pub host: String,
    /// Ping round trip, ms.
    pub rtt_ms: Option<f64>,
    /// Real-time deadline misses counted in that process.
    pub missed: u64,
}

/// What `nodes` saw.
#[derive(Debug, Clone, Default)]
pub struct NodesView {
    /// The nodes heard, by name, without the looking node itself (`own`).
    pub rows: Vec<NodeRow>,
    /// Processes that answered a ping, by pid (zenoh).
    pub links: BTreeMap<u32, LinkInfo>,
    /// Links lost while listening: "process (zid)".
    pub lost: Vec<String>,
}

impl NodesView {
    /// Processes that answered a ping but sent no heartbeat (but the looking one, `own`).
    pub fn silent_processes<'a>(&'a self, own: &'a str) -> impl Iterator<Item = &'a LinkInfo> {
        self.links.values().filter(move |l| {
            l.process != own
                && !self
                    .rows
                    .iter()
                    .any(|r| r.link.as_ref().is_some_and(|x| x.process == l.process))
        })
    }
}

/// Link state and latency per pid (zenoh): tokens seen during the window, then one ping.
fn link_infos(
    bus: &Bus,
    watch: &crate::link::LinkWatch,
) -> Result<(BTreeMap<u32, LinkInfo>, Vec<String>), BusError> {
    let mut state: BTreeMap<String, (&'static str, String)> = BTreeMap::new();
    while let Some(ev) = watch.try_next() {
        match ev {
            LinkEvent::Up { zid, process } => state.insert(zid, ("up", process)),
            LinkEvent::Down { zid, process } => state.insert(zid, ("lost", process)),
        };
    }
    let lost = state
        .iter()
        .filter(|(_, (st, _))| *st == "lost")
        .map(|(zid, (_, p))| format!("{p} ({zid})"))
        .collect();
    let mut out = BTreeMap::new();
    for (r, rtt) in bus.ping_all(Duration::from_millis(1000))? {
        out.insert(
            r.pid,
            LinkInfo {
                state: state.get(&r.zid).map_or("up", |s| s.0),
                process: r.process,
                host: r.host,
                rtt_ms: Some(rtt.as_secs_f64() * 1e3),
                missed: r.missed,
            },
        );
    }
    Ok((out, lost))
}

/// The names of the topics whose bits are set in `mask`.
pub fn topic_names(mask: u32) -> Vec<&'static str> {
    TOPICS
        .iter()
        .filter(|t| mask & (1 << t.index) != 0)
        .map(|t| t.name)
        .collect()
}

fn listen_heartbeats(
    sub: &mut Subscriber<Heartbeat>,
    window: Duration,
) -> Result<BTreeMap<String, (Heartbeat, Instant, u64)>, BusError> {
    let start = Instant::now();
    let mut seen: BTreeMap<String, (Heartbeat, Instant, u64)> = BTreeMap::new();
    while start.elapsed() < window {
        let left = window.saturating_sub(start.elapsed());
        if let Some(hb) = sub.recv_timeout(left.min(Duration::from_millis(100)))? {
            let e = seen
                .entry(heartbeat_name(&hb))
                .or_insert((hb, Instant::now(), 0));
            e.0 = hb;
            e.1 = Instant::now();
            e.2 += 1;
        }
    }
    Ok(seen)
}

/// The nodes heard on `bus` within `window`, as the node `own` (left out of the rows).
pub fn nodes(bus: &Bus, own: &str, window: Duration) -> Result<NodesView, BusError> {
    let node = Node::new(bus, own)?;
    let mut sub = node.subscriber(HEARTBEAT)?;
    let watch = bus.link_watch().ok();
    let seen = listen_heartbeats(&mut sub, window)?;
    let (links, lost) = match &watch {
        Some(w) => link_infos(bus, w)?,
        None => (BTreeMap::new(), Vec::new()),
    };
    let now = Instant::now();
    let rows = seen
        .into_iter()
        .filter(|(name, _)| name != own)
        .map(|(name, (hb, at, n))| NodeRow {
            name,
            id: format!("{:08x}", hb.header.source),
            pid: hb.pid,
            state: NodeStateCode::from_code(hb.state).map_or("?", |s| s.name()),
            lockstep: hb.lockstep,
            last_seen_ms: now.duration_since(at).as_millis() as u64,
            heartbeats: n,
            publishes: topic_names(hb.publishes),
            subscribes: topic_names(hb.subscribes),
            link: links.get(&hb.pid).cloned(),
        })
        .collect();
    Ok(NodesView { rows, links, lost })
}

trait Counter {
    fn poll(&mut self) -> Result<u64, BusError>;
}

struct TopicCounter<M: Message> {
    sub: Subscriber<M>,
}

impl<M: Message> Counter for TopicCounter<M> {
    fn poll(&mut self) -> Result<u64, BusError> {
        let mut n = 0;
        while self.sub.try_recv()?.is_some() {
            n += 1;
        }
        Ok(n)
    }
}

fn counter<M: Message>(node: &Node, topic: Topic<M>) -> Result<Box<dyn Counter>, BusError> {
    Ok(Box::new(TopicCounter {
        sub: node.subscriber(topic)?,
    }))
}

/// One topic's traffic over the window.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TopicRow {
    /// Topic name.
    pub topic: &'static str,
    /// Message type.
    pub r#type: &'static str,
    /// Rate of a run with the shipped files, Hz.
    pub nominal_hz: f32,
    /// Nodes whose heartbeats say they publish it.
    pub publishers: usize,
    /// Nodes whose heartbeats say they subscribe to it.
    pub subscribers: usize,
    /// Messages received.
    pub messages: u64,
    /// Messages per second over the window.
    pub rate_hz: f64,
}

/// Every topic's traffic on `bus` within `window`, as the node `own`.
pub fn topics(bus: &Bus, own: &str, window: Duration) -> Result<Vec<TopicRow>, BusError> {
    let node = Node::new(bus, own)?;
    let mut counters = Vec::new();
    for t in TOPICS {
        if let Some(c) = dispatch_topic!(t.index, |topic| counter(&node, topic)) {
            counters.push((t.index, c?));
        }
    }
    let mut hb_sub = node.subscriber(HEARTBEAT)?;
    let start = Instant::now();
    // By the topic's index: a topic without a counter (one `dispatch_topic!` has no
    // counter for) counts none, and the indexes of the others stay theirs.
    let mut counts = vec![0u64; TOPICS.iter().map(|t| t.index + 1).max().unwrap_or(0)];
    let mut beats: BTreeMap<String, Heartbeat> = BTreeMap::new();
    while start.elapsed() < window {
        for (i, c) in counters.iter_mut() {
            counts[*i] += c.poll()?;
        }
        while let Some(hb) = hb_sub.try_recv()? {
            beats.insert(heartbeat_name(&hb), hb);
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let elapsed = start.elapsed().as_secs_f64();
    beats.remove(own);
    Ok(TOPICS
        .iter()
        .map(|t| {
            let bit = 1u32 << t.index;
            TopicRow {
                topic: t.name,
                r#type: t.type_name,
                nominal_hz: t.rate_hz,
                publishers: beats.values().filter(|h| h.publishes & bit != 0).count(),
                subscribers: beats.values().filter(|h| h.subscribes & bit != 0).count(),
                messages: counts[t.index],
                rate_hz: counts[t.index] as f64 / elapsed,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_bus_schema::{CompassHeading, COMPASS};

    #[test]
    fn topic_names_follow_the_bits() {
        let mask = (1 << COMPASS.index) | (1 << HEARTBEAT.index);
        assert_eq!(topic_names(mask), vec![COMPASS.name(), HEARTBEAT.name()]);
        assert!(topic_names(0).is_empty());
    }

    #[test]
    fn a_node_heard_is_listed_with_its_ports_and_the_looker_is_not() {
        let bus = Bus::in_process();
        let mut compass = Node::new(&bus, "compass").expect("node");
        let _publisher = compass.publisher(COMPASS).expect("publisher");
        let beat = std::thread::spawn({
            let bus = bus.clone();
            move || {
                let _keep = bus;
                for k in 0..20 {
                    compass
                        .heartbeat(k, NodeStateCode::Running, false)
                        .expect("heartbeat");
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        });
        let view = nodes(&bus, "looker", Duration::from_millis(300)).expect("nodes");
        beat.join().expect("thread");
        let names: Vec<&str> = view.rows.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names, vec!["compass"]);
        let r = &view.rows[0];
        assert!(r.publishes.contains(&COMPASS.name()), "{:?}", r.publishes);
        assert_eq!(r.state, "Running");
        assert!(r.heartbeats >= 1);
        assert!(
            view.links.is_empty() && view.lost.is_empty(),
            "no links in one process"
        );
    }

    #[test]
    fn the_topics_traffic_is_counted_per_topic() {
        let bus = Bus::in_process();
        let node = Node::new(&bus, "compass").expect("node");
        let mut publisher = node.publisher(COMPASS).expect("publisher");
        let sender = std::thread::spawn(move || {
            for k in 0..30u64 {
                let m = CompassHeading {
                    heading_deg: 1.0,
                    ..CompassHeading::default()
                };
                publisher.publish(k, m).expect("publish");
                std::thread::sleep(Duration::from_millis(5));
            }
        });
        let rows = topics(&bus, "looker", Duration::from_millis(400)).expect("topics");
        sender.join().expect("thread");
        let compass = rows
            .iter()
            .find(|r| r.topic == COMPASS.name())
            .expect("row");
        assert!(
            compass.messages > 0 && compass.messages <= 30,
            "{compass:?}"
        );
        assert!(rows
            .iter()
            .filter(|r| r.topic != COMPASS.name())
            .all(|r| r.messages == 0));
    }
}
