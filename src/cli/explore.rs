//! `sailbench explore`: draws named values inside their plausible ranges and sails a
//! scenario's sweep for each draw, resumably; `explore summarize` tabulates a result
//! directory (the work is in `sailbench_studies::explore`).

use std::path::PathBuf;

use clap::{Args, Subcommand};
use sailbench_studies::explore;

/// `sailbench explore`.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct ExploreArgs {
    #[command(subcommand)]
    pub cmd: Option<ExploreCmd>,
    /// The scenario whose sweep (every theta and repetition) each draw sails.
    #[arg(required = true)]
    pub scenario: Option<PathBuf>,
    /// The ranges file: the values drawn, each with lo, hi and scale.
    #[arg(long, required = true)]
    pub ranges: Option<PathBuf>,
    /// The frozen plausible range of every value a ranges file may draw.
    #[arg(long, default_value = "scenarios/ranges/plausible.toml")]
    pub plausible: PathBuf,
    /// Draws (draw i is the same whatever the count: a larger count extends a search).
    #[arg(long, required = true)]
    pub draws: Option<usize>,
    /// Seed of the draws.
    #[arg(long, required = true)]
    pub seed: Option<u64>,
    /// Result directory (created; a directory of the same search is resumed).
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub jobs: super::campaign::Jobs,
}

/// `sailbench explore summarize`.
#[derive(Subcommand, Debug)]
pub enum ExploreCmd {
    /// P(argmin = theta), the spread of the first two angles' energy difference, and the
    /// share of draws with the reference's tack counts, unfinished runs and wall contacts.
    Summarize {
        /// The result directory.
        dir: PathBuf,
        /// The table whose tacks per loop are compared with (never an input to the search).
        #[arg(long, default_value = "scenarios/reference/paper-table1.toml")]
        reference: PathBuf,
    },
}

/// `sailbench explore ...`.
pub fn explore_cmd(a: ExploreArgs) -> anyhow::Result<()> {
    if let Some(ExploreCmd::Summarize { dir, reference }) = a.cmd {
        let table = sailbench_studies::report::Reference::load(&reference)?;
        let t = explore::tally(&dir, &table)?;
        print!(
            "{}",
            explore::markdown(&t, &reference.display().to_string())
        );
        return Ok(());
    }
    let (Some(scenario), Some(ranges), Some(draws), Some(seed), Some(out)) =
        (a.scenario, a.ranges, a.draws, a.seed, a.out)
    else {
        anyhow::bail!("explore: SCENARIO, --ranges, --draws, --seed and --out are required");
    };
    let o = explore::run(&explore::Request {
        scenario,
        ranges,
        plausible: a.plausible,
        draws,
        seed,
        out: out.clone(),
        jobs: a.jobs.get(),
        progress: true,
    })?;
    println!(
        "explore: {} draws in {} ({} kept, {} sailed now)",
        o.total,
        out.display(),
        o.kept,
        o.sailed
    );
    Ok(())
}
