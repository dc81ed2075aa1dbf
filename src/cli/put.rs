//! `sailbench put`: publish a message given as JSON, e.g. a motor command by hand.
//!
//! The header may be left out. Messages are stamped with the time of the clock's latest
//! tick when a clock runs (so a boat side in real time takes them as fresh), else with
//! `--time-ns`. The JSON names exactly the fields of the topic's type, and a command's values
//! lie in the range the hardware takes (`sailbench_rigs::put`).

use std::time::{Duration, Instant};

use clap::Args;
use sailbench_bus::{Bus, Node};
use sailbench_bus_schema::{dispatch_topic, Message, Topic, TICK};

use super::bus_args::BusArgs;

/// `sailbench put`.
#[derive(Args, Debug)]
pub struct PutArgs {
    /// Topic name, e.g. motor/cmd.
    pub topic: String,
    /// The message as JSON, e.g. '{"left_duty":0.5,"right_duty":0}'.
    pub json: String,
    #[command(flatten)]
    pub bus: BusArgs,
    /// How many times to publish it.
    #[arg(long, default_value_t = 1)]
    pub count: u64,
    /// Pause between two messages, ms.
    #[arg(long, default_value_t = 20)]
    pub interval_ms: u64,
    /// Stamp when no clock ticks, ns.
    #[arg(long, default_value_t = 0)]
    pub time_ns: u64,
    /// Wait this long for the subscribers (and a tick) before the first message, ms.
    #[arg(long, default_value_t = 500)]
    pub settle_ms: u64,
    /// Publish as the node of this name (the source id in the header): the boat's devices
    /// obey only the rig's controllers, e.g. `--as motor` for motor/cmd.
    #[arg(long = "as", value_name = "NODE", default_value = sailbench_rigs::acl::TOOL_PUT)]
    pub as_node: String,
    /// Put the encoded message on this key below `sailbench/<rig>/` instead of the
    /// topic's own (zenoh; wildcards allowed): what a foreign or hostile peer could send.
    #[arg(long, value_name = "KEY")]
    pub key: Option<String>,
}

fn put_topic<M: Message>(node: &Node, topic: Topic<M>, a: &PutArgs) -> anyhow::Result<()> {
    let msg: M = sailbench_rigs::put::message_from_json(&a.topic, &a.json)?;
    let mut publisher = node.publisher(topic)?;
    let mut ticks = node.subscriber(TICK)?;
    let mut stamp = a.time_ns;
    let mut take_ticks = |stamp: &mut u64| -> anyhow::Result<()> {
        while let Some(t) = ticks.try_recv()? {
            *stamp = (*stamp).max(t.header.time_ns);
        }
        Ok(())
    };
    let settle = Instant::now() + Duration::from_millis(a.settle_ms);
    while Instant::now() < settle {
        take_ticks(&mut stamp)?;
        std::thread::sleep(Duration::from_millis(5));
    }
    for i in 0..a.count {
        take_ticks(&mut stamp)?;
        match &a.key {
            Some(key) => {
                let mut m = msg;
                let h = m.header_mut();
                h.time_ns = stamp;
                h.seq = i;
                h.source = node.id();
                node.bus()
                    .put_raw(key, sailbench_bus_schema::wire::encode(&m))?;
            }
            None => publisher.publish(stamp, msg)?,
        }
        if i + 1 < a.count {
            std::thread::sleep(Duration::from_millis(a.interval_ms));
        }
    }
    // Let zenoh flush before the session closes.
    std::thread::sleep(Duration::from_millis(100));
    let on = a.key.as_deref().unwrap_or(&a.topic);
    println!(
        "put {} x {} on {on} (last stamp {} ns)",
        a.count, a.topic, stamp
    );
    Ok(())
}

pub fn put(a: PutArgs) -> anyhow::Result<()> {
    let info = super::bus_args::named_topic(&a.topic)?;
    let cfg = a.bus.config()?;
    let bus = Bus::open(&cfg, sailbench_rigs::acl::TOOL_PUT)?;
    let node = Node::new(&bus, &a.as_node)?;
    dispatch_topic!(info.index, |topic| put_topic(&node, topic, &a)).unwrap_or(Ok(()))
}
