//! `sailbench replay`: a recording back onto the bus.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::bail;
use clap::Args;
use sailbench_bus::lockstep::run_participant;
use sailbench_bus::{node_id, BackendKind, Bus, Node};
use sailbench_bus_schema::NodeStateCode;
use sailbench_recorder::{ReplayFilter, Replayer};

use super::bus_args::BusArgs;

/// `sailbench replay`.
#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// The MCAP recording.
    pub file: PathBuf,
    #[command(flatten)]
    pub bus: BusArgs,
    /// Replay speed: 1 = real time, 10 = ten times faster (free running, no clock).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Act as a lockstep participant of `sailbench clock`: each step publishes the messages
    /// whose log time falls in it, as fast as the clock goes.
    #[arg(long)]
    pub lockstep: bool,
    /// Topic to replay (repeatable); default: every recorded topic but the clock's.
    #[arg(long = "topic")]
    pub topics: Vec<String>,
    /// Leave out what this node published in the recording (repeatable), e.g. the service
    /// under test, which publishes its own.
    #[arg(long = "exclude-node", value_name = "NAME")]
    pub exclude_nodes: Vec<String>,
    /// Replay a damaged recording as far as it reads.
    #[arg(long)]
    pub allow_damaged: bool,
    /// Node name of the replayer on the bus.
    #[arg(long, default_value = "replay")]
    pub name: String,
    /// Longest wait for the clock (lockstep), s.
    #[arg(long, default_value_t = 20.0)]
    pub timeout_s: f64,
}

/// `sailbench replay`.
pub fn replay(a: ReplayArgs) -> anyhow::Result<()> {
    let cfg = a.bus.config()?;
    if cfg.backend == BackendKind::InProcess {
        bail!(
            "--backend in-process: a replay needs a bus other processes share (iceoryx2 or zenoh)"
        );
    }
    let speed_ok = a.speed.is_finite() && a.speed > 0.0;
    if !a.lockstep && !speed_ok {
        bail!(
            "--speed {}: expected a positive factor (1 = real time)",
            a.speed
        );
    }
    let rec = super::log::open(&a.file, a.allow_damaged)?;
    let filter = ReplayFilter {
        topics: a.topics.clone(),
        exclude_sources: a.exclude_nodes.iter().map(|n| node_id(n)).collect(),
    };
    let bus = Bus::open(&cfg, &a.name)?;
    let mut node = Node::new(&bus, &a.name)?;
    let mut replayer = Replayer::new(&node, &rec, &filter)?;
    let total = replayer.len();
    if a.lockstep {
        run_participant(
            &mut node,
            &mut replayer,
            Duration::from_secs_f64(a.timeout_s),
        )?;
    } else {
        let first = replayer.next_time().unwrap_or(0);
        let start = Instant::now();
        node.heartbeat(first, NodeStateCode::Running, false)?;
        let mut last_beat = Instant::now();
        while let Some(t) = replayer.next_time() {
            let due = Duration::from_secs_f64((t - first) as f64 * 1e-9 / a.speed);
            let elapsed = start.elapsed();
            if due > elapsed {
                std::thread::sleep(due - elapsed);
            }
            replayer.publish_until(t + 1)?;
            if last_beat.elapsed() >= Duration::from_secs(1) {
                node.heartbeat(t, NodeStateCode::Running, false)?;
                last_beat = Instant::now();
            }
        }
    }
    eprintln!(
        "replayed {} of {} messages from {}",
        replayer.published(),
        total,
        a.file.display()
    );
    Ok(())
}
