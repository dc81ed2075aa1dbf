//! `sailbench star-link`: the real STAr PC's positions onto the bus.

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Args;
use sailbench_bus::{Bus, DropReason, Node};
use sailbench_bus_schema::{CameraFix, Header, CAMERA_FIX};
use sailbench_env::star_link::parse_star_datagram;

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
    let cfg = a.bus.config()?;
    let bus = Bus::open(&cfg, "star-link")?;
    let node = Node::new(&bus, "star-link")?;
    let mut publisher = node.publisher(CAMERA_FIX)?;
    let socket =
        UdpSocket::bind(&a.udp).with_context(|| format!("--udp {}: cannot bind", a.udp))?;
    socket.set_read_timeout(Some(Duration::from_millis(100)))?;
    eprintln!(
        "star-link: STAr datagrams on udp {} -> star/fix ({} rig '{}')",
        a.udp,
        cfg.backend.name(),
        cfg.rig
    );
    // Fixes are stamped with the time since the link started: the real-time rig's clock
    // starts with it.
    let start = Instant::now();
    let limit = a.duration_s.map(Duration::from_secs_f64);
    let (mut published, mut frame) = (0u64, 0u32);
    let mut buf = [0u8; 512];
    loop {
        if a.count.is_some_and(|c| published >= c) || limit.is_some_and(|l| start.elapsed() >= l) {
            break;
        }
        let (n, from) = match socket.recv_from(&mut buf) {
            Ok(x) => x,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                continue
            }
            Err(e) => return Err(e).context("receiving STAr datagrams"),
        };
        match parse_star_datagram(&buf[..n]) {
            Ok(d) => {
                frame = d.frame_id.unwrap_or(frame.wrapping_add(1));
                let now = start.elapsed().as_nanos() as u64;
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
