//! `sailbench sensitivity`: how the energies and the cheapest angle of a campaign move with
//! the course bars and the wind (the work is in `sailbench_studies::sensitivity`).

use std::path::PathBuf;

use clap::Args;
use sailbench_studies::sensitivity;

/// `sailbench sensitivity`.
#[derive(Args, Debug)]
pub struct SensitivityArgs {
    /// The campaign to vary.
    #[arg(default_value = "scenarios/paper-theta-sweep.toml")]
    pub scenario: PathBuf,
    /// Move each bar by minus and plus this, m.
    #[arg(long, default_value_t = 0.2)]
    pub delta: f64,
    /// Wind speeds to sail the campaign at, m/s (default: the paper's fan band).
    #[arg(long, value_delimiter = ',', default_values_t = [1.2, 1.4])]
    pub winds: Vec<f64>,
    /// Only the runs of these seeds (default: all of the campaign's).
    #[arg(long, value_delimiter = ',')]
    pub seeds: Vec<u64>,
    /// The table whose cheapest angle the order claims are checked against.
    #[arg(long, default_value = "scenarios/reference/paper-table1.toml")]
    pub reference: PathBuf,
    #[command(flatten)]
    pub jobs: super::campaign::Jobs,
}

/// `sailbench sensitivity ...`.
pub fn sensitivity_cmd(a: SensitivityArgs) -> anyhow::Result<()> {
    let req = sensitivity::Request {
        scenario: a.scenario,
        delta: a.delta,
        winds: a.winds,
        seeds: a.seeds,
        reference: a.reference,
        jobs: a.jobs.get(),
    };
    let out = sensitivity::run(&req, &|m| eprintln!("sensitivity: {m}"))?;
    print!("{}", sensitivity::markdown(&out));
    Ok(())
}
