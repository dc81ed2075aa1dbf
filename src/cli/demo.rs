//! `demo`, `node`, `clock`: the scripted exchange in one process or as separate processes.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use clap::Args;
use sailbench_bus::lockstep::{run_group, Clock, RunSpec};
use sailbench_bus::{Bus, Node, Service};
use sailbench_demo::DemoOptions;

use super::bus_args::BusArgs;
use sailbench_runner::node::{DeviceOptions, NodeOptions, RealDevices};

/// `sailbench demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// Steps to run.
    #[arg(long, default_value_t = 3000)]
    pub steps: u64,
    /// Step length, ms.
    #[arg(long, default_value_t = 20)]
    pub dt_ms: u64,
    /// Seed of the plant's noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where to write the recorder's transcript.
    #[arg(long, value_name = "FILE")]
    pub transcript: Option<PathBuf>,
    /// zenoh backend: TCP port on 127.0.0.1 of the router the clock process runs.
    #[arg(long, default_value_t = 7447)]
    pub zenoh_port: u16,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `sailbench node`.
#[derive(Args, Debug)]
pub struct NodeArgs {
    /// Services to run in this process, comma separated: of the bench (physics, actuators,
    /// compass, star, power-module, course, rudder, sail, motor, power, devices, report,
    /// recorder, or `live`) or, with `--kind demo`, of the demo exchange (plant, helm,
    /// servo, power, monitor, recorder).
    pub service: String,
    /// The run to build the services for (written by the runner of a process rig); without
    /// it, the run comes from --node-theta, --loops, --seed and the parameter files.
    #[arg(long, value_name = "FILE")]
    pub run_file: Option<PathBuf>,
    /// Where the report writes the run record and its series.
    #[arg(long, value_name = "DIR")]
    pub report_dir: Option<PathBuf>,
    /// Which set the service belongs to.
    #[arg(long, default_value = "rig", value_parser = ["rig", "demo"])]
    pub kind: String,
    #[command(flatten)]
    pub bus: BusArgs,
    #[command(flatten)]
    pub rig: super::sail::RigArgs,
    /// Seed of the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where the demo recorder writes its transcript.
    #[arg(long, value_name = "FILE")]
    pub transcript: Option<PathBuf>,
    /// Longest wait for the clock, s.
    #[arg(long, default_value_t = 20.0)]
    pub timeout_s: f64,
    /// Topics to keep in this process, comma separated (the runner of a process rig
    /// names those no other process of its layout publishes, or on zenoh touches): the
    /// services here exchange them through in-process queues, and they go on the bus only
    /// while another process listens.
    #[arg(long, value_name = "TOPICS", value_delimiter = ',')]
    pub keep_local: Vec<String>,
    /// Where the `recorder` service writes the run (MCAP).
    #[arg(long, value_name = "FILE.mcap")]
    pub mcap: Option<PathBuf>,
    /// With --mcap: the run's wall-clock start for the recording's metadata, ns since the
    /// Unix epoch (given by the runner that started the run; default: when this process
    /// started).
    #[arg(long, value_name = "NS", requires = "mcap")]
    pub wall_clock_start_unix_ns: Option<u64>,
    /// Address of the `live` service's Foxglove WebSocket server.
    #[arg(long, value_name = "ADDR", default_value = super::live::LIVE_ADDR)]
    pub live: String,
    /// `live` service: how many times faster than real time the run goes.
    #[arg(long, default_value_t = 1.0)]
    pub live_speed: f64,
    /// `devices`: the failsafe's command timeout, ms.
    #[arg(long, default_value_t = 200)]
    pub failsafe_timeout_ms: u64,
    /// `devices`: engage the failsafe when this process (the PC's clock) leaves the bus.
    #[arg(long)]
    pub link_peer: Option<String>,
    /// `devices`: the real drivers (build with `--features pi`) or their emulated twins.
    #[arg(long, default_value = "emulated", value_parser = ["emulated", "real"])]
    pub hal: String,
    /// `devices --hal real`: the I2C bus.
    #[arg(long, default_value = "/dev/i2c-1")]
    pub i2c: PathBuf,
    /// `devices --hal real`: the pin table.
    #[arg(long, default_value = "services/hal/rigs/hybrid-sailboat-ii.toml")]
    pub pin_table: PathBuf,
}

/// `sailbench clock`.
#[derive(Args, Debug)]
pub struct ClockArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// Participants to wait for.
    #[arg(long)]
    pub participants: usize,
    /// Steps to run.
    #[arg(long, default_value_t = 3000)]
    pub steps: u64,
    /// Step length, ms (in real-time mode: the period).
    #[arg(long, default_value_t = 20)]
    pub dt_ms: u64,
    /// Real-time mode: tick at the wall-clock rate, count deadline misses.
    #[arg(long)]
    pub realtime: bool,
    /// Longest wait for a participant, s.
    #[arg(long, default_value_t = 20.0)]
    pub timeout_s: f64,
}

/// `sailbench demo`.
pub fn demo(a: DemoArgs) -> anyhow::Result<()> {
    let cfg = a.bus.config()?;
    let dt_ns = a.dt_ms * 1_000_000;
    let dir = tempfile::tempdir()?;
    let transcript = a
        .transcript
        .clone()
        .unwrap_or_else(|| dir.path().join("transcript.bin"));
    let exe = std::env::current_exe().context("cannot find the sailbench executable")?;
    let report = sailbench_runner::demo::run(&sailbench_runner::demo::DemoRun {
        cfg: &cfg,
        steps: a.steps,
        dt_ns,
        seed: a.seed,
        transcript: &transcript,
        zenoh_port: a.zenoh_port,
        exe: &exe,
    })?;
    if a.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "demo: {} services on {}, {} steps of {} ms ({:.0} s sim) in {:.3} s wall",
            report.services,
            report.backend,
            report.steps,
            a.dt_ms,
            (a.steps * a.dt_ms) as f64 / 1000.0,
            report.wall_s
        );
        println!(
            "transcript: {} bytes, digest {}",
            report.transcript_bytes, report.transcript_digest
        );
        if let (Some(p50), Some(p99)) = (report.step_us_p50, report.step_us_p99) {
            println!("lockstep step: p50 {p50:.1} us, p99 {p99:.1} us");
        }
    }
    Ok(())
}

/// The topics named in `--keep-local`, as bits by index.
fn topic_mask(names: &[String]) -> anyhow::Result<u32> {
    sailbench_bus_schema::topic_mask(names.iter().map(|n| n.trim()).filter(|n| !n.is_empty()))
        .map_err(|n| {
            anyhow::anyhow!(
                "--keep-local {n:?}: not a topic of the schema (expected one of {})",
                sailbench_bus_schema::topic_names()
            )
        })
}

/// `sailbench node`: the services of one process of a rig, as lockstep participants.
pub fn node(a: NodeArgs) -> anyhow::Result<()> {
    let cfg = a.bus.config()?;
    let names: Vec<&str> = a.service.split(',').map(str::trim).collect();
    let process = names.join("+");
    let bus = Bus::open_keeping_local(&cfg, &process, topic_mask(&a.keep_local)?)?;
    let timeout = Duration::from_secs_f64(a.timeout_s);
    if a.kind == "demo" {
        let opts = DemoOptions {
            seed: a.seed,
            transcript: a.transcript.clone(),
        };
        let mut members: Vec<(Node, Box<dyn Service>)> = Vec::new();
        for name in &names {
            let node = Node::new(&bus, name)?;
            let svc = sailbench_demo::build(name, &node, &opts)?;
            members.push((node, svc));
        }
        run_group(&mut members, timeout)?;
        return Ok(());
    }
    let (setup, plan) = match &a.run_file {
        Some(f) => sailbench_runner::RunFile::read(f)?,
        None => (
            a.rig.setup(a.seed)?,
            sailbench_rigs::RunPlan::new(a.rig.loops, 900.0),
        ),
    };
    let build = sailbench_rigs::registry::BuildOptions {
        failsafe_timeout_ns: Some(a.failsafe_timeout_ms.saturating_mul(1_000_000)),
        report_dir: a.report_dir.clone(),
        mcap: a.mcap.clone(),
        wall_clock_start_unix_ns: a.mcap.as_ref().map(|_| {
            a.wall_clock_start_unix_ns
                .unwrap_or_else(super::wall_clock_unix_ns)
        }),
    };
    let devices = DeviceOptions {
        failsafe_timeout_ns: a.failsafe_timeout_ms.saturating_mul(1_000_000),
        link_peer: a.link_peer.clone(),
        real: (a.hal == "real").then(|| RealDevices {
            i2c: a.i2c.clone(),
            pin_table: a.pin_table.clone(),
        }),
    };
    let mut kinds: Vec<sailbench_rigs::ServiceKind> = Vec::new();
    let mut live = false;
    for name in &names {
        match *name {
            "live" => live = true,
            n => kinds.push(n.parse()?),
        }
    }
    // Kept alive while the `live` service runs.
    let server = live
        .then(|| super::live::start(&a.live, &setup))
        .transpose()?;
    let opts = NodeOptions {
        build,
        devices,
        live: server.as_ref().map(|s| (s, a.live_speed)),
        timeout,
    };
    sailbench_runner::node::serve(&bus, &kinds, &setup, &plan, &opts)?;
    Ok(())
}

/// `sailbench clock`.
pub fn clock(a: ClockArgs) -> anyhow::Result<()> {
    let cfg = a.bus.config()?;
    let bus = Bus::open(&cfg, "clock")?;
    let mut clock = Clock::new(&bus, a.participants, Duration::from_secs_f64(a.timeout_s))?;
    let spec = RunSpec::new(a.dt_ms * 1_000_000, a.steps);
    let r = if a.realtime {
        clock.run_realtime(&spec)?
    } else {
        clock.run_lockstep(&spec)?
    };
    println!(
        "clock: {} steps in {:.3} s, missed {}",
        r.steps, r.wall_s, r.missed
    );
    Ok(())
}
