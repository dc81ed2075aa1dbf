//! `sailbench bench links`: zenoh's `tcp/`, `tls/` and `quic/` links between two sessions on
//! loopback, the secured ones with mutual TLS (certificates made for the run), measured in
//! the same run so the cost of the security reads as a ratio against plain TCP.
//!
//! Two measurements per link:
//! - round trip: one small message out, its echo back, one at a time (p50/p99 one way);
//! - lockstep pattern: both sessions publish a burst of messages per step and wait for the
//!   other's burst of that step before the next, as the clock and its participants do. A
//!   step whose burst is not complete after the step timeout is a stall: the link kept a
//!   message back. The run of that link stops there and reports the step.

use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};

/// How long a round trip may take before it counts as lost. Generous: on a loaded machine
/// (a test suite on two cores) a process can be off the CPU for well over a second, and a
/// round trip that comes back late is slow, not lost; its time is in the percentiles.
const LOST_AFTER: Duration = Duration::from_secs(5);

use anyhow::{anyhow, Context};
use serde_json::json;
use zenoh::qos::CongestionControl;
use zenoh::Wait;

/// `sailbench bench links`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct LinksBench {
    /// Print one JSON object.
    #[cfg_attr(feature = "clap", arg(long))]
    pub json: bool,
    /// Round trips per link.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 3000))]
    pub rounds: usize,
    /// Lockstep-pattern steps per link.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 3000))]
    pub steps: u64,
    /// Messages each side publishes per step.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 8))]
    pub burst: u32,
    /// A step not complete after this long is a stall, ms.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 3000))]
    pub step_timeout_ms: u64,
    /// First loopback port (one per link).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 17480))]
    pub port: u16,
    /// Links to measure (the first is the baseline of the ratios).
    #[cfg_attr(feature = "clap", arg(long, value_delimiter = ',', default_values_t = ["tcp".to_string(), "tls".to_string(), "quic".to_string()]))]
    pub links: Vec<String>,
}

/// What one link measured.
#[derive(Debug, Clone, Default)]
struct LinkFigures {
    rtt_p50_us: f64,
    rtt_p99_us: f64,
    lost_rounds: u64,
    steps_done: u64,
    steps_per_s: f64,
    stalled_at: Option<u64>,
    stall_detail: String,
}

fn session(
    link: &str,
    port: u16,
    listen: bool,
    certs: &Path,
    who: &str,
) -> anyhow::Result<zenoh::Session> {
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, k: &str, v: String| {
        c.insert_json5(k, &v)
            .map_err(|e| anyhow!("zenoh config {k} = {v}: {e}"))
    };
    set(&mut c, "mode", "\"peer\"".into())?;
    set(&mut c, "scouting/multicast/enabled", "false".into())?;
    set(&mut c, "timestamping/enabled", "false".into())?;
    let ep = format!("[\"{link}/127.0.0.1:{port}\"]");
    if listen {
        set(&mut c, "listen/endpoints", ep)?;
    } else {
        set(&mut c, "listen/endpoints", "[]".into())?;
        set(&mut c, "connect/endpoints", ep)?;
    }
    if link != "tcp" {
        set(
            &mut c,
            "transport/link/tls",
            sailbench_rigs::zenoh_config::tls_json5(certs, who, true)?,
        )?;
    }
    zenoh::open(c)
        .wait()
        .map_err(|e| anyhow!("opening a zenoh session on {link}/127.0.0.1:{port}: {e}"))
}

type Sub = zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>;

fn ports(
    s: &zenoh::Session,
    out: &str,
    inp: &str,
) -> anyhow::Result<(zenoh::pubsub::Publisher<'static>, Sub)> {
    let p = s
        .declare_publisher(out.to_string())
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let sub = s
        .declare_subscriber(inp.to_string())
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    Ok((p, sub))
}

fn word(bytes: &[u8], i: usize) -> u64 {
    let mut w = [0u8; 8];
    w.copy_from_slice(&bytes[i * 8..i * 8 + 8]);
    u64::from_le_bytes(w)
}

/// One side of the lockstep pattern: publish `burst` messages of step k, then wait for the
/// other side's `burst` of step k. Returns the steps completed, or where it stalled.
fn lockstep_side(
    publ: &zenoh::pubsub::Publisher<'static>,
    sub: &Sub,
    steps: u64,
    burst: u32,
    timeout: Duration,
) -> Result<u64, (u64, u32)> {
    let mut seen: HashMap<u64, u32> = HashMap::new();
    let mut buf = vec![0u8; 64];
    for step in 0..steps {
        for i in 0..burst {
            buf[..8].copy_from_slice(&step.to_le_bytes());
            buf[8..16].copy_from_slice(&u64::from(i).to_le_bytes());
            if publ.put(buf.clone()).wait().is_err() {
                return Err((step, 0));
            }
        }
        let start = Instant::now();
        while seen.get(&step).copied().unwrap_or(0) < burst {
            let left = timeout.saturating_sub(start.elapsed());
            if left.is_zero() {
                return Err((step, seen.get(&step).copied().unwrap_or(0)));
            }
            if let Ok(Some(s)) = sub.recv_timeout(left.min(Duration::from_millis(50))) {
                let b = s.payload().to_bytes();
                if b.len() >= 16 {
                    *seen.entry(word(&b, 0)).or_default() += 1;
                }
            }
        }
        seen.remove(&step);
    }
    Ok(steps)
}

fn measure(link: &str, port: u16, certs: &Path, a: &LinksBench) -> anyhow::Result<LinkFigures> {
    let listener = session(link, port, true, certs, "a")?;
    let dialer = session(link, port, false, certs, "b")?;
    let tag = format!("bench/links/{link}");
    let mut out = LinkFigures::default();

    // Round trips: the dialer echoes.
    {
        let (ping, pongs) = ports(&listener, &format!("{tag}/ping"), &format!("{tag}/pong"))?;
        let (pong, pings) = ports(&dialer, &format!("{tag}/pong"), &format!("{tag}/ping"))?;
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let stop2 = std::sync::Arc::clone(&stop);
        let echo = std::thread::spawn(move || {
            while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
                if let Ok(Some(s)) = pings.recv_timeout(Duration::from_millis(20)) {
                    let _ = pong.put(s.payload().to_bytes().into_owned()).wait();
                }
            }
        });
        // Until the echo answers (the link and the declarations are up).
        let up = Instant::now();
        loop {
            ping.put(u64::MAX.to_le_bytes().to_vec())
                .wait()
                .map_err(|e| anyhow!("{e}"))?;
            if pongs
                .recv_timeout(Duration::from_millis(100))
                .ok()
                .flatten()
                .is_some()
            {
                break;
            }
            if up.elapsed() > Duration::from_secs(20) {
                stop.store(true, std::sync::atomic::Ordering::Relaxed);
                let _ = echo.join();
                anyhow::bail!("{link}: the two sessions did not connect within 20 s");
            }
        }
        while pongs.try_recv().ok().flatten().is_some() {}
        // Not `bench bus`'s `pingpong`: that stops at the first lost round trip, this
        // counts them and goes on, which is what tells a lossy link from a dead one.
        let mut one_way = Vec::with_capacity(a.rounds);
        for i in 0..a.rounds as u64 {
            let t0 = Instant::now();
            ping.put(i.to_le_bytes().to_vec())
                .wait()
                .map_err(|e| anyhow!("{e}"))?;
            loop {
                match pongs.recv_timeout(LOST_AFTER.saturating_sub(t0.elapsed())) {
                    Ok(Some(s))
                        if s.payload().to_bytes().len() == 8
                            && word(&s.payload().to_bytes(), 0) == i =>
                    {
                        one_way.push(t0.elapsed().as_nanos() as u64 / 2);
                        break;
                    }
                    Ok(Some(_)) => continue,
                    _ => {
                        out.lost_rounds += 1;
                        break;
                    }
                }
            }
        }
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        echo.join().map_err(|_| anyhow!("echo thread panicked"))?;
        if !one_way.is_empty() {
            let (p50, p99) = crate::percentiles(one_way);
            out.rtt_p50_us = 2.0 * p50 / 1e3;
            out.rtt_p99_us = 2.0 * p99 / 1e3;
        }
    }

    // The lockstep pattern, both sides at once.
    {
        let (pa, sa) = ports(&listener, &format!("{tag}/ab"), &format!("{tag}/ba"))?;
        let (pb, sb) = ports(&dialer, &format!("{tag}/ba"), &format!("{tag}/ab"))?;
        // Let both subscriptions reach the other side before the first step.
        std::thread::sleep(Duration::from_millis(300));
        let timeout = Duration::from_millis(a.step_timeout_ms);
        let (steps, burst) = (a.steps, a.burst);
        let t0 = Instant::now();
        let other = std::thread::spawn(move || lockstep_side(&pb, &sb, steps, burst, timeout));
        let mine = lockstep_side(&pa, &sa, steps, burst, timeout);
        let theirs = other
            .join()
            .map_err(|_| anyhow!("lockstep side panicked"))?;
        let wall = t0.elapsed().as_secs_f64();
        let (done, stall) = match (mine, theirs) {
            (Ok(n), Ok(_)) => (n, None),
            (Err((k, got)), _) => (k, Some((k, got, "listener"))),
            (Ok(_), Err((k, got))) => (k, Some((k, got, "dialer"))),
        };
        out.steps_done = done;
        out.steps_per_s = done as f64 / wall;
        if let Some((k, got, who)) = stall {
            out.stalled_at = Some(k);
            out.stall_detail = format!(
                "the {who} had {got} of the {burst} messages of step {k} after {} ms",
                a.step_timeout_ms
            );
        }
    }
    drop(listener.close().wait());
    drop(dialer.close().wait());
    Ok(out)
}

/// Measures and writes the figures (one JSON object with `json`) to `out`; each link's end
/// is told on `progress`.
pub fn links_bench(
    a: &LinksBench,
    out: &mut dyn Write,
    progress: &mut dyn Write,
) -> anyhow::Result<()> {
    if a.links.is_empty() {
        anyhow::bail!("--links: expected at least one of tcp, tls, quic");
    }
    for l in &a.links {
        if !matches!(l.as_str(), "tcp" | "tls" | "quic") {
            anyhow::bail!("--links {l:?}: expected tcp, tls or quic");
        }
    }
    if a.burst == 0 || a.steps == 0 || a.rounds == 0 {
        anyhow::bail!("--rounds, --steps and --burst: expected at least 1");
    }
    let dir = tempfile::tempdir().context("a temporary directory for the certificates")?;
    sailbench_rigs::certs::make(
        dir.path(),
        &["127.0.0.1".to_string()],
        &["a".to_string(), "b".to_string()],
        false,
    )?;
    let mut rows = Vec::new();
    for (i, link) in a.links.iter().enumerate() {
        let port = a.port + i as u16;
        let f = measure(link, port, dir.path(), a)?;
        if !a.json {
            writeln!(progress, "bench links: {link} measured")?;
        }
        rows.push((link.clone(), f));
    }
    let base = rows[0].1.clone();
    let ratio = |x: f64, b: f64| if b > 0.0 { x / b } else { f64::NAN };
    if a.json {
        let v: Vec<_> = rows
            .iter()
            .map(|(l, f)| {
                json!({
                    "link": l,
                    "rtt_p50_us": f.rtt_p50_us,
                    "rtt_p99_us": f.rtt_p99_us,
                    "rtt_p50_vs_baseline": ratio(f.rtt_p50_us, base.rtt_p50_us),
                    "lost_rounds": f.lost_rounds,
                    "lockstep_steps": a.steps,
                    "lockstep_steps_done": f.steps_done,
                    "lockstep_steps_per_s": f.steps_per_s,
                    "lockstep_vs_baseline": ratio(f.steps_per_s, base.steps_per_s),
                    "stalled_at_step": f.stalled_at,
                    "stall": f.stall_detail,
                })
            })
            .collect();
        writeln!(
            out,
            "{}",
            json!({ "baseline": rows[0].0, "burst": a.burst, "links": v })
        )?;
        return Ok(());
    }
    writeln!(
        out,
        "zenoh links on loopback, two peer sessions, mutual TLS on tls/ and quic/ (baseline {}):",
        rows[0].0
    )?;
    writeln!(out, "{:<6} {:>12} {:>12} {:>8} {:>6} {:>16} {:>8}  lockstep pattern ({} steps, {} messages each way per step)",
        "link", "rtt p50 µs", "rtt p99 µs", "×base", "lost", "steps/s", "×base", a.steps, a.burst
    )?;
    for (l, f) in &rows {
        let state = match f.stalled_at {
            Some(k) => format!("STALLED at step {k}: {}", f.stall_detail),
            None => format!("all {} steps", f.steps_done),
        };
        writeln!(
            out,
            "{:<6} {:>12.1} {:>12.1} {:>8.2} {:>6} {:>16.0} {:>8.2}  {state}",
            l,
            f.rtt_p50_us,
            f.rtt_p99_us,
            ratio(f.rtt_p50_us, base.rtt_p50_us),
            f.lost_rounds,
            f.steps_per_s,
            ratio(f.steps_per_s, base.steps_per_s),
        )?;
    }
    Ok(())
}
