//! `scenario`, `campaign`, `report` and `calibrate`: experiment campaigns from scenario files.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, Subcommand};
use sailbench_scenarios::shard::{self, Shard};
use sailbench_scenarios::{campaign, Campaign};
use sailbench_studies::report;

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
            println!("{}", campaign::check_text(&c, &file));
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
    #[command(flatten)]
    pub jobs: Jobs,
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

/// `--jobs`, the runs sailed at once, of every verb that sails a campaign's runs.
#[derive(Args, Debug, Clone, Copy, Default)]
pub struct Jobs {
    /// Runs at once (default: the cores).
    #[arg(long)]
    pub jobs: Option<usize>,
}

impl Jobs {
    /// The runs at once: as given, or the machine's cores.
    pub fn get(self) -> usize {
        self.jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    }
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
            jobs: a.jobs.jobs,
            max_runs: a.max_runs,
            quiet: a.quiet,
            shard: a.shard,
        },
        a.process.clone().settings(None)?,
    )?;
    let reference = load_reference(a.reference.as_deref())?;
    if a.report {
        write_report(&out, &out.join("report"), reference.as_ref(), 3600.0)?;
    } else if let Some(reference) = &reference {
        print!("{}", report::table_markdown(&summary, Some(reference)));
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
    eprint!("{}", m.text(out));
    m.verdict().map_err(anyhow::Error::msg)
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
            jobs: Jobs { jobs: flags.jobs }.get(),
            progress: !flags.quiet,
            max_runs: flags.max_runs,
            processes,
            stop: Some(stop.clone()),
            shard: flags.shard,
            wall_clock: Some(super::wall_clock_unix_ns),
        },
    )?;
    drop(denials);
    eprint!(
        "{}",
        o.text(c, flags.shard, start.elapsed().as_secs_f64(), out)
    );
    let stopped = stop.load(std::sync::atomic::Ordering::SeqCst);
    let failed = match o.verdict(flags.shard.is_some(), stopped) {
        Ok(note) => {
            if let Some(note) = note {
                eprintln!("{note}");
            }
            None
        }
        Err(e) => Some(anyhow::Error::msg(e)),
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
    let reference = load_reference(a.reference.as_deref())?;
    let out = a.out.clone().unwrap_or_else(|| a.dir.join("report"));
    write_report(&a.dir, &out, reference.as_ref(), a.cruise_s)
}

/// The paper's table, when one was given.
fn load_reference(path: Option<&std::path::Path>) -> anyhow::Result<Option<report::Reference>> {
    Ok(path.map(report::Reference::load).transpose()?)
}

/// Writes the report of campaign `dir` into `out` and prints it.
fn write_report(
    dir: &std::path::Path,
    out: &std::path::Path,
    reference: Option<&report::Reference>,
    cruise_s: f64,
) -> anyhow::Result<()> {
    let files = report::write(dir, out, reference, cruise_s)
        .with_context(|| format!("report of {}", dir.display()))?;
    print!("{}", files.markdown);
    eprintln!("report: {} files in {}", files.written.len(), out.display());
    Ok(())
}
