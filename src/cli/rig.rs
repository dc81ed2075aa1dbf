//! `rig up` and `rig check`: arguments and printing; what they do is the run assembler's
//! (`sailbench_runner::sail_run`, `serve_side`).
//!
//! The PC side runs the clock in the `rig up` process; on zenoh rigs that process is also
//! the router every service connects to (the enforcement point of the access rules). The Pi
//! side only starts its processes. With `--scenario`, the PC side sails every run of the
//! scenario on the rig into `--out`, exactly as `sailbench campaign --rig` does.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use clap::{Args, Subcommand};
use sailbench_rigs::rig::{Rig, Side};
use sailbench_rigs::{Layout, RunPlan};
use sailbench_runner::RunEnv;

/// `sailbench rig`.
#[derive(Args, Debug)]
pub struct RigCmdArgs {
    #[command(subcommand)]
    pub cmd: RigCmd,
}

/// The rig subcommands.
#[derive(Subcommand, Debug)]
pub enum RigCmd {
    /// Start, supervise and stop the processes of one side of a rig.
    Up(Box<UpArgs>),
    /// Check a rig file (and the files it names).
    Check(CheckArgs),
}

/// `sailbench rig check`.
#[derive(Args, Debug)]
pub struct CheckArgs {
    /// A shipped rig's name or the path of a rig file.
    pub rig: String,
    /// Certificate directory to check instead of the rig's.
    #[arg(long, value_name = "DIR")]
    pub certs: Option<PathBuf>,
}

/// `sailbench rig up`.
#[derive(Args, Debug)]
pub struct UpArgs {
    /// A shipped rig's name or the path of a rig file.
    pub rig: String,
    /// Which machine this is.
    #[arg(long, default_value = "pc", value_parser = ["pc", "pi"])]
    pub side: String,
    /// Scenario file: the PC side sails every run of it on this rig into --out (the same as
    /// `sailbench campaign <file> --rig <rig> --out <dir>`).
    #[arg(long, value_name = "FILE", requires = "out")]
    pub scenario: Option<PathBuf>,
    /// The campaign directory of --scenario.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub process: super::campaign::ProcessFlags,
    /// Override the `<rig>` of the bus keys.
    #[arg(long)]
    pub bus_rig: Option<String>,
    #[command(flatten)]
    pub bench: super::sail::RigArgs,
    /// Seed of the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Sim time limit of a run, s.
    #[arg(long, default_value_t = 900.0)]
    pub time_limit_s: f64,
    /// Length of a real-time run, s (the PC side stops then).
    #[arg(long, default_value_t = 3600.0)]
    pub duration_s: f64,
    /// Write the run record (JSON) here; `--json` prints it.
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Print the run record as one JSON line.
    #[arg(long)]
    pub json: bool,
}

/// `sailbench rig`.
pub fn rig(a: RigCmdArgs) -> anyhow::Result<()> {
    match a.cmd {
        RigCmd::Check(c) => check(c),
        RigCmd::Up(u) => up(*u),
    }
}

fn check(a: CheckArgs) -> anyhow::Result<()> {
    let rig = Rig::resolve(&a.rig)?;
    rig.check_files(a.certs.as_deref(), None)?;
    let layout = Layout::of(rig);
    for side in [Side::Pc, Side::Pi] {
        if let Some(line) = layout.side_summary(side) {
            println!("{line}");
        }
    }
    println!("{}", layout.summary());
    Ok(())
}

/// Set by Ctrl-C or SIGTERM; a second one exits at once (rc 130).
pub fn stop_on_signals(who: &'static str) -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    std::thread::spawn(move || {
        let rt = match tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
        {
            Ok(rt) => rt,
            Err(e) => {
                eprintln!("{who}: cannot watch signals: {e}");
                return;
            }
        };
        rt.block_on(async move {
            use tokio::signal::unix::{signal, SignalKind};
            let (Ok(mut term), Ok(mut int)) = (
                signal(SignalKind::terminate()),
                signal(SignalKind::interrupt()),
            ) else {
                return;
            };
            tokio::select! {
                _ = int.recv() => {}
                _ = term.recv() => {}
            }
            eprintln!("{who}: stopping (signal; a second one ends it at once)");
            flag.store(true, Ordering::SeqCst);
            // The handlers stay installed, so without this a second signal would do
            // nothing; whatever does not stop when asked is ended by it.
            tokio::select! {
                _ = int.recv() => {}
                _ = term.recv() => {}
            }
            eprintln!("{who}: second signal: exiting now");
            std::process::exit(130);
        });
    });
    stop
}

fn up(a: UpArgs) -> anyhow::Result<()> {
    let side: Side = a.side.parse().map_err(anyhow::Error::msg)?;
    let rig = Rig::with_overrides(
        &a.rig,
        a.process.endpoint.as_deref(),
        a.bus_rig.as_deref(),
        a.process.certs.as_deref(),
        side,
    )?;
    if let Some(acl) = rig.spec.zenoh.as_ref().and_then(|z| z.acl.as_ref()) {
        super::acl_watch::set_known(&acl.common_names());
    }
    let layout = Layout::of(rig);
    layout.check_side(side)?;
    if let (Some(scenario), Some(out), Side::Pc) = (&a.scenario, &a.out, side) {
        return super::campaign::campaign_on(
            scenario,
            out,
            &layout,
            a.process.clone().settings(a.bus_rig.clone())?,
        );
    }
    let stop = stop_on_signals("rig");
    let realtime = layout.clock() == sailbench_rigs::rig::ClockKind::Realtime;
    let mut last_print = std::time::Instant::now();
    let processes = sailbench_runner::ProcessSettings {
        verbose: true,
        ..a.process.clone().settings(a.bus_rig.clone())?
    };
    let mut env = RunEnv {
        processes,
        duration: Some(Duration::from_secs_f64(a.duration_s)),
        stop: Some(stop),
        on_poll: Some(Box::new(move |p: sailbench_runner::Progress| {
            let now_ns = p.now_ns;
            super::acl_watch::report_new();
            if realtime && last_print.elapsed() > Duration::from_secs(1) {
                last_print = std::time::Instant::now();
                println!(
                    "rig: t = {:.1} s, deadline misses {}",
                    now_ns as f64 * 1e-9,
                    sailbench_bus::link::DEADLINE_MISSES.load(Ordering::Relaxed)
                );
            }
        })),
        ..RunEnv::default()
    };
    if !layout.in_process() {
        println!(
            "rig: '{}' side {} on {} ({:?} clock): {} local processes",
            layout.name(),
            side.name(),
            layout.transport().name(),
            layout.clock(),
            layout.processes_of(side).count()
        );
    }
    let result = if side == Side::Pc {
        // The PC decides the run; the Pi builds its processes from the run the PC offers.
        let setup = a.bench.setup_at(a.bench.node_theta, a.seed)?;
        let plan = RunPlan::new(a.bench.loops, a.time_limit_s);
        sailbench_runner::drive_pc_side(&layout, &setup, &plan, &mut env)
    } else {
        sailbench_runner::serve_side(&layout, side, &mut env).map(|()| None)
    };
    super::acl_watch::report_new();
    super::acl_watch::summary();
    if let Some(out) = result? {
        let json = serde_json::to_string(&out.record)?;
        if let Some(p) = &a.record {
            std::fs::write(p, &json).with_context(|| format!("cannot write {}", p.display()))?;
        }
        if a.json {
            println!("{json}");
        } else {
            println!("rig: run record: {json}");
        }
    }
    Ok(())
}
