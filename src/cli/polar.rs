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
    /// Seeds of the gusts and the compass noise, one leg per seed and heading.
    #[arg(long, value_delimiter = ',', default_values_t = [1, 2, 3, 4])]
    pub seeds: Vec<u64>,
    /// Seconds sailed before measuring.
    #[arg(long, default_value_t = 30.0)]
    pub settle_s: f64,
    /// Seconds measured.
    #[arg(long, default_value_t = 60.0)]
    pub measure_s: f64,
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
    let defaults = polar::PolarOptions::default();
    let opts = polar::PolarOptions {
        thetas_deg: if a.theta.is_empty() {
            defaults.thetas_deg
        } else {
            a.theta
        },
        seeds: a.seeds,
        settle_s: a.settle_s,
        measure_s: a.measure_s,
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
