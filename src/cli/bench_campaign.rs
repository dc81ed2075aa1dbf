//! `sailbench bench campaign`: real-time factors of a campaign in one process and recorded,
//! and of one of its runs on the process layouts, each against its baseline measured in the
//! same invocation (the work is in [`sailbench_studies::bench`]).

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;
use sailbench_studies::bench::{campaign_bench as run_bench, BenchOptions};

/// `sailbench bench campaign`.
#[derive(Args, Debug)]
pub struct CampaignBench {
    /// The campaign timed in one process.
    #[arg(long, default_value = "scenarios/paper-theta-sweep.toml")]
    pub scenario: PathBuf,
    #[command(flatten)]
    pub jobs: super::campaign::Jobs,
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

/// `sailbench bench campaign`.
pub fn campaign_bench(a: &CampaignBench) -> anyhow::Result<()> {
    if !(a.timeout_s.is_finite() && a.timeout_s > 0.0) {
        anyhow::bail!(
            "--timeout-s {}: expected a positive number of seconds",
            a.timeout_s
        );
    }
    let opts = BenchOptions {
        jobs: a.jobs.get(),
        series: a.series,
        exe: std::env::current_exe().context("cannot find the sailbench executable")?,
        timeout: std::time::Duration::from_secs_f64(a.timeout_s),
    };
    let b = run_bench(&a.scenario, &opts)?;
    if a.json {
        println!("{}", serde_json::to_string(&b)?);
        return Ok(());
    }
    print!("{}", b.text(&a.scenario));
    Ok(())
}
