//! `cluster slurm`: a campaign's shards as a Slurm job array, with the job that merges
//! them.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use clap::{Args, Subcommand};
use sailbench_scenarios::cluster;
use sailbench_scenarios::Campaign;

/// `sailbench cluster`.
#[derive(Args, Debug)]
pub struct ClusterArgs {
    #[command(subcommand)]
    cmd: ClusterCmd,
}

#[derive(Subcommand, Debug)]
enum ClusterCmd {
    /// Write the Slurm job array of a campaign's shards and its merge job (into
    /// <out>/slurm); with --submit, submit both and print their job ids.
    Slurm(SlurmArgs),
}

#[derive(Args, Debug)]
struct SlurmArgs {
    /// The scenario file (on the shared file system: the nodes read it).
    file: PathBuf,
    /// The shared directory: shards in <out>/shards/<K>, the merged campaign in <out>.
    #[arg(long)]
    out: PathBuf,
    /// Array tasks, one shard each (1 up to the campaign's runs; a few runs per task).
    #[arg(long)]
    tasks: usize,
    /// The Slurm partition.
    #[arg(long)]
    partition: Option<String>,
    /// CPUs of each task: its shard sails this many runs at once.
    #[arg(long, default_value_t = 1)]
    cpus_per_task: u32,
    /// Time limit of each task (Slurm's format, e.g. 2:00:00).
    #[arg(long)]
    time: Option<String>,
    /// The sailbench binary the nodes run (default: this one).
    #[arg(long)]
    sailbench: Option<PathBuf>,
    /// Submit the array and the merge (afterok) with sbatch; print their job ids.
    #[arg(long)]
    submit: bool,
}

fn absolute(p: &Path) -> anyhow::Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("{}: cannot make it absolute", p.display()))
}

/// `sailbench cluster ...`.
pub fn cluster(a: ClusterArgs) -> anyhow::Result<()> {
    match a.cmd {
        ClusterCmd::Slurm(a) => slurm(a),
    }
}

fn slurm(a: SlurmArgs) -> anyhow::Result<()> {
    let c = Campaign::load(&a.file)?;
    let sailbench = match a.sailbench {
        Some(p) => absolute(&p)?,
        None => std::env::current_exe().context("cannot find the sailbench executable")?,
    };
    let out = absolute(&a.out)?;
    let scripts = cluster::slurm_scripts(
        &c,
        &cluster::SlurmOptions {
            scenario: absolute(&a.file)?,
            out: out.clone(),
            tasks: a.tasks,
            partition: a.partition,
            cpus_per_task: a.cpus_per_task,
            time: a.time,
            sailbench,
        },
    )?;
    let files = cluster::write_slurm(&out, &scripts)?;
    eprintln!(
        "campaign '{}': {} runs in {} array tasks: {} and {}",
        c.scenario.name,
        c.runs.len(),
        a.tasks,
        files.shards.display(),
        files.merge.display()
    );
    if a.submit {
        let (array, merge) = cluster::submit_slurm("sbatch", &files)?;
        println!("array job {array}");
        println!("merge job {merge}");
        eprintln!(
            "watch: sailbench campaign status {}; the merge writes {}/summary.json",
            out.display(),
            out.display()
        );
    } else {
        eprintln!(
            "submit: jid=$(sbatch --parsable {}) && sbatch --dependency=afterok:$jid {}",
            files.shards.display(),
            files.merge.display()
        );
    }
    Ok(())
}
