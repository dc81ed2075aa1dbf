//! `sailbench bench bus`: latency and throughput of each backend next to raw iceoryx2 and
//! raw zenoh with the same payload, measured in the same run; lockstep tick cost.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use sailbench_bus::{BackendKind, Bridge, Bus, BusConfig, Node, ZenohMode};
use sailbench_bus_schema::{wire, Header, PowerSample, POWER};
use serde_json::json;

use crate::percentiles;
use sailbench_runner::demo::DemoRun;

/// `sailbench bench bus`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct BusBench {
    /// Print one JSON object.
    #[cfg_attr(feature = "clap", arg(long))]
    pub json: bool,
    /// Round trips per backend.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 20_000))]
    pub rounds: usize,
    /// Messages per throughput burst.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 50_000))]
    pub burst: usize,
    /// First of the loopback TCP ports the zenoh measurements use (6 + 3 x
    /// `--zenoh-rounds` consecutive ports).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 17450))]
    pub port: u16,
    /// Rounds of raw zenoh and our zenoh backend measured one after the other, each pair on
    /// fresh sessions, for the median of the per-round ratios.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 5))]
    pub zenoh_rounds: usize,
    /// Lockstep steps measured.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 3000))]
    pub steps: u64,
}

fn sample(i: u64) -> PowerSample {
    PowerSample {
        header: Header::at(i),
        bus_voltage_v: 8.1,
        current_a: 0.52,
        power_w: 4.2,
    }
}

#[derive(Debug, Clone, Copy)]
struct Figures {
    p50_ns: f64,
    p99_ns: f64,
    msgs_per_s: f64,
}

/// The figures of a measurement without a throughput burst: latency only.
fn latency_only(lat: anyhow::Result<Vec<u64>>) -> anyhow::Result<Figures> {
    let (p50, p99) = percentiles(lat?);
    Ok(Figures {
        p50_ns: p50,
        p99_ns: p99,
        msgs_per_s: f64::NAN,
    })
}

/// A helper thread of a measurement (echo, bridge), run until told to stop.
type Helper = std::thread::JoinHandle<anyhow::Result<()>>;

/// Tells the helper threads to stop and waits for each in turn, failing on the first that
/// failed or panicked (named).
fn stop_and_join(stop: &AtomicBool, helpers: Vec<(&str, Helper)>) -> anyhow::Result<()> {
    stop.store(true, Ordering::Relaxed);
    for (name, h) in helpers {
        h.join().map_err(|_| anyhow::anyhow!("{name} panicked"))??;
    }
    Ok(())
}

fn best(a: Figures, b: Figures) -> Figures {
    if a.p50_ns <= b.p50_ns {
        a
    } else {
        b
    }
}

/// Round trips through an echo thread; one-way = half the round trip. A warm-up round
/// unanswered within 200 ms is given up (the echo's subscription may still be on its way
/// to the publisher), for up to 10 s of warm-up; a measured one within 5 s is an error.
fn pingpong(
    mut send: impl FnMut(u64) -> anyhow::Result<()>,
    mut recv: impl FnMut() -> anyhow::Result<Option<u64>>,
    rounds: usize,
) -> anyhow::Result<Vec<u64>> {
    let warmup = rounds / 10 + 100;
    let mut out = Vec::with_capacity(rounds);
    let start = Instant::now();
    for i in 0..(warmup + rounds) as u64 {
        let warming = i < warmup as u64;
        let t0 = Instant::now();
        send(i)?;
        let answered = loop {
            if let Some(got) = recv()? {
                if got == i {
                    break true;
                }
            }
            if warming
                && t0.elapsed() > Duration::from_millis(200)
                && start.elapsed() < Duration::from_secs(10)
            {
                break false;
            }
            if t0.elapsed() > Duration::from_secs(5) {
                bail!("round trip {i} lost (no answer within 5 s)");
            }
            std::thread::yield_now();
        };
        if answered && !warming {
            out.push(t0.elapsed().as_nanos() as u64 / 2);
        }
    }
    Ok(out)
}

fn zcfg(rig: &str, listen: Option<u16>, connect: Option<u16>) -> BusConfig {
    let mut c = BusConfig {
        backend: BackendKind::Zenoh,
        rig: rig.into(),
        ..BusConfig::default()
    };
    let loopback = |port: Option<u16>| {
        port.map(|p| vec![format!("tcp/127.0.0.1:{p}")])
            .unwrap_or_default()
    };
    c.zenoh.mode = ZenohMode::Peer;
    c.zenoh.listen = loopback(listen);
    c.zenoh.connect = loopback(connect);
    c
}

fn icfg(rig: &str, prefix: &str, root: &std::path::Path) -> BusConfig {
    let mut c = BusConfig {
        backend: BackendKind::Iceoryx2,
        rig: rig.into(),
        ..BusConfig::default()
    };
    c.iceoryx2.prefix = prefix.into();
    c.iceoryx2.root_path = Some(root.to_path_buf());
    c
}

/// Our API: main publishes on bus `a` (rig ping), the echo thread answers on bus `b` (rig
/// pong). `a2`/`b2` are the echo thread's handles on the same two rigs.
fn ours(a: Bus, b: Bus, a2: Bus, b2: Bus, rounds: usize, burst: usize) -> anyhow::Result<Figures> {
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = Arc::clone(&stop);
    let echo = std::thread::spawn(move || -> anyhow::Result<()> {
        let node = Node::new(&a2, "bench-echo")?;
        let node_b = Node::new(&b2, "bench-echo")?;
        let mut sub = node.subscriber(POWER)?;
        let mut publ = node_b.publisher(POWER)?;
        while !stop2.load(Ordering::Relaxed) {
            if let Some(m) = sub.try_recv()? {
                publ.publish(m.header.time_ns, m)?;
            } else {
                std::thread::yield_now();
            }
        }
        Ok(())
    });
    let node = Node::new(&a, "bench-main")?;
    let node_b = Node::new(&b, "bench-main")?;
    let mut publ = node.publisher(POWER)?;
    let mut sub = node_b.subscriber(POWER)?;
    std::thread::sleep(Duration::from_millis(300));
    let lat = pingpong(
        |i| Ok(publ.publish(i, sample(i))?),
        || Ok(sub.try_recv()?.map(|m| m.header.time_ns)),
        rounds,
    );
    stop_and_join(&stop, vec![("echo thread", echo)])?;
    let (p50, p99) = percentiles(lat?);
    // Throughput: a burst from this thread, counted by a receiving thread.
    let rx_node = Node::new(&a, "bench-rx")?;
    let mut rx = rx_node.subscriber(POWER)?;
    let counter = std::thread::spawn(move || -> anyhow::Result<(u64, f64)> {
        let mut n = 0u64;
        let mut first = None;
        let mut last = Instant::now();
        let start = Instant::now();
        while n < burst as u64 && start.elapsed() < Duration::from_secs(10) {
            match rx.try_recv()? {
                Some(_) => {
                    n += 1;
                    last = Instant::now();
                    first.get_or_insert(last);
                }
                None => {
                    if first.is_some_and(|f: Instant| last.duration_since(f) > Duration::ZERO)
                        && last.elapsed() > Duration::from_millis(300)
                    {
                        break;
                    }
                    std::thread::yield_now();
                }
            }
        }
        let span = first.map_or(0.0, |f| last.duration_since(f).as_secs_f64());
        Ok((n, span))
    });
    std::thread::sleep(Duration::from_millis(200));
    for i in 0..burst as u64 {
        publ.publish(i, sample(i))?;
    }
    let (n, span) = counter
        .join()
        .map_err(|_| anyhow::anyhow!("counter panicked"))??;
    Ok(Figures {
        p50_ns: p50,
        p99_ns: p99,
        msgs_per_s: if span > 0.0 { n as f64 / span } else { 0.0 },
    })
}

type RawFactory<S> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, PowerSample, ()>;

/// The ping and pong services of the raw iceoryx2 baseline, plain iceoryx2 defaults.
fn raw_services<S: iceoryx2::service::Service>(
    node: &iceoryx2::prelude::Node<S>,
) -> anyhow::Result<(RawFactory<S>, RawFactory<S>)> {
    let open = |name: &str| -> anyhow::Result<RawFactory<S>> {
        Ok(node
            .service_builder(&name.try_into()?)
            .publish_subscribe::<PowerSample>()
            .open_or_create()?)
    };
    Ok((open("raw/ping")?, open("raw/pong")?))
}

fn raw_iceoryx2<S: iceoryx2::service::Service>(
    prefix: &str,
    root: &std::path::Path,
    rounds: usize,
) -> anyhow::Result<Figures> {
    use iceoryx2::prelude::*;
    let settings = sailbench_bus::IceoryxSettings {
        prefix: prefix.into(),
        root_path: Some(root.to_path_buf()),
    };
    let config = sailbench_bus::iceoryx_config(&settings)?;
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = Arc::clone(&stop);
    let config2 = config.clone();
    let echo = std::thread::spawn(move || -> anyhow::Result<()> {
        let node = NodeBuilder::new().config(&config2).create::<S>()?;
        let (ping, pong) = raw_services(&node)?;
        let sub = ping.subscriber_builder().create()?;
        let publ = pong.publisher_builder().create()?;
        while !stop2.load(Ordering::Relaxed) {
            if let Some(s) = sub.receive()? {
                let m = *s.payload();
                publ.loan_uninit()?.write_payload(m).send()?;
            } else {
                std::thread::yield_now();
            }
        }
        Ok(())
    });
    let node = NodeBuilder::new().config(&config).create::<S>()?;
    let (ping, pong) = raw_services(&node)?;
    let publ = ping.publisher_builder().create()?;
    let sub = pong.subscriber_builder().create()?;
    std::thread::sleep(Duration::from_millis(300));
    let lat = pingpong(
        |i| {
            publ.loan_uninit()?.write_payload(sample(i)).send()?;
            Ok(())
        },
        || Ok(sub.receive()?.map(|s| s.payload().header.time_ns)),
        rounds,
    );
    stop_and_join(&stop, vec![("echo thread", echo)])?;
    latency_only(lat)
}

type RawZenohSub =
    zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>;

/// One end of the raw zenoh baseline on `session`: a subscriber on `hear` and a blocking,
/// express publisher on `say`, plain zenoh otherwise.
fn raw_zenoh_ends(
    session: &zenoh::Session,
    hear: &'static str,
    say: &'static str,
) -> anyhow::Result<(RawZenohSub, zenoh::pubsub::Publisher<'static>)> {
    use zenoh::qos::CongestionControl;
    use zenoh::Wait;
    let sub = session
        .declare_subscriber(hear)
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let publ = session
        .declare_publisher(say)
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok((sub, publ))
}

fn raw_zenoh(port: u16, rounds: usize) -> anyhow::Result<Figures> {
    use zenoh::Wait;
    let open = |listen: bool| -> anyhow::Result<zenoh::Session> {
        let c = zcfg("raw", listen.then_some(port), (!listen).then_some(port));
        let zc = c.zenoh.to_zenoh_config()?;
        zenoh::open(zc).wait().map_err(|e| anyhow::anyhow!("{e}"))
    };
    let main = open(true)?;
    let other = open(false)?;
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = Arc::clone(&stop);
    let echo = std::thread::spawn(move || -> anyhow::Result<()> {
        let (sub, publ) = raw_zenoh_ends(&other, "raw/ping", "raw/pong")?;
        while !stop2.load(Ordering::Relaxed) {
            match sub.try_recv() {
                Ok(Some(s)) => publ
                    .put(s.payload().to_bytes().into_owned())
                    .wait()
                    .map_err(|e| anyhow::anyhow!("{e}"))?,
                _ => std::thread::yield_now(),
            }
        }
        Ok(())
    });
    let (sub, publ) = raw_zenoh_ends(&main, "raw/pong", "raw/ping")?;
    std::thread::sleep(Duration::from_millis(500));
    let mut buf = Vec::new();
    let lat = pingpong(
        |i| {
            wire::encode_into(&sample(i), &mut buf);
            publ.put(buf.clone())
                .wait()
                .map_err(|e| anyhow::anyhow!("{e}"))
        },
        || match sub.try_recv() {
            Ok(Some(s)) => Ok(wire::decode::<PowerSample>(&s.payload().to_bytes())
                .ok()
                .map(|m| m.header.time_ns)),
            _ => Ok(None),
        },
        rounds,
    );
    stop_and_join(&stop, vec![("echo thread", echo)])?;
    latency_only(lat)
}

/// iceoryx2 -> bridge -> zenoh -> echo -> zenoh -> bridge -> iceoryx2; one-way = half.
fn bridge_path(
    prefix: &str,
    root: &std::path::Path,
    port: u16,
    rounds: usize,
) -> anyhow::Result<Figures> {
    let iox = Bus::open(&icfg("br", prefix, root), "bench-main")?;
    let iox_bridge = Bus::open(&icfg("br", prefix, root), "bench-bridge")?;
    let z_bridge = Bus::open(&zcfg("br", Some(port), None), "bench-bridge")?;
    let z_echo = Bus::open(&zcfg("br", None, Some(port)), "bench-echo")?;
    let stop = Arc::new(AtomicBool::new(false));
    let (s1, s2) = (Arc::clone(&stop), Arc::clone(&stop));
    let bridge = std::thread::spawn(move || -> anyhow::Result<()> {
        let mut b = Bridge::new(
            &iox_bridge,
            &z_bridge,
            "bench-bridge",
            &["power/sample".to_string()],
        )?;
        b.run(|| s1.load(Ordering::Relaxed))?;
        Ok(())
    });
    let echo = std::thread::spawn(move || -> anyhow::Result<()> {
        let node = Node::new(&z_echo, "bench-echo")?;
        let mut sub = node.subscriber(POWER)?;
        let mut publ = node.publisher(POWER)?;
        let me = node.id();
        while !s2.load(Ordering::Relaxed) {
            match sub.try_recv()? {
                Some(m) if m.header.source != me => publ.publish(m.header.time_ns, m)?,
                _ => std::thread::yield_now(),
            }
        }
        Ok(())
    });
    let node = Node::new(&iox, "bench-main")?;
    let me = node.id();
    let mut publ = node.publisher(POWER)?;
    let mut sub = node.subscriber(POWER)?;
    std::thread::sleep(Duration::from_millis(500));
    let lat = pingpong(
        |i| Ok(publ.publish(i, sample(i))?),
        || loop {
            match sub.try_recv()? {
                Some(m) if m.header.source == me => continue,
                Some(m) => return Ok(Some(m.header.time_ns)),
                None => return Ok(None),
            }
        },
        rounds,
    );
    stop_and_join(
        &stop,
        vec![("bridge thread", bridge), ("echo thread", echo)],
    )?;
    latency_only(lat)
}

/// Measures and writes the figures (one JSON object with `json`) to `out`; `exe` is the
/// `sailbench` program, whose `node` processes the lockstep tick over iceoryx2 is measured on.
pub fn bus_bench(a: &BusBench, exe: &std::path::Path, out: &mut dyn Write) -> anyhow::Result<()> {
    let dir = tempfile::tempdir().context("cannot make a temporary directory")?;
    let root = dir.path();
    let pid = std::process::id();
    let prefix = format!("sbb{pid}_");
    let r = a.rounds;
    let raw_iox = raw_iceoryx2::<iceoryx2::prelude::ipc::Service>(&format!("{prefix}r0"), root, r)?;
    let raw_zen = raw_zenoh(a.port + 5, r / 4)?;
    let inproc = {
        let (ping, pong) = (Bus::in_process(), Bus::in_process());
        ours(ping.clone(), pong.clone(), ping, pong, r, a.burst)?
    };
    let iox = ours(
        Bus::open(&icfg("ping", &prefix, root), "bench-a")?,
        Bus::open(&icfg("pong", &prefix, root), "bench-b")?,
        Bus::open(&icfg("ping", &prefix, root), "bench-c")?,
        Bus::open(&icfg("pong", &prefix, root), "bench-d")?,
        r,
        a.burst,
    )?;
    // Each raw baseline is measured before and after our path; the faster of the two is
    // kept, so run-order effects on this shared machine never flatter our ratio.
    let raw_iox = best(
        raw_iceoryx2::<iceoryx2::prelude::ipc::Service>(&format!("{prefix}r1"), root, r)?,
        raw_iox,
    );
    let raw_iox_ts = raw_iceoryx2::<iceoryx2::prelude::ipc_threadsafe::Service>(
        &format!("{prefix}ts"),
        root,
        r,
    )?;
    let p = a.port;
    let zen = ours(
        Bus::open(&zcfg("ping", Some(p), None), "bench-a")?,
        Bus::open(&zcfg("pong", Some(p + 1), None), "bench-b")?,
        Bus::open(&zcfg("ping", None, Some(p)), "bench-c")?,
        Bus::open(&zcfg("pong", None, Some(p + 1)), "bench-d")?,
        r / 4,
        a.burst / 5,
    )?;
    let raw_zen = best(raw_zenoh(p + 2, r / 4)?, raw_zen);
    let bridge = bridge_path(&prefix, root, p + 3, r / 4)?;
    let rounds = zenoh_interleaved(p + 6, a.zenoh_rounds, r / 4)?;

    let tick_in_process = {
        let t = tempfile::NamedTempFile::new()?;
        let wall = sailbench_runner::demo::in_process(&DemoRun {
            cfg: &BusConfig::default(),
            steps: a.steps,
            dt_ns: 20_000_000,
            seed: 1,
            transcript: t.path(),
            zenoh_port: 0,
            exe,
        })?;
        wall / a.steps as f64 * 1e6
    };
    let tick_iox = {
        let t = tempfile::NamedTempFile::new()?;
        let cfg = icfg("tick", &prefix, root);
        let rep = sailbench_runner::demo::processes(&DemoRun {
            cfg: &cfg,
            steps: a.steps,
            dt_ns: 20_000_000,
            seed: 1,
            transcript: t.path(),
            zenoh_port: p + 4,
            exe,
        })?;
        let (p50, _) = percentiles(rep.step_ns);
        p50 / 1000.0
    };

    let (open_us, scan_us, shm_files) = open_and_scan(&prefix, root)?;

    let ratio = |x: &Figures, raw: &Figures| x.p50_ns / raw.p50_ns;
    let entry = |f: &Figures, raw: Option<&Figures>| {
        json!({
            "p50_ns": f.p50_ns.round(),
            "p99_ns": f.p99_ns.round(),
            "msgs_per_s": if f.msgs_per_s.is_finite() { json!(f.msgs_per_s.round()) } else { json!(null) },
            "ratio_to_raw_p50": raw.map(|r| (ratio(f, r) * 1000.0).round() / 1000.0),
        })
    };
    let iox_vs_threadsafe = ratio(&iox, &raw_iox_ts);
    let json = json!({
        "backends": {
            "in_process": entry(&inproc, None),
            "iceoryx2": entry(&iox, Some(&raw_iox)),
            "zenoh": entry(&zen, Some(&raw_zen)),
            "bridge": entry(&bridge, Some(&raw_zen)),
            "raw_iceoryx2": entry(&raw_iox, Some(&raw_iox)),
            "raw_iceoryx2_threadsafe": entry(&raw_iox_ts, Some(&raw_iox)),
            "raw_zenoh": entry(&raw_zen, Some(&raw_zen)),
        },
        "lockstep_tick_us": {
            "in_process": (tick_in_process * 100.0).round() / 100.0,
            "iceoryx2": (tick_iox * 100.0).round() / 100.0,
        },
        "iceoryx2_ratio_to_raw_threadsafe_p50": (iox_vs_threadsafe * 1000.0).round() / 1000.0,
        "iceoryx2_open_drop_us": open_us.round(),
        "unfinished_scan_us": (scan_us * 10.0).round() / 10.0,
        "unfinished_scan_ratio_to_open_drop": (scan_us / open_us * 1e4).round() / 1e4,
        "shm_files": shm_files,
        "zenoh_interleaved": rounds.json(),
        "lockstep_services": sailbench_demo::SERVICES.len(),
        "payload": "PowerSample",
        "payload_bytes_shm": std::mem::size_of::<PowerSample>(),
        "payload_bytes_wire": wire::encode(&sample(123_456)).len(),
    });
    if a.json {
        writeln!(out, "{json}")?;
        return Ok(());
    }
    writeln!(
        out,
        "one-way latency (half a busy-polled round trip), payload PowerSample"
    )?;
    writeln!(
        out,
        "{:<14} {:>10} {:>10} {:>12} {:>8}",
        "backend", "p50 us", "p99 us", "msgs/s", "x raw"
    )?;
    let rows = [
        ("in-process", &inproc, None),
        ("iceoryx2", &iox, Some(&raw_iox)),
        ("raw iceoryx2", &raw_iox, None),
        ("raw iox2 ts", &raw_iox_ts, Some(&raw_iox)),
        ("zenoh", &zen, Some(&raw_zen)),
        ("raw zenoh", &raw_zen, None),
        ("bridge path", &bridge, Some(&raw_zen)),
    ];
    for (name, f, raw) in rows {
        writeln!(
            out,
            "{:<14} {:>10.2} {:>10.2} {:>12} {:>8}",
            name,
            f.p50_ns / 1000.0,
            f.p99_ns / 1000.0,
            if f.msgs_per_s.is_finite() {
                format!("{:.0}", f.msgs_per_s)
            } else {
                "-".into()
            },
            raw.map_or("-".into(), |r| format!("{:.2}", ratio(f, r)))
        )?;
    }
    writeln!(
            out,
            "our iceoryx2 path against raw ipc_threadsafe (the service type it uses): {iox_vs_threadsafe:.2}x")?;
    writeln!(out, "{}", rounds.line())?;
    writeln!(
            out,
        "lockstep tick, {} services: in-process {:.2} us/step, iceoryx2 processes p50 {:.2} us/step",
        sailbench_demo::SERVICES.len(),
        tick_in_process,
        tick_iox
    )?;
    writeln!(
            out,
        "iceoryx2 bus open+drop {open_us:.0} us (median); of it, each of its two scans for unfinished segments {scan_us:.1} us ({:.4}x) over {shm_files} files in /dev/shm",
        scan_us / open_us
    )?;
    Ok(())
}

/// Medians of an iceoryx2 bus's open and drop (which scan for unfinished segments, once
/// each) and of one such scan alone, in microseconds, with the number of files scanned.
fn open_and_scan(prefix: &str, root: &std::path::Path) -> anyhow::Result<(f64, f64, usize)> {
    const N: usize = 21;
    let (mut open, mut scan) = (Vec::with_capacity(N), Vec::with_capacity(N));
    for _ in 0..N {
        let t = std::time::Instant::now();
        drop(Bus::open(&icfg("open", prefix, root), "bench-open")?);
        open.push(t.elapsed().as_nanos() as u64);
        let t = std::time::Instant::now();
        sailbench_bus::unfinished::remove_unfinished_segments(prefix);
        scan.push(t.elapsed().as_nanos() as u64);
    }
    let files = std::fs::read_dir("/dev/shm").map_or(0, |d| d.count());
    Ok((percentiles(open).0 / 1e3, percentiles(scan).0 / 1e3, files))
}

/// Raw zenoh against our zenoh backend, round by round.
struct Interleaved {
    /// Per round: raw p50, ours p50 (ns).
    p50s: Vec<(f64, f64)>,
}

impl Interleaved {
    /// Per-round ratios, sorted.
    fn ratios(&self) -> Vec<f64> {
        let mut r: Vec<f64> = self.p50s.iter().map(|(raw, ours)| ours / raw).collect();
        r.sort_by(f64::total_cmp);
        r
    }

    fn median(&self) -> f64 {
        let r = self.ratios();
        match r.len() {
            0 => f64::NAN,
            n if n % 2 == 1 => r[n / 2],
            n => (r[n / 2 - 1] + r[n / 2]) / 2.0,
        }
    }

    fn json(&self) -> serde_json::Value {
        let r = self.ratios();
        let round3 = |x: f64| (x * 1000.0).round() / 1000.0;
        json!({
            "rounds": self.p50s.len(),
            "raw_p50_ns": self.p50s.iter().map(|p| p.0.round()).collect::<Vec<_>>(),
            "ours_p50_ns": self.p50s.iter().map(|p| p.1.round()).collect::<Vec<_>>(),
            "ratio_median": round3(self.median()),
            "ratio_min": r.first().copied().map(round3),
            "ratio_max": r.last().copied().map(round3),
        })
    }

    fn line(&self) -> String {
        let r = self.ratios();
        format!(
            "zenoh backend against raw zenoh, {} interleaved rounds: median ratio of p50 {:.2}x (range {:.2}-{:.2}x)",
            self.p50s.len(),
            self.median(),
            r.first().copied().unwrap_or(f64::NAN),
            r.last().copied().unwrap_or(f64::NAN)
        )
    }
}

/// `n` rounds, each of raw zenoh and our zenoh backend on fresh sessions and ports (three
/// per round from `port`), the one measured first alternating, so that neither gains from
/// the machine's state: a shared machine's load moves both figures of a round together.
fn zenoh_interleaved(port: u16, n: usize, rounds: usize) -> anyhow::Result<Interleaved> {
    let mut p50s = Vec::new();
    for k in 0..n {
        let p = port + 3 * k as u16;
        let ours_once = || {
            ours(
                Bus::open(&zcfg("ping", Some(p), None), "bench-a")?,
                Bus::open(&zcfg("pong", Some(p + 1), None), "bench-b")?,
                Bus::open(&zcfg("ping", None, Some(p)), "bench-c")?,
                Bus::open(&zcfg("pong", None, Some(p + 1)), "bench-d")?,
                rounds,
                0,
            )
        };
        let (raw, us) = if k % 2 == 0 {
            let raw = raw_zenoh(p + 2, rounds)?;
            (raw, ours_once()?)
        } else {
            let us = ours_once()?;
            (raw_zenoh(p + 2, rounds)?, us)
        };
        p50s.push((raw.p50_ns, us.p50_ns));
    }
    Ok(Interleaved { p50s })
}
