//! `sailbench bench record`: what recording costs a run, against the same run unrecorded.

use std::io::Write;
use std::time::Instant;

use sailbench_recorder::read_file;
use sailbench_rigs::{EmulationSetup, Layout};
use sailbench_runner::{sail_run, RunEnv};

/// `sailbench bench record`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct RecordBench {
    /// Loops per run (theta 40, seed 1, generated force map).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 5))]
    pub loops: u32,
    /// Measurements of each kind (the best is kept, against the noise of a shared machine).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 5))]
    pub repeats: u32,
    /// Print one JSON object.
    #[cfg_attr(feature = "clap", arg(long))]
    pub json: bool,
}

/// One run; with `record` the recorder writes it to a temporary file. (wall s, sim s, file
/// bytes, messages recorded).
fn one_run(
    setup: &EmulationSetup,
    loops: u32,
    record: bool,
) -> anyhow::Result<(f64, f64, u64, usize)> {
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("bench.mcap");
    let layout = Layout::per_service(sailbench_rigs::rig::Transport::InProcess, "")?;
    let mut env = RunEnv {
        mcap: record.then(|| path.clone()),
        ..RunEnv::default()
    };
    let start = Instant::now();
    let outcome = sail_run(
        &layout,
        setup,
        &sailbench_rigs::RunPlan::new(loops, 900.0),
        &mut env,
    )?;
    let wall = start.elapsed().as_secs_f64();
    let (bytes, messages) = if record {
        let n = read_file(&path)?.messages.len();
        (std::fs::metadata(&path)?.len(), n)
    } else {
        (0, 0)
    };
    Ok((wall, outcome.record.sim_s, bytes, messages))
}

/// `sailbench bench record`.
/// Measures and writes the figures (one JSON object with `json`) to `out`.
pub fn record_bench(a: &RecordBench, out: &mut dyn Write) -> anyhow::Result<()> {
    let setup = EmulationSetup::generated(40.0, 1)?;
    let mut base = f64::INFINITY;
    let mut rec = f64::INFINITY;
    let (mut sim_s, mut bytes, mut messages) = (0.0, 0, 0);
    for _ in 0..a.repeats.max(1) {
        base = base.min(one_run(&setup, a.loops, false)?.0);
        let (w, s, b, m) = one_run(&setup, a.loops, true)?;
        rec = rec.min(w);
        (sim_s, bytes, messages) = (s, b, m);
    }
    let ratio = rec / base;
    if a.json {
        let j = serde_json::json!({
            "sim_s": sim_s, "wall_s_unrecorded": base, "wall_s_recorded": rec,
            "ratio": ratio, "file_bytes": bytes, "messages": messages,
        });
        writeln!(out, "{j}")?;
    } else {
        writeln!(
            out,
            "{} loops at theta 40 ({sim_s:.0} s of sim), best of {}: unrecorded {base:.3} s, recorded {rec:.3} s wall: {ratio:.2}x",
            a.loops, a.repeats
        )?;
        writeln!(
            out,
            "recording: {messages} messages, {:.2} MB ({:.0} bytes/message, {:.0} messages/s of wall)",
            bytes as f64 / 1e6,
            bytes as f64 / messages.max(1) as f64,
            messages as f64 / rec
        )?;
    }
    Ok(())
}
