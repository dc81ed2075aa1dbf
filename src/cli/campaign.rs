//! `scenario`, `campaign`, `report` and `calibrate`: experiment campaigns from scenario files.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, Subcommand};
use sailbench_scenarios::{campaign, Campaign, Scenario};

/// `sailbench scenario`.
#[derive(Args, Debug)]
pub struct ScenarioArgs {
    #[command(subcommand)]
    cmd: ScenarioCmd,
}

#[derive(Subcommand, Debug)]
enum ScenarioCmd {
    /// Validate a scenario file and every file it names; list its runs.
    Check {
        /// The scenario file.
        file: PathBuf,
    },
    /// Print the JSON schema of scenario files (for editors).
    Schema,
}

/// `sailbench scenario ...`.
pub fn scenario(a: ScenarioArgs) -> anyhow::Result<()> {
    match a.cmd {
        ScenarioCmd::Schema => {
            println!("{}", sailbench_scenarios::schema());
            Ok(())
        }
        ScenarioCmd::Check { file } => {
            let c = Campaign::load(&file)?;
            let s: &Scenario = &c.scenario;
            let faults: Vec<&str> = s.faults.iter().map(|f| f.kind()).collect();
            println!(
                "{}: ok: scenario '{}' on {}, {} runs ({} theta x {} wind x {} seeds), {} loops each, \
                 time limit {} s, faults: {}; fingerprint {}",
                file.display(),
                s.name,
                s.rig,
                c.runs.len(),
                s.runs.theta_deg.len(),
                s.runs.wind_speed_m_s.as_ref().map_or(1, Vec::len),
                s.seeds().len(),
                s.runs.loops,
                s.stop.time_limit_s,
                if faults.is_empty() { "none".to_string() } else { faults.join(", ") },
                c.fingerprint
            );
            Ok(())
        }
    }
}

/// `sailbench campaign`.
#[derive(Args, Debug)]
pub struct CampaignArgs {
    /// The scenario file.
    pub file: PathBuf,
    /// Output directory (created; a directory of the same campaign is resumed).
    #[arg(long)]
    pub out: PathBuf,
    /// Runs at once (default: the cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Sail at most this many new runs, then stop (the rest stay for a resume).
    #[arg(long)]
    pub max_runs: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Print the Table I report when done (with the paper's values from this table).
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Also write the report (Table I, figures, fits) into <out>/report and print it.
    #[arg(long)]
    pub report: bool,
}

/// The machine's cores, for `--jobs`.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `sailbench campaign <file> --out <dir>`.
pub fn campaign_cmd(a: CampaignArgs) -> anyhow::Result<()> {
    let c = Campaign::load(&a.file)?;
    let start = std::time::Instant::now();
    let o = campaign::run(
        &c,
        &a.out,
        campaign::Options {
            jobs: a.jobs.unwrap_or_else(cores),
            progress: !a.quiet,
            max_runs: a.max_runs,
        },
    )?;
    let wall = start.elapsed().as_secs_f64();
    eprintln!(
        "campaign '{}': {} runs sailed now, {} kept from before, {} failed; {:.0} s sim in {:.2} s \
         ({:.0}x real time); results in {}",
        c.scenario.name,
        o.ran,
        o.skipped,
        o.summary.failed.len(),
        o.sim_s,
        wall,
        if wall > 0.0 { o.sim_s / wall } else { 0.0 },
        a.out.display()
    );
    for f in &o.summary.failed {
        eprintln!("  failed: {}: {}", f.id, f.reason);
    }
    if let Some(r) = &a.reference {
        let reference = sailbench_scenarios::report::Reference::load(r)?;
        print!(
            "{}",
            sailbench_scenarios::report::table_markdown(&o.summary, Some(&reference))
        );
    }
    if !o.errors.is_empty() {
        anyhow::bail!("{} runs failed (listed above)", o.errors.len());
    }
    Ok(())
}

/// `sailbench report`.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// A campaign directory.
    pub dir: PathBuf,
    /// The paper's table, printed next to the results.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Where the tables and figures go (default: <dir>/report).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Cruise length for the energy prediction, s.
    #[arg(long, default_value_t = 3600.0)]
    pub cruise_s: f64,
}

/// `sailbench report <dir>`.
pub fn report_cmd(a: ReportArgs) -> anyhow::Result<()> {
    let reference = a
        .reference
        .as_ref()
        .map(|r| sailbench_scenarios::report::Reference::load(r))
        .transpose()?;
    let out = a.out.clone().unwrap_or_else(|| a.dir.join("report"));
    let files = sailbench_scenarios::report::write(&a.dir, &out, reference.as_ref(), a.cruise_s)
        .with_context(|| format!("report of {}", a.dir.display()))?;
    print!("{}", files.markdown);
    eprintln!("report: {} files in {}", files.written.len(), out.display());
    Ok(())
}
