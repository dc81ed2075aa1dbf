//! `bench rt`: how evenly the real-time clock's loop hits its schedule.
//!
//! The loop under test is the one `Clock::run_realtime` uses: absolute deadlines
//! (`start + k * period`), a coarse sleep then a short spin (`lockstep::wait_until`). The
//! baseline in the same run is the plain loop `thread::sleep(period)` with relative
//! deadlines. Jitter is the lateness of each wake-up against its deadline; a miss is a wake
//! more than one period late (what the clock counts as a deadline miss).

use std::io::Write;
use std::time::{Duration, Instant};

use sailbench_bus::lockstep::wait_until;

/// `sailbench bench rt`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct RtBench {
    /// Loop rate, Hz.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 50.0))]
    pub rate: f64,
    /// Seconds per loop kind.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 5.0))]
    pub seconds: f64,
    /// Print one JSON object.
    #[cfg_attr(feature = "clap", arg(long))]
    pub json: bool,
}

struct Jitter {
    p50_us: f64,
    p99_us: f64,
    max_us: f64,
    missed: u64,
}

fn stats(late_ns: &mut [u64], period: Duration) -> Jitter {
    late_ns.sort_unstable();
    let q = |f: f64| {
        let i = ((late_ns.len().saturating_sub(1)) as f64 * f).round() as usize;
        late_ns.get(i).copied().unwrap_or(0) as f64 / 1000.0
    };
    Jitter {
        p50_us: q(0.5),
        p99_us: q(0.99),
        max_us: q(1.0),
        missed: late_ns
            .iter()
            .filter(|&&l| l > period.as_nanos() as u64)
            .count() as u64,
    }
}

/// The scheduler of the real-time clock: absolute deadlines, sleep then spin.
fn clock_loop(period: Duration, n: u64) -> Vec<u64> {
    let start = Instant::now();
    let mut late = Vec::with_capacity(n as usize);
    for k in 1..=n {
        let due = start + period * k as u32;
        wait_until(due);
        late.push(Instant::now().saturating_duration_since(due).as_nanos() as u64);
    }
    late
}

/// The baseline: sleep one period after each wake.
fn sleep_loop(period: Duration, n: u64) -> Vec<u64> {
    let mut late = Vec::with_capacity(n as usize);
    let mut due = Instant::now() + period;
    for _ in 0..n {
        std::thread::sleep(period);
        let now = Instant::now();
        late.push(now.saturating_duration_since(due).as_nanos() as u64);
        due = now + period;
    }
    late
}

/// Measures and writes the figures (one JSON object with `json`) to `out`.
pub fn rt_bench(a: &RtBench, out: &mut dyn Write) -> anyhow::Result<()> {
    if !(a.rate > 0.0 && a.rate <= 10_000.0) {
        anyhow::bail!("--rate {}: expected 0 < rate <= 10000 Hz", a.rate);
    }
    if !(a.seconds > 0.0 && a.seconds <= 3600.0) {
        anyhow::bail!("--seconds {}: expected 0 < seconds <= 3600", a.seconds);
    }
    let period = Duration::from_secs_f64(1.0 / a.rate);
    let n = ((a.seconds * a.rate).round() as u64).max(1);
    let clock = stats(&mut clock_loop(period, n), period);
    let base = stats(&mut sleep_loop(period, n), period);
    let ratio = |x: f64, b: f64| if b > 0.0 { x / b } else { f64::NAN };
    if a.json {
        writeln!(
            out,
            "{}",
            serde_json::json!({
                "rate_hz": a.rate,
                "loops": n,
                "jitter_p50_us": clock.p50_us,
                "jitter_p99_us": clock.p99_us,
                "jitter_max_us": clock.max_us,
                "missed": clock.missed,
                "baseline_sleep": {
                    "jitter_p50_us": base.p50_us,
                    "jitter_p99_us": base.p99_us,
                    "jitter_max_us": base.max_us,
                    "missed": base.missed,
                },
                "p50_ratio_to_baseline": ratio(clock.p50_us, base.p50_us),
                "p99_ratio_to_baseline": ratio(clock.p99_us, base.p99_us),
            })
        )?;
    } else {
        writeln!(out, "bench rt: {n} loops at {} Hz per kind", a.rate)?;
        writeln!(
            out,
            "  real-time clock loop: jitter p50 {:.1} us, p99 {:.1} us, max {:.1} us, missed {}",
            clock.p50_us, clock.p99_us, clock.max_us, clock.missed
        )?;
        writeln!(
            out,
            "  plain sleep loop:     jitter p50 {:.1} us, p99 {:.1} us, max {:.1} us, missed {}",
            base.p50_us, base.p99_us, base.max_us, base.missed
        )?;
        writeln!(
            out,
            "  ratio clock / sleep: p50 {:.3}x, p99 {:.3}x",
            ratio(clock.p50_us, base.p50_us),
            ratio(clock.p99_us, base.p99_us)
        )?;
    }
    Ok(())
}
