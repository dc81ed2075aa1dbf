//! `sailbench bench campaign`: real-time factors of a campaign in one process and recorded,
//! and of one of its runs on the process layouts, each against its baseline measured in the
//! same invocation (the work is in [`sailbench_scenarios::bench`]).

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;
use sailbench_scenarios::bench::{campaign_bench as run_bench, BenchOptions, Figure};

/// `sailbench bench campaign`.
#[derive(Args, Debug)]
pub struct CampaignBench {
    /// The campaign timed in one process.
    #[arg(long, default_value = "scenarios/paper-theta-sweep.toml")]
    pub scenario: PathBuf,
    /// Runs at once (default: the cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Keep the time series in the unrecorded campaign too (the recorded one always has them,
    /// as `sailbench campaign` runs by default).
    #[arg(long)]
    pub series: bool,
    /// Longest wait for a process of a process layout, s.
    #[arg(long, default_value_t = 60.0)]
    pub timeout_s: f64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn line(name: &str, f: &Figure) {
    print!(
        "{name:<22} {:>2} runs {:>2} proc {:>8.0} s sim in {:>7.3} s: {:>7.0}x real time",
        f.runs, f.processes, f.sim_s, f.wall_s, f.real_time_factor
    );
    if let (Some(s), Some(same)) = (f.slowdown_vs_in_process, f.same_record) {
        print!(
            "; {s:.2}x the baseline's wall; same record: {}",
            if same { "yes" } else { "NO" }
        );
    }
    println!();
}

/// `sailbench bench campaign`.
pub fn campaign_bench(a: &CampaignBench) -> anyhow::Result<()> {
    if !(a.timeout_s.is_finite() && a.timeout_s > 0.0) {
        anyhow::bail!(
            "--timeout-s {}: expected a positive number of seconds",
            a.timeout_s
        );
    }
    let opts = BenchOptions {
        jobs: a.jobs.unwrap_or_else(super::campaign::cores),
        series: a.series,
        exe: std::env::current_exe().context("cannot find the sailbench executable")?,
        timeout: std::time::Duration::from_secs_f64(a.timeout_s),
    };
    let b = run_bench(&a.scenario, &opts)?;
    if a.json {
        println!("{}", serde_json::to_string(&b)?);
        return Ok(());
    }
    println!(
        "campaign {} on {} threads; the process layouts sail {} (baseline: the same run in one process)",
        a.scenario.display(),
        b.jobs,
        b.run
    );
    line("in one process", &b.in_process);
    line("recorded (series+MCAP)", &b.recorded);
    line("iceoryx2, 2 processes", &b.iceoryx2_two_process);
    line("zenoh, 2 processes", &b.zenoh_two_process);
    line("iceoryx2, per service", &b.iceoryx2_per_service);
    Ok(())
}
