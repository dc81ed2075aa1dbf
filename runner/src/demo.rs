//! Running the demo exchange (`sailbench_demo`): every service in this thread (the one
//! in-thread step loop), or each service its own `sailbench node --kind demo` process,
//! started and stepped by the process driver ([`crate::processes`]) as a rig's processes
//! are; what `sailbench demo` and the bus benchmark sail.

use std::time::Duration;

use sailbench_bus::lockstep::{run_in_thread, Clock, ClockReport, InThread, RunSpec};
use sailbench_bus::{BackendKind, Bus, BusConfig, Node, Service, ZenohMode};
use sailbench_demo::{transcript_digest, DemoOptions, SERVICES};
use sailbench_rigs::SailError;
use sailbench_supervisor::ProcSpec;

use crate::processes::{Children, Ending, ProcessPlan, Stepping};

/// The flags that make a child process join the same bus as `cfg`.
pub fn child_flags(cfg: &BusConfig) -> Vec<String> {
    let mut v = vec![
        "--backend".to_string(),
        cfg.backend.name().to_string(),
        "--rig".into(),
        cfg.rig.clone(),
        "--iox-prefix".into(),
        cfg.iceoryx2.prefix.clone(),
    ];
    if let Some(root) = &cfg.iceoryx2.root_path {
        v.push("--iox-root".into());
        v.push(root.display().to_string());
    }
    if let Some(z) = &cfg.zenoh.config_file {
        v.push("--zenoh-config".into());
        v.push(z.display().to_string());
    }
    v
}

/// What a demo run produced.
#[derive(Debug, serde::Serialize)]
pub struct DemoReport {
    /// The backend's name.
    pub backend: &'static str,
    /// Services of the exchange.
    pub services: usize,
    /// Steps run.
    pub steps: u64,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// Length of the transcript.
    pub transcript_bytes: usize,
    /// Digest of the transcript (equal on every backend for one seed).
    pub transcript_digest: String,
    /// Lockstep step time, median, µs (processes only).
    pub step_us_p50: Option<f64>,
    /// Lockstep step time, 99th percentile, µs (processes only).
    pub step_us_p99: Option<f64>,
}

/// The `q` quantile of `v` (ns, nearest rank) in µs; `None` of nothing.
pub fn percentile_us(v: &[u64], q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_unstable();
    let i = ((s.len() as f64 - 1.0) * q).round() as usize;
    Some(s[i] as f64 / 1000.0)
}

/// One sail of the exchange: how long, on which bus, with which program for its processes.
#[derive(Debug, Clone, Copy)]
pub struct DemoRun<'a> {
    /// The bus (its backend says in this thread or as processes).
    pub cfg: &'a BusConfig,
    /// Steps to run.
    pub steps: u64,
    /// Step length, ns.
    pub dt_ns: u64,
    /// Seed of the plant's noise.
    pub seed: u64,
    /// Where the recorder writes its transcript.
    pub transcript: &'a std::path::Path,
    /// zenoh: the loopback port of the clock's router.
    pub zenoh_port: u16,
    /// The `sailbench` program, whose `node` processes run the services off this thread.
    pub exe: &'a std::path::Path,
}

/// Runs the six demo services in this process; returns the run's wall time, s.
// A runner, not a service: it times the whole run for its report (the benchmark's figure);
// the services it steps take their time from the step only.
#[allow(clippy::disallowed_methods)]
pub fn in_process(r: &DemoRun<'_>) -> Result<f64, SailError> {
    let DemoRun {
        steps,
        dt_ns,
        seed,
        transcript,
        ..
    } = *r;
    let bus = Bus::in_process();
    let opts = DemoOptions {
        seed,
        transcript: Some(transcript.to_path_buf()),
    };
    let mut members: Vec<(Node, Box<dyn Service>)> = Vec::new();
    for name in SERVICES {
        let node = Node::new(&bus, name)?;
        let svc = sailbench_demo::build(name, &node, &opts)?;
        members.push((node, svc));
    }
    let start = std::time::Instant::now();
    let mut plan = InThread::new(dt_ns, steps);
    // The demo's watchers see the nodes' states: a heartbeat each simulated second.
    plan.heartbeat_every = Some(RunSpec::new(dt_ns, steps).heartbeat_every);
    run_in_thread(&mut members, plan)?;
    Ok(start.elapsed().as_secs_f64())
}

/// The demo's children: one `exe node --kind demo` process per service, joining the bus
/// with `child_flags`.
pub fn process_plan(r: &DemoRun<'_>, child_flags: &[String]) -> ProcessPlan {
    let children = SERVICES
        .iter()
        .map(|name| {
            let mut args: Vec<String> = vec![
                "node".into(),
                name.to_string(),
                "--kind".into(),
                "demo".into(),
            ];
            args.extend(child_flags.iter().cloned());
            args.extend(["--seed".into(), r.seed.to_string()]);
            if *name == "recorder" {
                args.extend(["--transcript".into(), r.transcript.display().to_string()]);
            }
            ProcSpec {
                args,
                hosts: vec![name.to_string()],
                ..ProcSpec::new(*name, r.exe)
            }
        })
        .collect();
    ProcessPlan {
        children,
        realtime: false,
        verbose: false,
    }
}

/// Runs the six demo services as child processes of `exe node --kind demo` (the `sailbench`
/// program), with the clock here: the process driver's plan of [`process_plan`].
pub fn processes(r: &DemoRun<'_>) -> Result<ClockReport, SailError> {
    let DemoRun {
        cfg,
        steps,
        dt_ns,
        zenoh_port,
        ..
    } = *r;
    let mut clock_cfg = cfg.clone();
    let mut child_flags = child_flags(cfg);
    if cfg.backend == BackendKind::Zenoh {
        // The clock's process is the router; every service connects to it as a client, so
        // each service's data and its step-done travel in order on one link.
        let ep = format!("tcp/127.0.0.1:{zenoh_port}");
        clock_cfg.zenoh.mode = ZenohMode::Router;
        clock_cfg.zenoh.listen = vec![ep.clone()];
        clock_cfg.zenoh.connect.clear();
        child_flags.extend([
            "--zenoh-mode".into(),
            "client".into(),
            "--connect".into(),
            ep,
        ]);
    }
    let bus = Bus::open(&clock_cfg, "clock")?;
    let mut clock = Clock::new(&bus, SERVICES.len(), Duration::from_secs(20))?
        .with_names(SERVICES.iter().copied());
    let mut children = Children::start(process_plan(r, &child_flags))?;
    let prefix = (cfg.backend == BackendKind::Iceoryx2).then_some(cfg.iceoryx2.prefix.as_str());
    let result = children.step(
        &mut clock,
        &RunSpec::new(dt_ns, steps),
        Stepping::Lockstep { hosted: None },
        None,
        prefix,
        |_, _| Ok(false),
    );
    let stopped = children.stop(Ending::of(result.is_ok(), false, false));
    let report = result?;
    // Every child must end by itself after the clock's stop tick.
    let mut failed: Vec<String> = stopped.report.crashed.clone();
    failed.extend(
        stopped
            .report
            .terminated
            .iter()
            .chain(&stopped.report.killed)
            .map(|n| format!("{n} (did not stop)")),
    );
    failed.extend(stopped.failure);
    if !failed.is_empty() {
        return Err(SailError::Setup(format!(
            "service processes failed: {}",
            failed.join(", ")
        )));
    }
    Ok(report)
}

/// Sails the exchange on `cfg`'s backend (in this thread for the in-process one, else as
/// processes of `exe`) and reads back its transcript.
pub fn run(r: &DemoRun<'_>) -> Result<DemoReport, SailError> {
    let (wall_s, step_ns) = match r.cfg.backend {
        BackendKind::InProcess => (in_process(r)?, Vec::new()),
        _ => {
            let c = processes(r)?;
            (c.wall_s, c.step_ns)
        }
    };
    let (cfg, steps, transcript) = (r.cfg, r.steps, r.transcript);
    let bytes = std::fs::read(transcript).map_err(|e| {
        SailError::Setup(format!(
            "cannot read the transcript {}: {e}",
            transcript.display()
        ))
    })?;
    Ok(DemoReport {
        backend: cfg.backend.name(),
        services: SERVICES.len(),
        steps,
        wall_s,
        transcript_bytes: bytes.len(),
        transcript_digest: transcript_digest(&bytes),
        step_us_p50: percentile_us(&step_ns, 0.5),
        step_us_p99: percentile_us(&step_ns, 0.99),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_nearest_rank_in_microseconds_and_none_of_nothing() {
        assert_eq!(percentile_us(&[], 0.5), None);
        let v: Vec<u64> = (1..=101).rev().map(|k| k * 1000).collect();
        assert_eq!(percentile_us(&v, 0.5), Some(51.0));
        assert_eq!(percentile_us(&v, 0.99), Some(100.0));
        assert_eq!(percentile_us(&v, 0.0), Some(1.0));
    }

    #[test]
    fn a_child_opens_the_bus_its_parent_names() {
        let mut cfg = BusConfig {
            backend: BackendKind::Iceoryx2,
            rig: "pool".into(),
            ..BusConfig::default()
        };
        cfg.iceoryx2.prefix = "p_".into();
        cfg.iceoryx2.root_path = Some("/tmp/r".into());
        assert_eq!(
            child_flags(&cfg),
            [
                "--backend",
                "iceoryx2",
                "--rig",
                "pool",
                "--iox-prefix",
                "p_",
                "--iox-root",
                "/tmp/r"
            ]
        );
    }

    #[test]
    fn in_process_the_transcript_follows_the_seed() {
        let dir = tempfile::tempdir().expect("tempdir");
        let cfg = BusConfig::default();
        let exe = std::path::Path::new("/nonexistent");
        let sail = |seed: u64, file: &str| {
            let transcript = dir.path().join(file);
            let r = DemoRun {
                cfg: &cfg,
                steps: 200,
                dt_ns: 20_000_000,
                seed,
                transcript: &transcript,
                zenoh_port: 0,
                exe,
            };
            run(&r).expect("run")
        };
        let (a, b, c) = (sail(7, "a"), sail(7, "b"), sail(8, "c"));
        assert_eq!(a.backend, "in-process");
        assert!(a.transcript_bytes > 0);
        assert_eq!(a.transcript_digest, b.transcript_digest);
        assert_ne!(a.transcript_digest, c.transcript_digest);
    }
}
