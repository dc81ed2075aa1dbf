//! `sailbench star-link`: the real STAr PC's positions onto the bus.
//!
//! An I/O loop, so it is written with tokio: the UDP receive, the rig clock's ticks, the
//! run-time limit and Ctrl-C are one `select!`, and a stop always prints the summary.
//!
//! Fixes are stamped in the rig's time: the newest clock tick's time plus the wall time
//! since that tick arrived. The subscribers take messages stamped before their step, so a
//! fix stamped by a clock of its own (one that started earlier than the rig's) would wait
//! for the rig to catch up, and the course would steer on a stale position.

use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Args;
use sailbench_bus::{Bus, DropReason, Node};
use sailbench_bus_schema::{CameraFix, Header, CAMERA_FIX, STOP_STEP, TICK};
use sailbench_env::star_link::parse_star_datagram;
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
    let node = Node::new(&bus, "star-link")?;
    let mut publisher = node.publisher(CAMERA_FIX)?;
    let socket = UdpSocket::bind(&a.udp)
        .await
        .with_context(|| format!("--udp {}: cannot bind", a.udp))?;
    eprintln!(
        "star-link: STAr datagrams on udp {} -> star/fix ({} rig '{}')",
        a.udp,
        cfg.backend.name(),
        cfg.rig
    );
    let mut ticks = node.subscriber(TICK)?;
    // (rig time of the newest tick, when it arrived); none before the clock starts.
    let mut rig_time: Option<(u64, Instant)> = None;
    let mut poll = tokio::time::interval(Duration::from_millis(2));
    poll.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let limit = tokio::time::sleep(
        a.duration_s
            .map_or(Duration::MAX / 4, Duration::from_secs_f64),
    );
    tokio::pin!(limit);
    // `rig up` stops its children with SIGTERM: the summary is printed then too.
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .context("cannot watch SIGTERM")?;
    let (mut published, mut frame) = (0u64, 0u32);
    let mut buf = [0u8; 512];
    while a.count.is_none_or(|c| published < c) {
        let (n, from) = tokio::select! {
            r = socket.recv_from(&mut buf) => r.context("receiving STAr datagrams")?,
            _ = poll.tick() => {
                while let Some(t) = ticks.try_recv()? {
                    if t.step != STOP_STEP {
                        rig_time = Some((t.header.time_ns, Instant::now()));
                    }
                }
                continue;
            }
            _ = &mut limit => break,
            _ = tokio::signal::ctrl_c() => break,
            _ = term.recv() => break,
        };
        match parse_star_datagram(&buf[..n]) {
            Ok(d) => {
                frame = d.frame_id.unwrap_or(frame.wrapping_add(1));
                let now = rig_time.map_or(0, |(t, at)| t + at.elapsed().as_nanos() as u64);
                publisher.publish(
                    now,
                    CameraFix {
                        header: Header::at(now),
                        x_m: d.x_m as f32,
                        y_m: d.y_m as f32,
                        quality: d.quality as f32,
                        frame_id: frame,
                        camera: d.camera,
                        valid: true,
                    },
                )?;
                published += 1;
            }
            Err(e) => bus.stats().record(
                DropReason::Undecodable,
                "star/fix",
                &format!("udp {from}"),
                &e.to_string(),
            ),
        }
    }
    let dropped = bus.stats().count(DropReason::Undecodable, "star/fix");
    println!("star-link: published {published} fixes, dropped {dropped} bad datagrams");
    Ok(())
}
