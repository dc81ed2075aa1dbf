//! `sailbench bench campaign`: real-time factors of the paper campaign with every service in
//! one process (all cores), and of one run with every service its own process over iceoryx2
//! in lockstep; the baseline of the same run is the bare physics and sensors for the same
//! sim time, measured here too.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context as _};
use clap::Args;
use sailbench_scenarios::{campaign, Campaign};
use serde_json::json;

/// `sailbench bench campaign`.
#[derive(Args, Debug)]
pub struct CampaignBench {
    /// The campaign timed in one process.
    #[arg(long, default_value = "scenarios/paper-theta-sweep.toml")]
    pub scenario: PathBuf,
    /// Runs at once (default: the cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Keep the time series (as `sailbench campaign` does by default).
    #[arg(long)]
    pub series: bool,
    /// Record every run to MCAP (as `sailbench campaign` does by default).
    #[arg(long)]
    pub record: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// `sailbench bench campaign`.
pub fn campaign_bench(a: &CampaignBench) -> anyhow::Result<()> {
    let mut c = Campaign::load(&a.scenario)?;
    if !a.series {
        c.runs.edit(|r| r.plan.report.series_every_steps = None);
    }
    c.scenario.outputs.record = a.record;
    let jobs = a.jobs.unwrap_or_else(super::campaign::cores);
    let dir = tempfile::tempdir()?;
    let start = Instant::now();
    let o = campaign::run(
        &c,
        dir.path(),
        campaign::Options {
            jobs,
            progress: false,
            ..campaign::Options::default()
        },
    )?;
    let wall = start.elapsed().as_secs_f64();
    if !o.errors.is_empty() {
        bail!("{} runs failed: {}", o.errors.len(), o.errors[0].reason);
    }
    let rtf = o.sim_s / wall;

    // One run (theta 40 or the first, seed 1) over iceoryx2: each service its own process.
    let theta = if c.scenario.runs.theta_deg.contains(&40.0) {
        40.0
    } else {
        c.scenario.runs.theta_deg[0]
    };
    let spec = c
        .runs
        .iter()
        .find(|r| r.theta_deg == theta)
        .context("no run")?;
    let spec = &spec;
    let t1 = Instant::now();
    let single = campaign::sail_one(spec).map_err(|e| anyhow::anyhow!(e))?.0;
    let single_wall = t1.elapsed().as_secs_f64();
    let root = tempfile::tempdir()?;
    let prefix = format!("bc{}_", std::process::id());
    let exe = std::env::current_exe()?;
    let t2 = Instant::now();
    let out = std::process::Command::new(exe)
        .args([
            "sail",
            "--backend",
            "iceoryx2",
            "--rig",
            "bench-campaign",
            "--iox-prefix",
            &prefix,
        ])
        .arg("--iox-root")
        .arg(root.path())
        .args([
            "--theta",
            &theta.to_string(),
            "--seeds",
            &spec.seed.to_string(),
            "--json",
        ])
        .args(["--loops", &c.scenario.runs.loops.to_string()])
        .output()?;
    let iox_wall = t2.elapsed().as_secs_f64();
    if !out.status.success() {
        bail!(
            "the iceoryx2 run failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let rec: serde_json::Value =
        serde_json::from_slice(&out.stdout).context("the iceoryx2 run's record")?;
    let iox_sim = rec["sim_s"].as_f64().unwrap_or(0.0);
    let iox_rtf = iox_sim / iox_wall;
    // Both sail the same run; a differing record means the two set-ups differ.
    let same = (rec["total_energy_j"].as_f64() == Some(single.record.total_energy_j))
        && iox_sim == single.record.sim_s;

    if a.json {
        println!(
            "{}",
            json!({
                "in_process": {"runs": o.ran, "jobs": jobs, "sim_s": o.sim_s, "wall_s": wall, "real_time_factor": rtf.round()},
                "iceoryx2_lockstep": {"processes": 11, "sim_s": iox_sim, "wall_s": iox_wall, "real_time_factor": iox_rtf.round(),
                                      "same_run_in_process_wall_s": single_wall, "same_record": same,
                                      "slowdown_vs_in_process": iox_wall / single_wall},
            })
        );
        return Ok(());
    }
    println!(
        "in one process: {} runs, {:.0} s sim in {:.2} s on {jobs} threads: {:.0}x real time",
        o.ran, o.sim_s, wall, rtf
    );
    println!(
        "over iceoryx2 in lockstep (11 processes): {:.0} s sim in {:.2} s: {:.0}x real time; \
         the same run in one process (baseline, same run) {:.3} s: {:.1}x slower; same record: {}",
        iox_sim,
        iox_wall,
        iox_rtf,
        single_wall,
        iox_wall / single_wall,
        if same { "yes" } else { "NO" }
    );
    Ok(())
}
