//! `nodes`, `topics`, `echo`: looking at a running bench.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use clap::Args;
use sailbench_bus::{heartbeat_name, Bus, Node, Subscriber};
use sailbench_bus_schema::{
    dispatch_topic, Heartbeat, Message, NodeStateCode, Topic, HEARTBEAT, TOPICS,
};

use super::bus_args::BusArgs;

/// `sailbench nodes`.
#[derive(Args, Debug)]
pub struct NodesArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// How long to listen for heartbeats, s.
    #[arg(long, default_value_t = 2.5)]
    pub window_s: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `sailbench topics`.
#[derive(Args, Debug)]
pub struct TopicsArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// How long to measure, s.
    #[arg(long, default_value_t = 2.5)]
    pub window_s: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `sailbench echo`.
#[derive(Args, Debug)]
pub struct EchoArgs {
    /// Topic name, e.g. rudder/cmd (`sailbench schema` lists them).
    pub topic: String,
    #[command(flatten)]
    pub bus: BusArgs,
    /// JSON lines instead of text.
    #[arg(long)]
    pub json: bool,
    /// Stop after this many messages.
    #[arg(long)]
    pub count: Option<u64>,
    /// Stop after this many seconds.
    #[arg(long)]
    pub duration_s: Option<f64>,
}

#[derive(Debug, serde::Serialize)]
struct NodeRow {
    name: String,
    id: String,
    pid: u32,
    state: &'static str,
    lockstep: bool,
    last_seen_ms: u64,
    heartbeats: u64,
    publishes: Vec<&'static str>,
    subscribes: Vec<&'static str>,
    /// zenoh: the process's link ("up": its liveliness token is live; "lost": it went
    /// away while listening), its host, the ping round trip and its deadline misses.
    #[serde(skip_serializing_if = "Option::is_none")]
    link: Option<LinkInfo>,
}

#[derive(Debug, Clone, serde::Serialize)]
struct LinkInfo {
    state: &'static str,
    process: String,
    host: String,
    rtt_ms: Option<f64>,
    missed: u64,
}

/// Link state and latency per pid (zenoh): tokens seen during the window, then one ping.
fn link_infos(
    bus: &Bus,
    watch: &sailbench_bus::link::LinkWatch,
) -> anyhow::Result<(BTreeMap<u32, LinkInfo>, Vec<String>)> {
    use sailbench_bus::link::LinkEvent;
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

fn topic_names(mask: u32) -> Vec<&'static str> {
    TOPICS
        .iter()
        .filter(|t| mask & (1 << t.index) != 0)
        .map(|t| t.name)
        .collect()
}

fn listen_heartbeats(
    sub: &mut Subscriber<Heartbeat>,
    window: Duration,
) -> anyhow::Result<BTreeMap<String, (Heartbeat, Instant, u64)>> {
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

pub fn nodes(a: NodesArgs) -> anyhow::Result<()> {
    let cfg = a.bus.config()?;
    let bus = Bus::open(&cfg, sailbench_rigs::acl::TOOL_NODES)?;
    let node = Node::new(&bus, "sailbench-nodes")?;
    let mut sub = node.subscriber(HEARTBEAT)?;
    let watch = bus.link_watch().ok();
    let seen = listen_heartbeats(&mut sub, Duration::from_secs_f64(a.window_s))?;
    let (links, lost) = match &watch {
        Some(w) => link_infos(&bus, w)?,
        None => (BTreeMap::new(), Vec::new()),
    };
    let now = Instant::now();
    let rows: Vec<NodeRow> = seen
        .into_iter()
        .filter(|(name, _)| name != "sailbench-nodes")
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
    if a.json {
        println!("{}", serde_json::to_string(&rows)?);
        return Ok(());
    }
    let _ = &lost;
    println!(
        "{:<20} {:<8} {:>7} {:<9} {:>9}  {:<5} {:<12} {:>8} {:>6}  publishes",
        "node", "id", "pid", "state", "last seen", "link", "host", "rtt ms", "missed"
    );
    for r in &rows {
        let (link, host, rtt, missed) = match &r.link {
            Some(l) => (
                l.state.to_string(),
                l.host.clone(),
                l.rtt_ms.map_or("-".into(), |x| format!("{x:.2}")),
                l.missed.to_string(),
            ),
            None => ("-".into(), "-".into(), "-".into(), "-".into()),
        };
        println!(
            "{:<20} {:<8} {:>7} {:<9} {:>7}ms  {:<5} {:<12} {:>8} {:>6}  {}",
            r.name,
            r.id,
            r.pid,
            r.state,
            r.last_seen_ms,
            link,
            host,
            rtt,
            missed,
            r.publishes.join(",")
        );
    }
    for l in links.values().filter(|l| {
        !rows
            .iter()
            .any(|r| r.link.as_ref().is_some_and(|x| x.process == l.process))
    }) {
        if l.process != "sailbench-nodes" {
            println!(
                "(process {} on {}: link {}, no heartbeat)",
                l.process, l.host, l.state
            );
        }
    }
    for l in &lost {
        println!("lost link: {l}");
    }
    if rows.is_empty() {
        println!(
            "(no live nodes on {} rig '{}')",
            cfg.backend.name(),
            cfg.rig
        );
    }
    Ok(())
}

trait Counter {
    fn poll(&mut self) -> anyhow::Result<u64>;
}

struct TopicCounter<M: Message> {
    sub: Subscriber<M>,
}

impl<M: Message> Counter for TopicCounter<M> {
    fn poll(&mut self) -> anyhow::Result<u64> {
        let mut n = 0;
        while self.sub.try_recv()?.is_some() {
            n += 1;
        }
        Ok(n)
    }
}

fn counter<M: Message>(node: &Node, topic: Topic<M>) -> anyhow::Result<Box<dyn Counter>> {
    Ok(Box::new(TopicCounter {
        sub: node.subscriber(topic)?,
    }))
}

#[derive(Debug, serde::Serialize)]
struct TopicRow {
    topic: &'static str,
    r#type: &'static str,
    nominal_hz: f32,
    publishers: usize,
    subscribers: usize,
    messages: u64,
    rate_hz: f64,
}

pub fn topics(a: TopicsArgs) -> anyhow::Result<()> {
    let cfg = a.bus.config()?;
    let bus = Bus::open(&cfg, sailbench_rigs::acl::TOOL_TOPICS)?;
    let node = Node::new(&bus, "sailbench-topics")?;
    let mut counters = Vec::new();
    for t in TOPICS {
        if let Some(c) = dispatch_topic!(t.index, |topic| counter(&node, topic)) {
            counters.push((t.index, c?));
        }
    }
    let window = Duration::from_secs_f64(a.window_s);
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
    beats.remove("sailbench-topics");
    let rows: Vec<TopicRow> = TOPICS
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
        .collect();
    if a.json {
        println!("{}", serde_json::to_string(&rows)?);
        return Ok(());
    }
    println!(
        "{:<16} {:<26} {:>4} {:>4} {:>10} {:>10}",
        "topic", "type", "pubs", "subs", "nominal Hz", "rate Hz"
    );
    for r in rows {
        println!(
            "{:<16} {:<26} {:>4} {:>4} {:>10.1} {:>10.1}",
            r.topic, r.r#type, r.publishers, r.subscribers, r.nominal_hz, r.rate_hz
        );
    }
    let drops = bus.stats().snapshot();
    for (reason, topic, n) in drops {
        println!("dropped {n} {} payloads on {topic}", reason.name());
    }
    Ok(())
}

fn echo_topic<M: Message>(node: &Node, topic: Topic<M>, a: &EchoArgs) -> anyhow::Result<()> {
    let mut sub = node.subscriber(topic)?;
    let start = Instant::now();
    let limit = a.duration_s.map(Duration::from_secs_f64);
    let mut n = 0u64;
    loop {
        if a.count.is_some_and(|c| n >= c) || limit.is_some_and(|l| start.elapsed() >= l) {
            return Ok(());
        }
        if let Some(m) = sub.recv_timeout(Duration::from_millis(100))? {
            if a.json {
                println!("{}", serde_json::to_string(&m)?);
            } else {
                println!("{m:?}");
            }
            n += 1;
        }
    }
}

pub fn echo(a: EchoArgs) -> anyhow::Result<()> {
    let info = super::bus_args::named_topic(&a.topic)?;
    let cfg = a.bus.config()?;
    let bus = Bus::open(&cfg, sailbench_rigs::acl::TOOL_ECHO)?;
    let node = Node::new(&bus, "sailbench-echo")?;
    dispatch_topic!(info.index, |topic| echo_topic(&node, topic, &a)).unwrap_or(Ok(()))
}
