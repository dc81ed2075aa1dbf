//! `sailbench polar`: the boat's steady speed, VMG and leeway at each heading off the wind,
//! with a scenario's boat, wind and controllers (the work is in `sailbench_scenarios::polar`).

use std::path::PathBuf;

use clap::Args;
use sailbench_scenarios::{polar, Campaign};

/// `sailbench polar`.
#[derive(Args, Debug)]
pub struct PolarArgs {
    /// The scenario whose boat, wind, sensors and controllers sail the legs (its first run's).
    #[arg(default_value = "scenarios/paper-theta-sweep.toml")]
    pub scenario: PathBuf,
    /// Headings off the wind, degrees (default 30, 35, ..., 90).
    #[arg(long, value_delimiter = ',')]
    pub theta: Vec<f64>,
    /// Seeds of the gusts and the compass noise, one leg per seed and heading (default 1-4).
    #[arg(long, value_delimiter = ',')]
    pub seeds: Vec<u64>,
    /// Seconds sailed before measuring (default 30).
    #[arg(long)]
    pub settle_s: Option<f64>,
    /// Seconds measured (default 60).
    #[arg(long)]
    pub measure_s: Option<f64>,
    /// Print JSON instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// `sailbench polar ...`.
pub fn polar_cmd(a: PolarArgs) -> anyhow::Result<()> {
    let campaign = Campaign::load(&a.scenario)?;
    let run = campaign
        .runs
        .get(0)
        .ok_or_else(|| anyhow::anyhow!("{}: no runs", a.scenario.display()))?;
    let d = polar::PolarOptions::default();
    let opts = polar::PolarOptions {
        thetas_deg: or_default(a.theta, d.thetas_deg),
        seeds: or_default(a.seeds, d.seeds),
        settle_s: a.settle_s.unwrap_or(d.settle_s),
        measure_s: a.measure_s.unwrap_or(d.measure_s),
        stall_speed_m_s: run.plan.report.stall_speed_m_s,
    };
    let rows = polar::polar(&run, &opts).map_err(|e| anyhow::anyhow!("polar: {e}"))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!(
            "polar of {} (wind {:.2} m/s, {} seed(s), {} s measured after {} s):\n",
            a.scenario.display(),
            run.wind_m_s,
            opts.seeds.len(),
            opts.measure_s,
            opts.settle_s
        );
        print!("{}", polar::markdown(&rows));
    }
    Ok(())
}

/// A list given on the command line, or the default when none was.
fn or_default<T>(given: Vec<T>, default: Vec<T>) -> Vec<T> {
    if given.is_empty() {
        default
    } else {
        given
    }
}
