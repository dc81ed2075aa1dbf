//! `sailbench calibrate`: the electrical model's two powers (and named physics parameters)
//! fitted to a measured table or to a recorded run.

use std::path::PathBuf;

use clap::Args;
use sailbench_studies::calibrate::{self, FreeParam};

/// `sailbench calibrate`.
#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Measured table (energy per loop and per tack per heading angle, the format of the
    /// paper's Table I); needs --scenario.
    #[arg(long, conflicts_with = "series")]
    pub table: Option<PathBuf>,
    /// The campaign whose runs are fitted to the table.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// A recorded run's series CSV (columns motor_left, motor_right, power_w), fitted sample
    /// by sample.
    #[arg(long)]
    pub series: Option<PathBuf>,
    /// Electrical file to start from and rewrite (default: the shipped one).
    #[arg(long, default_value = "services/sensors/params/electrical.toml")]
    pub electrical: PathBuf,
    /// Where the calibrated electrical file goes (default: print it).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also fit a physics parameter: KEY=LO:HI, e.g. boat.hull.yaw_linear_n_m_s=0.01:0.05
    /// (repeatable; needs --table).
    #[arg(long = "fit")]
    pub fit: Vec<FreeParam>,
    /// Directory for the rewritten boat.toml / pool.toml when --fit is given.
    #[arg(long)]
    pub out_physics: Option<PathBuf>,
    /// After a table fit, also sail this campaign (runs the fit never saw: other seeds, other
    /// winds) with the fitted values and print its residuals next to the in-sample ones
    /// (repeatable; needs --table).
    #[arg(long = "check-on")]
    pub check_on: Vec<PathBuf>,
    #[command(flatten)]
    pub jobs: super::campaign::Jobs,
    /// Print the fit as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `sailbench calibrate ...`.
pub fn calibrate_cmd(a: CalibrateArgs) -> anyhow::Result<()> {
    let req = calibrate::Request {
        table: a.table,
        scenario: a.scenario,
        series: a.series,
        electrical: a.electrical,
        out: a.out,
        fit: a.fit,
        out_physics: a.out_physics,
        check_on: a.check_on,
        jobs: a.jobs.get(),
        json: a.json,
    };
    let c = calibrate::calibrate(&req, &|m| eprintln!("calibrate: {m}"))?;
    if let Some(w) = &c.warning {
        eprintln!("calibrate: WARNING: {w}");
    }
    match &req.out {
        Some(out) => {
            print!("{}", c.report);
            eprintln!("calibrate: wrote {}", out.display());
        }
        None => {
            eprint!("{}", c.report);
            print!("{}", c.electrical);
        }
    }
    Ok(())
}
