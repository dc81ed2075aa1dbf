//! `sailbench polar`: the boat's steady speed, VMG and leeway at each heading off the wind,
//! with a scenario's boat, wind and controllers (the work is in `sailbench_studies::polar`).

use std::path::PathBuf;

use clap::Args;
use sailbench_studies::polar;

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
    let p = polar::run(&polar::Request {
        scenario: a.scenario.clone(),
        thetas_deg: a.theta,
        seeds: a.seeds,
        settle_s: a.settle_s,
        measure_s: a.measure_s,
    })?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&p.rows)?);
    } else {
        print!("{}", p.text(&a.scenario));
    }
    Ok(())
}
