//! `sailbench optimize <scenario>`: the theta (and motor duty) of the lowest energy per loop,
//! from few runs (the search: `sailbench_studies::optimize`).

use std::path::PathBuf;

use clap::Args;
use sailbench_studies::optimize::{self, Request};

use super::campaign::ProcessFlags;

/// `sailbench optimize`.
#[derive(Args, Debug)]
pub struct OptimizeArgs {
    /// The scenario file: theta is searched between its smallest and largest
    /// `runs.theta_deg`, the duty between those of `runs.motor_duty` when it lists several;
    /// its seeds are the repeats.
    pub file: PathBuf,
    /// Output directory (created; a search's directory is resumed: its runs are kept).
    #[arg(long)]
    pub out: PathBuf,
    /// Sail on this rig (a shipped rig's name or a rig file's path) instead of the
    /// scenario's `rig`.
    #[arg(long)]
    pub rig: Option<String>,
    /// Stop after this many runs (per search).
    #[arg(long)]
    pub max_runs: Option<usize>,
    /// Stop once the optimum's theta interval is at most this wide, degrees.
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// With a free duty: stop (on --tolerance) only once the duty interval is at most this
    /// wide too.
    #[arg(long)]
    pub duty_tolerance: Option<f64>,
    /// Theta lattice spacing, degrees.
    #[arg(long, default_value_t = 1.0)]
    pub theta_step: f64,
    /// Duty lattice spacing.
    #[arg(long, default_value_t = 0.05)]
    pub duty_step: f64,
    /// Seeds a new point is first sailed on (the best points get every seed).
    #[arg(long, default_value_t = 2)]
    pub first_seeds: usize,
    /// Repeat the search at these gust strengths: factors on the scenario's gust sigmas
    /// (speed and direction), e.g. 0,1,2,4; each search goes to <out>/gusts-x<factor>.
    #[arg(long, value_delimiter = ',')]
    pub gust_scales: Vec<f64>,
    #[command(flatten)]
    pub jobs: super::campaign::Jobs,
    #[command(flatten)]
    pub process: ProcessFlags,
}

/// `sailbench optimize <file> --out <dir>`.
pub fn optimize_cmd(a: OptimizeArgs) -> anyhow::Result<()> {
    let stop = super::rig::stop_on_signals("optimize");
    // On a secured rig the router runs here: its denials are printed as `rig up` prints them.
    let rig = optimize::rig_of(&a.file, a.rig.as_deref());
    let _denials = rig.as_ref().and_then(super::acl_watch::watch);
    let req = Request {
        file: a.file,
        rig: a.rig,
        out: a.out,
        campaign: sailbench_scenarios::campaign::Options {
            jobs: a.jobs.get(),
            processes: a.process.settings(None)?,
            stop: Some(stop),
            ..Default::default()
        },
        theta_step: a.theta_step,
        duty_step: a.duty_step,
        first_seeds: a.first_seeds,
        max_runs: a.max_runs,
        tolerance_deg: a.tolerance,
        duty_tolerance: a.duty_tolerance,
    };
    let start = std::time::Instant::now();
    let reports = optimize::optimize(&req, &a.gust_scales, &mut |line: &str| {
        eprintln!("optimize: {line}")
    })?;
    let wall = start.elapsed().as_secs_f64();
    for r in &reports {
        print!("{}", optimize::markdown(r));
        println!();
        eprint!("{}", r.closing_text());
    }
    if reports.len() > 1 {
        print!("{}", optimize::robustness_markdown(&reports));
    }
    eprintln!("optimize: {wall:.2} s wall time");
    Ok(())
}
