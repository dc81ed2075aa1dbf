//! `nodes`, `topics`, `echo`: looking at a running bench (`sailbench_bus::inspect`).

use std::time::{Duration, Instant};

use clap::Args;
use sailbench_bus::{Bus, Node};
use sailbench_bus_schema::{dispatch_topic, Message, Topic};

use super::bus_args::BusArgs;

/// `sailbench nodes` and `sailbench topics`: a bus and how long to look at it.
#[derive(Args, Debug)]
pub struct WindowArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// How long to listen (`nodes`: for heartbeats; `topics`: to measure the rates), s.
    #[arg(long, default_value_t = 2.5)]
    pub window_s: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `sailbench nodes`.
pub type NodesArgs = WindowArgs;

/// `sailbench topics`.
pub type TopicsArgs = WindowArgs;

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

pub fn nodes(a: NodesArgs) -> anyhow::Result<()> {
    let cfg = a.bus.config()?;
    let bus = Bus::open(&cfg, sailbench_rigs::acl::TOOL_NODES)?;
    let own = "sailbench-nodes";
    let view = sailbench_bus::inspect::nodes(&bus, own, Duration::from_secs_f64(a.window_s))?;
    let rows = &view.rows;
    if a.json {
        println!("{}", serde_json::to_string(&rows)?);
        return Ok(());
    }
    println!(
        "{:<20} {:<8} {:>7} {:<9} {:>9}  {:<5} {:<12} {:>8} {:>6}  publishes",
        "node", "id", "pid", "state", "last seen", "link", "host", "rtt ms", "missed"
    );
    for r in rows {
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
    for l in view.silent_processes(own) {
        println!(
            "(process {} on {}: link {}, no heartbeat)",
            l.process, l.host, l.state
        );
    }
    for l in &view.lost {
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

pub fn topics(a: TopicsArgs) -> anyhow::Result<()> {
    let cfg = a.bus.config()?;
    let bus = Bus::open(&cfg, sailbench_rigs::acl::TOOL_TOPICS)?;
    let window = Duration::from_secs_f64(a.window_s);
    let rows = sailbench_bus::inspect::topics(&bus, "sailbench-topics", window)?;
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
