//! `sailbench link-proxy`: a link with faults between a real PC and Pi (delay, jitter,
//! rate, drop, reorder, stall, cut), for an HIL engineer without `netem`. Arguments and
//! printing; the proxy is `sailbench_bus::fault_link`, which says what each fault means on
//! UDP (`quic/` endpoints) and on TCP (`tcp/`, `tls/`).
//!
//! Both addresses are the engineer's: nothing listens or forwards by default. Point the
//! Pi's endpoint (`rig up <rig> --side pi --endpoint quic/<proxy>:<port>`) at `--listen` and
//! `--to` at the PC's router endpoint.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use anyhow::bail;
use clap::Args;
use sailbench_bus::fault_link::{
    parse_address, DirectionStats, FaultLink, Faults, LinkConfig, Protocol,
};

/// `sailbench link-proxy`.
#[derive(Args, Debug)]
pub struct LinkProxyArgs {
    /// Where to listen, IP:PORT, optionally after quic/, udp/, tcp/ or tls/ (which name the
    /// protocol); the Pi connects here.
    #[arg(long, value_name = "ADDR")]
    pub listen: String,
    /// Where to forward, IP:PORT (the PC's router endpoint), same form.
    #[arg(long, value_name = "ADDR")]
    pub to: String,
    /// udp (quic/ endpoints) or tcp (tcp/, tls/); needed when no address has a prefix.
    #[arg(long, value_parser = ["udp", "tcp"])]
    pub proto: Option<String>,
    /// Which way the faults act: up (Pi to PC), down (PC to Pi) or both.
    #[arg(long, default_value = "both", value_parser = ["up", "down", "both"])]
    pub direction: String,
    /// Fixed delay, ms.
    #[arg(long, default_value_t = 0.0)]
    pub delay_ms: f64,
    /// Extra uniform delay in [0, jitter), ms (order kept).
    #[arg(long, default_value_t = 0.0)]
    pub jitter_ms: f64,
    /// Throughput limit per direction, bytes/s.
    #[arg(long, value_name = "BYTES_S")]
    pub rate: Option<u64>,
    /// Drop probability: of each datagram (udp), of a cut at each chunk (tcp).
    #[arg(long, default_value_t = 0.0)]
    pub drop: f64,
    /// Reorder probability of each datagram (udp only).
    #[arg(long, default_value_t = 0.0)]
    pub reorder: f64,
    /// How long a reordered datagram is held back, ms.
    #[arg(long, default_value_t = 5.0)]
    pub reorder_ms: f64,
    /// Start a stall this many seconds after the proxy starts.
    #[arg(long, value_name = "S", requires = "stall_s")]
    pub stall_at: Option<f64>,
    /// How long the stall lasts, s.
    #[arg(long, value_name = "S", requires = "stall_at")]
    pub stall_s: Option<f64>,
    /// Cut the link this many seconds after the proxy starts.
    #[arg(long, value_name = "S")]
    pub cut_at: Option<f64>,
    /// Seed of the random draws (jitter, drop, reorder).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stop after this many seconds (default: at Ctrl-C or SIGTERM).
    #[arg(long, value_name = "S")]
    pub duration_s: Option<f64>,
}

fn seconds(flag: &str, v: f64) -> anyhow::Result<Duration> {
    Duration::try_from_secs_f64(v)
        .map_err(|_| anyhow::anyhow!("--{flag} {v}: expected a time of 0 or more"))
}

/// The proxy's configuration from the command line.
fn config(a: &LinkProxyArgs) -> anyhow::Result<LinkConfig> {
    let (lp, listen) = parse_address(&a.listen).map_err(|e| anyhow::anyhow!("--listen: {e}"))?;
    let (tp, to) = parse_address(&a.to).map_err(|e| anyhow::anyhow!("--to: {e}"))?;
    let flag = a.proto.as_deref().map(|p| match p {
        "tcp" => Protocol::Tcp,
        _ => Protocol::Udp,
    });
    let named: Vec<Protocol> = [lp, tp, flag].into_iter().flatten().collect();
    let Some(&protocol) = named.first() else {
        bail!("--listen {} --to {}: expected --proto udp|tcp, or an address with quic/, udp/, tcp/ or tls/", a.listen, a.to);
    };
    if named.iter().any(|p| *p != protocol) {
        bail!(
            "--listen {} --to {} (--proto {:?}): expected one protocol for both ends",
            a.listen,
            a.to,
            a.proto
        );
    }
    let f = Faults {
        delay: seconds("delay-ms", a.delay_ms / 1e3)?,
        jitter: seconds("jitter-ms", a.jitter_ms / 1e3)?,
        rate_bytes_s: a.rate,
        drop: a.drop,
        reorder: a.reorder,
        reorder_hold: seconds("reorder-ms", a.reorder_ms / 1e3)?,
        stall_at: a.stall_at.map(|s| seconds("stall-at", s)).transpose()?,
        stall_for: a
            .stall_s
            .map_or(Ok(Duration::ZERO), |s| seconds("stall-s", s))?,
        cut_at: a.cut_at.map(|s| seconds("cut-at", s)).transpose()?,
    };
    let (up, down) = match a.direction.as_str() {
        "up" => (f, Faults::default()),
        "down" => (Faults::default(), f),
        _ => (f, f),
    };
    Ok(LinkConfig {
        protocol,
        listen,
        to,
        up,
        down,
        seed: a.seed,
    })
}

fn line(name: &str, d: &DirectionStats) -> String {
    format!(
        "{name}: {} forwarded ({} bytes), {} dropped, {} lost to the queue, {} lost in a stall or cut, {} reordered",
        d.forwarded, d.bytes, d.dropped, d.queue_dropped, d.blacked_out, d.reordered
    )
}

/// `sailbench link-proxy`.
pub fn link_proxy(a: LinkProxyArgs) -> anyhow::Result<()> {
    let cfg = config(&a)?;
    let link = FaultLink::start(cfg.clone())?;
    println!(
        "link-proxy: {} {} -> {} (faults {}: {:?})",
        cfg.protocol.name(),
        link.local_addr(),
        cfg.to,
        a.direction,
        if a.direction == "down" {
            cfg.down
        } else {
            cfg.up
        }
    );
    let stop = super::rig::stop_on_signals("link-proxy");
    let started = Instant::now();
    let until = a.duration_s.map(|s| seconds("duration-s", s)).transpose()?;
    while !stop.load(Ordering::SeqCst) && until.is_none_or(|d| started.elapsed() < d) {
        std::thread::sleep(Duration::from_millis(100));
        for e in link.take_events() {
            println!("link-proxy: {e}");
        }
    }
    for e in link.take_events() {
        println!("link-proxy: {e}");
    }
    let st = link.stats();
    println!("link-proxy: {}", line("up", &st.up));
    println!("link-proxy: {}", line("down", &st.down));
    println!(
        "link-proxy: {} peers, {} connections cut",
        st.peers, st.cut_connections
    );
    Ok(())
}
