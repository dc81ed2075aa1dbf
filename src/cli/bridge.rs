//! `sailbench bridge`.

use std::time::{Duration, Instant};

use clap::Args;
use sailbench_bus::{BackendKind, Bridge, Bus};

use super::bus_args::BusArgs;

/// Forward topics between iceoryx2 (this machine) and zenoh (across machines).
#[derive(Args, Debug)]
pub struct BridgeArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// Topics to forward, comma separated (default: every topic but sys/*).
    #[arg(long, value_delimiter = ',')]
    pub topics: Vec<String>,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Bridge name on the bus (unique per machine).
    #[arg(long, default_value = "bridge")]
    pub name: String,
}

pub fn bridge(a: BridgeArgs) -> anyhow::Result<()> {
    let cfg = a.bus.config()?;
    let mut iox_cfg = cfg.clone();
    iox_cfg.backend = BackendKind::Iceoryx2;
    let mut zenoh_cfg = cfg;
    zenoh_cfg.backend = BackendKind::Zenoh;
    let iox = Bus::open(&iox_cfg, &a.name)?;
    let zenoh = Bus::open(&zenoh_cfg, &a.name)?;
    let mut bridge = Bridge::new(&iox, &zenoh, &a.name, &a.topics)?;
    eprintln!(
        "bridge '{}': {} topics between iceoryx2 (prefix {}) and zenoh (rig {})",
        a.name,
        bridge.counts().len(),
        iox_cfg.iceoryx2.prefix,
        zenoh_cfg.rig
    );
    let start = Instant::now();
    let limit = a.duration_s.map(Duration::from_secs_f64);
    bridge.run(|| limit.is_some_and(|l| start.elapsed() >= l))?;
    for c in bridge.counts() {
        if c.to_zenoh + c.to_iceoryx2 > 0 {
            println!(
                "{:<16} iceoryx2->zenoh {:>8}  zenoh->iceoryx2 {:>8}",
                c.topic, c.to_zenoh, c.to_iceoryx2
            );
        }
    }
    Ok(())
}
