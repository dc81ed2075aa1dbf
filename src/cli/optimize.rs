//! `sailbench optimize <scenario>`: the theta (and motor duty) of the lowest energy per loop,
//! from few runs (the search: `sailbench_scenarios::optimize`).

use std::path::PathBuf;

use clap::Args;
use sailbench_scenarios::optimize::{self, Request};

use super::campaign::{cores, ProcessFlags};
use sailbench_params::ParamsFile;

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
    /// Runs at once (default: the cores; process rigs sail one at a time).
    #[arg(long)]
    pub jobs: Option<usize>,
    #[command(flatten)]
    pub process: ProcessFlags,
}

/// `sailbench optimize <file> --out <dir>`.
pub fn optimize_cmd(a: OptimizeArgs) -> anyhow::Result<()> {
    let stop = super::rig::stop_on_signals("optimize");
    // On a secured rig the router runs here: its denials are printed as `rig up` prints them.
    // (The rig is resolved here as the search resolves it; a rig it cannot resolve is the
    // search's error to report.)
    let rig = match &a.rig {
        Some(r) => sailbench_rigs::rig::Rig::resolve(r).ok(),
        None => sailbench_scenarios::Scenario::load(&a.file)
            .ok()
            .and_then(|s| sailbench_rigs::rig::Rig::resolve(&s.rig).ok()),
    };
    let _denials = rig.as_ref().and_then(super::acl_watch::watch);
    let req = Request {
        file: a.file,
        rig: a.rig,
        out: a.out,
        campaign: sailbench_scenarios::campaign::Options {
            jobs: a.jobs.unwrap_or_else(cores),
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
        print!("{}", sailbench_scenarios::optimize::markdown(r));
        println!();
        eprintln!(
            "optimize: {} runs ({} sailed now, {:.0} s sim), stopped: {}; plot and results in {}",
            r.outcome.runs,
            r.sailed,
            r.sim_s,
            r.outcome.stop,
            r.dir.display()
        );
        for (id, why) in &r.failed {
            eprintln!("  failed: {id}: {why}");
        }
    }
    if reports.len() > 1 {
        print!("{}", optimize::robustness_markdown(&reports));
    }
    eprintln!("optimize: {wall:.2} s wall time");
    Ok(())
}
