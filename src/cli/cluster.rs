//! `cluster slurm|k8s`: a campaign's shards as a Slurm job array or a Kubernetes Indexed
//! Job, each with the job that merges them.

use std::path::PathBuf;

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
    /// Write the Kubernetes Indexed Job of a campaign's shards and its merge Job.
    K8s(K8sArgs),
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

#[derive(Args, Debug)]
struct K8sArgs {
    /// The scenario file (read here to check it and split its runs).
    file: PathBuf,
    /// The scenario as the containers see it (default: FILE as given; a relative path is
    /// relative to the image's working directory, which holds the repository's scenarios/).
    #[arg(long)]
    scenario_in_image: Option<String>,
    /// The shared directory in the containers, on the volume: shards in <out>/shards/<K>,
    /// the merged campaign in <out>.
    #[arg(long)]
    out: PathBuf,
    /// Indexes, one shard each (1 up to the campaign's runs; a few runs per index).
    #[arg(long)]
    tasks: usize,
    /// The container image (built from the repository's Containerfile).
    #[arg(long)]
    image: String,
    /// The sailbench binary in the image.
    #[arg(long, default_value = "/usr/local/bin/sailbench")]
    sailbench: String,
    /// The PersistentVolumeClaim of the shared volume.
    #[arg(long, default_value = "sailbench-campaigns")]
    claim: String,
    /// Where the volume is mounted in the containers (default: the parent of --out).
    #[arg(long)]
    mount: Option<PathBuf>,
    /// Pods at once (default: every index).
    #[arg(long)]
    parallelism: Option<usize>,
    /// Retries of one index before it counts as failed; the other indexes go on.
    #[arg(long, default_value_t = 2)]
    backoff_limit_per_index: u32,
    /// CPUs of each pod: its shard sails this many runs at once.
    #[arg(long, default_value_t = 1)]
    cpus: u32,
    /// How long the merge Job waits for the shards, s.
    #[arg(long, default_value_t = 86_400)]
    merge_wait_s: u64,
    /// Base name of the two Jobs (default: sailbench-<scenario name>).
    #[arg(long)]
    name: Option<String>,
    /// Write the manifest here (default: standard output, e.g. for `kubectl apply -f -`).
    #[arg(long)]
    manifest: Option<PathBuf>,
}

/// `sailbench cluster ...`.
pub fn cluster(a: ClusterArgs) -> anyhow::Result<()> {
    match a.cmd {
        ClusterCmd::Slurm(a) => slurm(a),
        ClusterCmd::K8s(a) => k8s(a),
    }
}

fn slurm(a: SlurmArgs) -> anyhow::Result<()> {
    let c = Campaign::load(&a.file)?;
    let sailbench = match a.sailbench {
        Some(p) => p,
        None => std::env::current_exe().context("cannot find the sailbench executable")?,
    };
    let o = cluster::SlurmOptions {
        scenario: a.file,
        out: a.out,
        tasks: a.tasks,
        partition: a.partition,
        cpus_per_task: a.cpus_per_task,
        time: a.time,
        sailbench,
    }
    .absolute()?;
    let files = cluster::write_slurm(&o.out, &cluster::slurm_scripts(&c, &o)?)?;
    eprintln!("{}", files.text(&c, o.tasks));
    if a.submit {
        let (array, merge) = cluster::submit_slurm("sbatch", &files)?;
        println!("array job {array}");
        println!("merge job {merge}");
        eprintln!("{}", cluster::watch_hint(&o.out));
    } else {
        eprintln!("{}", files.submit_hint());
    }
    Ok(())
}

fn k8s(a: K8sArgs) -> anyhow::Result<()> {
    let c = Campaign::load(&a.file)?;
    let mount = match a.mount {
        Some(m) => m,
        None => cluster::default_mount(&a.out)?,
    };
    let scenario = match a.scenario_in_image {
        Some(s) => s,
        None => cluster::default_scenario_in_image(&a.file)?,
    };
    let manifest = cluster::k8s_manifest(
        &c,
        &cluster::K8sOptions {
            scenario,
            out: a.out,
            tasks: a.tasks,
            image: a.image,
            sailbench: a.sailbench,
            claim: a.claim,
            mount,
            parallelism: a.parallelism,
            backoff_limit_per_index: a.backoff_limit_per_index,
            cpus: a.cpus,
            merge_wait_s: a.merge_wait_s,
            name: a.name,
        },
    )?;
    match a.manifest {
        Some(p) => {
            std::fs::write(&p, &manifest).with_context(|| format!("{}", p.display()))?;
            eprintln!("{}", cluster::k8s_text(&c, a.tasks, &p));
        }
        None => print!("{manifest}"),
    }
    Ok(())
}
