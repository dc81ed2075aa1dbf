//! `scenario`, `campaign`, `report` and `calibrate`: experiment campaigns from scenario files.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, Subcommand};
use sailbench_scenarios::shard::{self, Shard};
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
        /// Check it on this rig (a shipped rig's name or a rig file's path) instead of its own.
        #[arg(long)]
        rig: Option<String>,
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
        ScenarioCmd::Check { file, rig } => {
            let c = Campaign::load_on(&file, rig.as_deref())?;
            let s: &Scenario = &c.scenario;
            let faults: Vec<&str> = s.faults.iter().map(|f| f.kind()).collect();
            println!(
                "{}: ok: scenario '{}' on {}, {} runs ({} theta x {} wind x {} duty x {} bound x {} seeds), \
                 {} loops each, time limit {} s, faults: {}; fingerprint {}",
                file.display(),
                s.name,
                s.rig,
                c.runs.len(),
                s.runs.theta_deg.len(),
                s.runs.wind_speed_m_s.as_ref().map_or(1, Vec::len),
                s.runs.motor_duty.as_ref().map_or(1, Vec::len),
                s.runs.motor_bound_deg.as_ref().map_or(1, Vec::len),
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
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct CampaignArgs {
    #[command(subcommand)]
    pub cmd: Option<CampaignCmd>,
    /// The scenario file.
    #[arg(required = true)]
    pub file: Option<PathBuf>,
    /// Output directory (created; a directory of the same campaign is resumed).
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Sail only shard K of N (numbered from 0, like SLURM_ARRAY_TASK_ID and
    /// JOB_COMPLETION_INDEX) into --out; `campaign merge` joins the shards. A failed run
    /// is recorded for the merge and does not fail the shard.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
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
    /// Sail on this rig (a shipped rig's name or a rig file's path) instead of the
    /// scenario's `rig`.
    #[arg(long)]
    pub rig: Option<String>,
    #[command(flatten)]
    pub process: ProcessFlags,
}

/// `sailbench campaign merge|status`.
#[derive(Subcommand, Debug)]
pub enum CampaignCmd {
    /// Merge the shards of a campaign into the directory one machine would have written.
    Merge {
        /// Shard directories, or directories holding them (as <K>/ or shards/<K>/).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where the campaign goes (campaign.json, runs/, results.*, summary.json).
        #[arg(long)]
        out: PathBuf,
        /// Wait up to this long for shards still sailing, s (default: no wait).
        #[arg(long, default_value_t = 0)]
        wait_s: u64,
        /// The scenario the shards sailed, to check them against its plan (default: the
        /// file their campaign.json names).
        #[arg(long)]
        scenario: Option<PathBuf>,
    },
    /// Runs done, failed and missing per shard (also while the shards sail).
    Status {
        /// Shard directories, or directories holding them (as <K>/ or shards/<K>/).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The scenario the shards sailed, to check them against its plan (default: the
        /// file their campaign.json names).
        #[arg(long)]
        scenario: Option<PathBuf>,
    },
}

/// How the processes of a process rig find each other (ignored in one process).
#[derive(Args, Debug, Clone, Default)]
pub struct ProcessFlags {
    /// iceoryx2 file prefix of the runs (two benches on one machine need two).
    #[arg(long)]
    pub iox_prefix: Option<String>,
    /// iceoryx2 root directory.
    #[arg(long, value_name = "DIR")]
    pub iox_root: Option<PathBuf>,
    /// Where the PC listens for the Pi (overrides the rig's zenoh endpoint).
    #[arg(long)]
    pub endpoint: Option<String>,
    /// The certificate directory (overrides the rig's).
    #[arg(long, value_name = "DIR")]
    pub certs: Option<PathBuf>,
    /// Longest wait for a participant or the clock, s.
    #[arg(long, default_value_t = 30.0)]
    pub timeout_s: f64,
}

impl ProcessFlags {
    /// The run assembler's settings: these flags and this program.
    pub fn settings(
        self,
        bus_rig: Option<String>,
    ) -> anyhow::Result<sailbench_runner::ProcessSettings> {
        Ok(sailbench_runner::ProcessSettings {
            exe: Some(std::env::current_exe().context("cannot find the sailbench executable")?),
            iox_prefix: self.iox_prefix,
            iox_root: self.iox_root,
            endpoint: self.endpoint,
            certs: self.certs,
            bus_rig,
            timeout: std::time::Duration::from_secs_f64(self.timeout_s),
            verbose: false,
            runner_bus: sailbench_runner::RunnerBus::default(),
        })
    }
}

/// The machine's cores, for `--jobs`.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `sailbench campaign <file> --out <dir>`, `campaign merge`, `campaign status`.
pub fn campaign_cmd(a: CampaignArgs) -> anyhow::Result<()> {
    match a.cmd {
        Some(CampaignCmd::Merge {
            dirs,
            out,
            wait_s,
            scenario,
        }) => return merge_cmd(&dirs, &out, scenario.as_deref(), wait_s),
        Some(CampaignCmd::Status { dirs, scenario }) => {
            print!("{}", shard::status_with(&dirs, scenario.as_deref())?);
            return Ok(());
        }
        None => {}
    }
    let (Some(file), Some(out)) = (a.file, a.out) else {
        anyhow::bail!("campaign: expected a scenario file and --out <dir>");
    };
    let c = Campaign::load_on(&file, a.rig.as_deref())?;
    let (summary, failed) = run_campaign(
        &c,
        &out,
        RunFlags {
            jobs: a.jobs,
            max_runs: a.max_runs,
            quiet: a.quiet,
            shard: a.shard,
        },
        a.process.clone().settings(None)?,
    )?;
    let reference = a
        .reference
        .as_ref()
        .map(|r| sailbench_scenarios::report::Reference::load(r))
        .transpose()?;
    if a.report {
        let dir = out.join("report");
        let files = sailbench_scenarios::report::write(&out, &dir, reference.as_ref(), 3600.0)
            .with_context(|| format!("report of {}", out.display()))?;
        print!("{}", files.markdown);
        eprintln!("report: {} files in {}", files.written.len(), dir.display());
    } else if let Some(reference) = &reference {
        print!(
            "{}",
            sailbench_scenarios::report::table_markdown(&summary, Some(reference))
        );
    }
    failed.map_or(Ok(()), Err)
}

/// `rig up <rig> --scenario <file> --out <dir>`: the campaign on a rig already loaded
/// (with the command line's overrides).
pub fn campaign_on(
    file: &std::path::Path,
    out: &std::path::Path,
    layout: &sailbench_rigs::Layout,
    process: sailbench_runner::ProcessSettings,
) -> anyhow::Result<()> {
    let c = Campaign::load_for(file, layout.clone())?;
    let flags = RunFlags {
        jobs: Some(1),
        ..RunFlags::default()
    };
    let (_, failed) = run_campaign(&c, out, flags, process)?;
    failed.map_or(Ok(()), Err)
}

/// `campaign merge <dir>... --out <dir>`.
fn merge_cmd(
    dirs: &[PathBuf],
    out: &std::path::Path,
    scenario: Option<&std::path::Path>,
    wait_s: u64,
) -> anyhow::Result<()> {
    let m = shard::merge_when_done(
        dirs,
        out,
        scenario,
        std::time::Duration::from_secs(wait_s),
        std::time::Duration::from_secs(2),
    )?;
    eprintln!(
        "campaign '{}': {} shards merged, {} runs with a record, {} failed; results in {}",
        m.summary.scenario,
        m.shards,
        m.results,
        m.summary.failed.len(),
        out.display()
    );
    for f in &m.summary.failed {
        eprintln!("  failed: {}: {}", f.id, f.reason);
    }
    if m.errors.is_empty() {
        Ok(())
    } else {
        anyhow::bail!("{} runs failed (listed above)", m.errors.len())
    }
}

/// How `run_campaign` sails.
#[derive(Debug, Default)]
struct RunFlags {
    jobs: Option<usize>,
    max_runs: Option<usize>,
    quiet: bool,
    shard: Option<Shard>,
}

fn run_campaign(
    c: &Campaign,
    out: &std::path::Path,
    flags: RunFlags,
    processes: sailbench_runner::ProcessSettings,
) -> anyhow::Result<(sailbench_scenarios::summary::Summary, Option<anyhow::Error>)> {
    let start = std::time::Instant::now();
    let stop = super::rig::stop_on_signals("campaign");
    // On a secured rig the router runs here: its denials are printed as `rig up` prints them.
    let denials = super::acl_watch::watch(&c.layout.rig);
    let o = campaign::run(
        c,
        out,
        campaign::Options {
            jobs: flags.jobs.unwrap_or_else(cores),
            progress: !flags.quiet,
            max_runs: flags.max_runs,
            processes,
            stop: Some(stop.clone()),
            shard: flags.shard,
            wall_clock: Some(super::wall_clock_unix_ns),
        },
    )?;
    drop(denials);
    let wall = start.elapsed().as_secs_f64();
    let share = flags.shard.map_or(String::new(), |s| format!(" shard {s}"));
    eprintln!(
        "campaign '{}'{share} on rig '{}': {} runs sailed now, {} kept from before, {} failed; {:.0} s sim \
         in {:.2} s ({:.0}x real time); results in {}",
        c.scenario.name,
        c.layout.name(),
        o.ran,
        o.skipped,
        o.summary.failed.len(),
        o.sim_s,
        wall,
        if wall > 0.0 { o.sim_s / wall } else { 0.0 },
        out.display()
    );
    for f in &o.summary.failed {
        eprintln!("  failed: {}: {}", f.id, f.reason);
    }
    let failed = if stop.load(std::sync::atomic::Ordering::SeqCst) {
        Some(anyhow::anyhow!(
            "stopped by a signal: the finished runs are kept, `campaign` again resumes"
        ))
    } else if !o.errors.is_empty() && flags.shard.is_some() {
        // The shard's task succeeds: its failed runs are recorded and the merge reports
        // them, as one machine's campaign would.
        eprintln!(
            "{} runs failed; recorded for `campaign merge`, which reports them",
            o.errors.len()
        );
        None
    } else if !o.errors.is_empty() {
        Some(anyhow::anyhow!(
            "{} runs failed (listed above)",
            o.errors.len()
        ))
    } else {
        None
    };
    Ok((o.summary, failed))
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
