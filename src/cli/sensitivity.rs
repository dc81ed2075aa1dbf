//! `sailbench sensitivity`: how the energies and the cheapest angle of a campaign move with
//! the course bars and the wind (the work is in `sailbench_scenarios::sensitivity`).

use std::path::PathBuf;

use clap::Args;
use sailbench_scenarios::fidelity::table_best;
use sailbench_scenarios::report::Reference;
use sailbench_scenarios::{sensitivity, Campaign};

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
    /// Runs at once.
    #[arg(long)]
    pub jobs: Option<usize>,
}

/// `sailbench sensitivity ...`.
pub fn sensitivity_cmd(a: SensitivityArgs) -> anyhow::Result<()> {
    if !(a.delta.is_finite() && a.delta > 0.0 && a.delta <= 2.0) {
        anyhow::bail!("--delta {}: expected a distance in (0, 2] m", a.delta);
    }
    if let Some(w) = a
        .winds
        .iter()
        .find(|w| !(w.is_finite() && **w > 0.0 && **w <= 10.0))
    {
        anyhow::bail!("--winds: {w} is not a wind speed in (0, 10] m/s");
    }
    let campaign = Campaign::load(&a.scenario)?;
    let reference = Reference::load(&a.reference)?;
    let best = table_best(&reference)
        .ok_or_else(|| anyhow::anyhow!("{}: no energies", a.reference.display()))?;
    let jobs = a.jobs.unwrap_or_else(super::campaign::cores);
    let changes = sensitivity::changes(a.delta, &a.winds);
    let out = sensitivity::sweep(&campaign, &changes, &a.seeds, best, jobs, &|m| {
        eprintln!("sensitivity: {m}")
    })
    .map_err(anyhow::Error::msg)?;
    print!("{}", sensitivity::markdown(&out));
    Ok(())
}
