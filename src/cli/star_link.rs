//! `sailbench star-link`: the real STAr PC's positions onto the bus.
//!
//! The loop is `sailbench_env::star_link::relay`; this binds the socket, stops it on the
//! time limit, Ctrl-C or SIGTERM, and always prints the summary.

use std::time::Duration;

use anyhow::Context;
use clap::Args;
use sailbench_bus::Bus;
use sailbench_env::star_link::relay;
use tokio::net::UdpSocket;

use super::bus_args::BusArgs;

/// `sailbench star-link`.
#[derive(Args, Debug)]
pub struct StarLinkArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// UDP address to receive the STAr PC's datagrams on (loopback by default; the lab
    /// network address on a rig).
    #[arg(long, default_value = "127.0.0.1:5005")]
    pub udp: String,
    /// Stop after publishing this many fixes.
    #[arg(long)]
    pub count: Option<u64>,
    /// Stop after this many seconds.
    #[arg(long)]
    pub duration_s: Option<f64>,
}

pub fn star_link(a: StarLinkArgs) -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .enable_time()
        .build()
        .context("cannot start the I/O runtime")?;
    rt.block_on(run(a))
}

async fn run(a: StarLinkArgs) -> anyhow::Result<()> {
    let cfg = a.bus.config()?;
    let bus = Bus::open(&cfg, "star-link")?;
    let socket = UdpSocket::bind(&a.udp)
        .await
        .with_context(|| format!("--udp {}: cannot bind", a.udp))?;
    eprintln!(
        "star-link: STAr datagrams on udp {} -> star/fix ({} rig '{}')",
        a.udp,
        cfg.backend.name(),
        cfg.rig
    );
    let limit = tokio::time::sleep(
        a.duration_s
            .map_or(Duration::MAX / 4, Duration::from_secs_f64),
    );
    // `rig up` stops its children with SIGTERM: the summary is printed then too.
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .context("cannot watch SIGTERM")?;
    let stop = async move {
        tokio::select! {
            _ = limit => {}
            _ = tokio::signal::ctrl_c() => {}
            _ = term.recv() => {}
        }
    };
    let c = relay(&bus, &socket, a.count, stop, std::time::Instant::now).await?;
    println!(
        "star-link: published {} fixes, dropped {} bad datagrams",
        c.published, c.dropped
    );
    Ok(())
}
