//! `rig up` and `rig check`: start, supervise and stop the processes of one side of a rig.
//!
//! The PC side runs the clock in the `rig up` process; on zenoh rigs that process is also
//! the router every service connects to (the enforcement point of the access rules). The Pi
//! side only starts its services. Each service is a `sailbench node` child; a child that
//! fails is reported with its exit status or signal and, with `restart = "on-failure"`,
//! started again (real-time rigs; a lockstep run cannot take a participant back mid-run, so
//! there a failure stops the side). Ctrl-C or SIGTERM stops every child: SIGTERM first,
//! SIGKILL after a bounded wait.

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::{Args, Subcommand};
use sailbench_bus::link::{LinkEvent, DEADLINE_MISSES};
use sailbench_bus::lockstep::{Clock, RunSpec};
use sailbench_bus::{BackendKind, Bus, BusConfig, Node, ZenohMode};
use sailbench_bus_schema::{EventKind, EVENTS};
use sailbench_rigs::rig::{ClockKind, Implementation, Restart, Rig, Side, Transport};

use super::rig_zenoh;

/// The name of the PC's `rig up` process on the bus (the clock, and the router).
pub const PC_PROCESS: &str = "rig-pc";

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
    /// Rig name (hil-rigs/rigs/<name>.toml) or path.
    pub rig: String,
    /// Certificate directory to check instead of the rig's.
    #[arg(long, value_name = "DIR")]
    pub certs: Option<PathBuf>,
}

/// `sailbench rig up`.
#[derive(Args, Debug)]
pub struct UpArgs {
    /// Rig name (hil-rigs/rigs/<name>.toml) or path.
    pub rig: String,
    /// Which machine this is.
    #[arg(long, default_value = "pc", value_parser = ["pc", "pi"])]
    pub side: String,
    /// Scenario file: its `theta_deg` (or first of `theta`), `loops` and `seed` are used.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Override the rig's zenoh endpoint (where the PC listens), e.g. tls/10.1.2.1:7447.
    #[arg(long)]
    pub endpoint: Option<String>,
    /// Override the rig's certificate directory.
    #[arg(long, value_name = "DIR")]
    pub certs: Option<PathBuf>,
    /// Override the `<rig>` of the bus keys.
    #[arg(long)]
    pub bus_rig: Option<String>,
    /// iceoryx2 file prefix (two benches on one machine need two).
    #[arg(long)]
    pub iox_prefix: Option<String>,
    /// iceoryx2 root directory.
    #[arg(long, value_name = "DIR")]
    pub iox_root: Option<PathBuf>,
    #[command(flatten)]
    pub bench: super::sail::RigArgs,
    /// Seed of the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Sim time limit of a lockstep run, s.
    #[arg(long, default_value_t = 900.0)]
    pub time_limit_s: f64,
    /// Length of a real-time run, s (the PC side stops then).
    #[arg(long, default_value_t = 3600.0)]
    pub duration_s: f64,
    /// Longest wait for a participant or for the clock, s.
    #[arg(long, default_value_t = 30.0)]
    pub timeout_s: f64,
    /// Write the run record (JSON) here; `--json` prints it.
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Print the run record as one JSON line.
    #[arg(long)]
    pub json: bool,
}

/// Finds a rig by name or path.
pub fn resolve(rig: &str) -> PathBuf {
    let p = Path::new(rig);
    if p.extension().is_some() || rig.contains('/') {
        p.to_path_buf()
    } else {
        Path::new("hil-rigs/rigs").join(format!("{rig}.toml"))
    }
}

/// `sailbench rig`.
pub fn rig(a: RigCmdArgs) -> anyhow::Result<()> {
    match a.cmd {
        RigCmd::Check(c) => check(c),
        RigCmd::Up(u) => up(*u),
    }
}

fn check(a: CheckArgs) -> anyhow::Result<()> {
    let rig = Rig::load(&resolve(&a.rig))?;
    check_files(&rig, a.certs.as_deref())?;
    for side in [Side::Pc, Side::Pi] {
        let names: Vec<String> = rig
            .services_of(side)
            .iter()
            .map(|(n, s)| {
                let real = if s.implementation == Implementation::Real {
                    " (real)"
                } else {
                    ""
                };
                format!("{n}{real}")
            })
            .collect();
        if !names.is_empty() {
            println!("{}: {}", side.name(), names.join(", "));
        }
    }
    println!(
        "rig '{}' ok: {} services over {}, clock {:?}, failsafe {} ms",
        rig.spec.name,
        rig.spec.services.len(),
        rig.transport().name(),
        rig.spec.clock,
        rig.spec.failsafe.command_timeout_ms
    );
    Ok(())
}

/// The files a rig names must exist (relative paths: from the working directory).
fn check_files(rig: &Rig, certs: Option<&Path>) -> anyhow::Result<()> {
    if let Some(h) = &rig.spec.hardware {
        if !h.pin_table.is_file() {
            bail!(
                "{}: key `hardware.pin_table` = {:?}: expected an existing pin table file",
                rig.file.display(),
                h.pin_table.display().to_string()
            );
        }
    }
    if let Some(tls) = rig.spec.zenoh.as_ref().and_then(|z| z.tls.as_ref()) {
        let dir = certs.unwrap_or(&tls.certs_dir);
        if !dir.join("ca.pem").is_file() {
            bail!(
                "{}: key `zenoh.tls.certs_dir` = {:?}: expected a directory with ca.pem (make one with `sailbench certs --out {}`)",
                rig.file.display(),
                dir.display().to_string(),
                dir.display()
            );
        }
    }
    Ok(())
}

/// The thin seam to scenario files: theta, loops and seed, if the file gives them.
fn scenario(path: &Path, a: &mut UpArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read scenario {}", path.display()))?;
    let t: toml::Table =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let num = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    let theta = t
        .get("theta_deg")
        .or_else(|| t.get("theta"))
        .and_then(|v| v.as_array().and_then(|a| a.first()).or(Some(v)))
        .and_then(num);
    if let Some(th) = theta {
        a.bench.node_theta = th;
    }
    if let Some(l) = t.get("loops").and_then(|v| v.as_integer()) {
        a.bench.loops = u32::try_from(l)
            .with_context(|| format!("{}: key `loops` = {l}: expected 0..2^32", path.display()))?;
    }
    if let Some(s) = t.get("seed").and_then(|v| v.as_integer()) {
        a.seed = s as u64;
    }
    Ok(())
}

/// Set by Ctrl-C or SIGTERM.
fn stop_on_signals() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    std::thread::spawn(move || {
        let rt = match tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
        {
            Ok(rt) => rt,
            Err(e) => {
                eprintln!("rig: cannot watch signals: {e}");
                return;
            }
        };
        rt.block_on(async move {
            use tokio::signal::unix::{signal, SignalKind};
            let Ok(mut term) = signal(SignalKind::terminate()) else {
                return;
            };
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
            eprintln!("rig: stopping (signal)");
            flag.store(true, Ordering::SeqCst);
        });
    });
    stop
}

/// How a child ended, in words.
pub fn describe(status: ExitStatus) -> String {
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exit status {c}"),
        (None, Some(s)) => format!("killed by signal {s} ({})", signal_name(s)),
        _ => status.to_string(),
    }
}

fn signal_name(s: i32) -> &'static str {
    match s {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGINT => "SIGINT",
        _ => "signal",
    }
}

/// One supervised service process.
struct Proc {
    name: String,
    cmd: Vec<String>,
    restart: Restart,
    max_restarts: u32,
    restarts: u32,
    child: Option<Child>,
}

/// The children of one side.
struct Supervisor {
    exe: PathBuf,
    procs: Vec<Proc>,
    /// A failure that stops the side.
    failed: Option<String>,
    allow_restart: bool,
}

impl Supervisor {
    fn spawn(exe: &Path, p: &mut Proc) -> anyhow::Result<()> {
        let child = Command::new(exe)
            .args(&p.cmd)
            .stdin(Stdio::null())
            .spawn()
            .with_context(|| format!("cannot start service '{}'", p.name))?;
        println!("rig: started '{}' (pid {})", p.name, child.id());
        p.child = Some(child);
        Ok(())
    }

    fn start_all(&mut self) -> anyhow::Result<()> {
        for p in &mut self.procs {
            Self::spawn(&self.exe, p)?;
        }
        Ok(())
    }

    /// Reaps exited children, reports them, restarts per policy. Returns whether any runs.
    fn poll(&mut self) -> anyhow::Result<bool> {
        let mut running = false;
        for p in &mut self.procs {
            let Some(child) = &mut p.child else { continue };
            match child.try_wait()? {
                None => running = true,
                Some(status) if status.success() => {
                    println!("rig: '{}' finished", p.name);
                    p.child = None;
                }
                Some(status) => {
                    let what = describe(status);
                    p.child = None;
                    let may = self.allow_restart
                        && p.restart == Restart::OnFailure
                        && p.restarts < p.max_restarts;
                    if may {
                        p.restarts += 1;
                        println!(
                            "rig: service '{}' crashed ({what}); restart {} of {}",
                            p.name, p.restarts, p.max_restarts
                        );
                        Self::spawn(&self.exe, p)?;
                        running = true;
                    } else {
                        println!("rig: service '{}' crashed ({what})", p.name);
                        self.failed.get_or_insert_with(|| {
                            format!("service '{}' crashed ({what})", p.name)
                        });
                    }
                }
            }
        }
        Ok(running)
    }

    /// Waits up to `grace` for the children to end by themselves, then SIGTERM, then
    /// SIGKILL after another bounded wait.
    fn stop_all(&mut self, grace: Duration) {
        let wait = |procs: &mut Vec<Proc>, limit: Duration| {
            let start = Instant::now();
            while start.elapsed() < limit {
                let mut any = false;
                for p in procs.iter_mut() {
                    if let Some(c) = &mut p.child {
                        match c.try_wait() {
                            Ok(Some(status)) => {
                                if !status.success() {
                                    println!("rig: '{}' ended ({})", p.name, describe(status));
                                }
                                p.child = None;
                            }
                            _ => any = true,
                        }
                    }
                }
                if !any {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        };
        wait(&mut self.procs, grace);
        for p in &mut self.procs {
            if let Some(c) = &p.child {
                if let Ok(pid) = i32::try_from(c.id()) {
                    // SAFETY: kill(2) on the pid of our own child, which has not been reaped.
                    unsafe {
                        libc::kill(pid, libc::SIGTERM);
                    }
                }
            }
        }
        wait(&mut self.procs, Duration::from_secs(3));
        for p in &mut self.procs {
            if let Some(mut c) = p.child.take() {
                println!("rig: '{}' did not stop, killing it", p.name);
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        for p in &mut self.procs {
            if let Some(mut c) = p.child.take() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}

fn up(mut a: UpArgs) -> anyhow::Result<()> {
    if let Some(s) = a.scenario.clone() {
        scenario(&s, &mut a)?;
    }
    let side: Side = a.side.parse().map_err(anyhow::Error::msg)?;
    let mut rig = Rig::load(&resolve(&a.rig))?;
    if let Some(ep) = &a.endpoint {
        if let Some(z) = &mut rig.spec.zenoh {
            z.endpoint = ep.clone();
        }
    }
    if let Some(b) = &a.bus_rig {
        rig.spec.bus_rig = Some(b.clone());
    }
    let file = rig.file.display().to_string();
    rig.spec.validate(&file)?;
    check_files(&rig, a.certs.as_deref())?;
    if rig.services_of(side).is_empty() && side == Side::Pi {
        bail!("{file}: no service of the rig runs on the pi");
    }
    match rig.transport() {
        Transport::Inproc => in_process(&rig, side, &a),
        _ => supervise(&rig, side, &a),
    }
}

fn in_process(rig: &Rig, side: Side, a: &UpArgs) -> anyhow::Result<()> {
    if side != Side::Pc {
        bail!("{}: an inproc rig runs on the pc only", rig.file.display());
    }
    let setup = a.bench.setup_at(a.bench.node_theta, a.seed)?;
    let names: Vec<&str> = rig
        .spec
        .services
        .keys()
        .map(String::as_str)
        .filter(|n| *n != "report")
        .collect();
    let names = stepping_order(&names);
    let record = sailbench_rigs::sail_named(&setup, &names, a.bench.loops, a.time_limit_s)?;
    emit_record(&serde_json::to_string(&record)?, a)
}

/// Rig files list services by name; an in-process runner steps them in the bench's order
/// (any order gives the same run, but a fixed one keeps the two-process feeds in step).
fn stepping_order<'a>(names: &[&'a str]) -> Vec<&'a str> {
    let mut v = names.to_vec();
    let rank = |n: &str| {
        sailbench_rigs::RIG_SERVICES
            .iter()
            .position(|s| *s == n)
            .unwrap_or(usize::MAX)
    };
    v.sort_by_key(|n| (rank(n), *n));
    v
}

fn emit_record(json: &str, a: &UpArgs) -> anyhow::Result<()> {
    if let Some(p) = &a.record {
        std::fs::write(p, json).with_context(|| format!("cannot write {}", p.display()))?;
    }
    if a.json {
        println!("{json}");
    } else {
        println!("rig: run record: {json}");
    }
    Ok(())
}

/// The bus of this side's processes, and the config of this `rig up` process.
struct SideBus {
    child: Vec<String>,
    own: BusConfig,
    _dir: tempfile::TempDir,
}

fn side_bus(rig: &Rig, side: Side, a: &UpArgs) -> anyhow::Result<SideBus> {
    let dir = tempfile::tempdir()?;
    let mut own = BusConfig {
        rig: rig.bus_rig().to_string(),
        ..BusConfig::default()
    };
    match rig.transport() {
        Transport::Iceoryx2 => {
            own.backend = BackendKind::Iceoryx2;
            if let Some(p) = &a.iox_prefix {
                own.iceoryx2.prefix = p.clone();
            }
            own.iceoryx2.root_path = a.iox_root.clone();
            own.validate()?;
            Ok(SideBus {
                child: super::bus_args::BusArgs::child_flags(&own),
                own,
                _dir: dir,
            })
        }
        Transport::Zenoh => {
            let z = rig
                .spec
                .zenoh
                .as_ref()
                .context("zenoh rig without [zenoh]")?;
            own.backend = BackendKind::Zenoh;
            let certs = a
                .certs
                .clone()
                .or_else(|| z.tls.as_ref().map(|t| t.certs_dir.clone()));
            let router = z.topology == "router";
            let connect_ms = (a.timeout_s * 1000.0) as u64;
            let ident = match side {
                Side::Pc => "pc",
                Side::Pi => "pi",
            };
            // The children's zenoh file: TLS identity of this side, the lease.
            let child_file = dir.path().join(format!("{ident}-zenoh.json5"));
            std::fs::write(
                &child_file,
                rig_zenoh::session_json5(z, certs.as_deref(), ident, None, connect_ms)?,
            )?;
            let mut child = super::bus_args::BusArgs::child_flags(&own);
            child.extend([
                "--zenoh-config".into(),
                child_file.display().to_string(),
                "--zenoh-mode".into(),
                if router { "client" } else { "peer" }.into(),
                "--connect".into(),
                z.endpoint.clone(),
            ]);
            if side == Side::Pc {
                // This process: the router (with the access rules) or the listening peer.
                let own_file = dir.path().join("router-zenoh.json5");
                let acl = z
                    .acl
                    .as_ref()
                    .map(|acl| rig_zenoh::acl_json(acl, rig.bus_rig()));
                std::fs::write(
                    &own_file,
                    rig_zenoh::session_json5(
                        z,
                        certs.as_deref(),
                        if router { "router" } else { "pc" },
                        acl,
                        connect_ms,
                    )?,
                )?;
                own.zenoh.config_file = Some(own_file);
                own.zenoh.mode = if router {
                    ZenohMode::Router
                } else {
                    ZenohMode::Peer
                };
                own.zenoh.listen = vec![z.endpoint.clone()];
            } else {
                own.zenoh.mode = ZenohMode::Client;
                own.zenoh.config_file = Some(child_file);
                own.zenoh.connect = vec![z.endpoint.clone()];
            }
            own.validate()?;
            Ok(SideBus {
                child,
                own,
                _dir: dir,
            })
        }
        Transport::Inproc => bail!("inproc rigs run in one process"),
    }
}

fn node_command(
    rig: &Rig,
    name: &str,
    side_bus: &SideBus,
    a: &UpArgs,
    record: &Path,
) -> anyhow::Result<Vec<String>> {
    let s = &rig.spec.services[name];
    let mut v: Vec<String> = Vec::new();
    if name == "star" && s.implementation == Implementation::Real {
        let sl = rig.spec.star_link.as_ref().context("star_link missing")?;
        v.extend(["star-link".into(), "--udp".into(), sl.bind.clone()]);
        v.extend(side_bus.child.iter().cloned());
        return Ok(v);
    }
    v.extend(["node".into(), name.into()]);
    v.extend(side_bus.child.iter().cloned());
    v.extend([
        "--seed".into(),
        a.seed.to_string(),
        "--node-theta".into(),
        a.bench.node_theta.to_string(),
        "--loops".into(),
        a.bench.loops.to_string(),
        "--controller".into(),
        a.bench.controller.display().to_string(),
        "--force-map".into(),
        a.bench.force_map.display().to_string(),
        "--timeout-s".into(),
        a.timeout_s.to_string(),
    ]);
    if let Some(p) = &a.bench.physics {
        v.extend(["--physics".into(), p.display().to_string()]);
    }
    if name == "report" {
        v.extend(["--record".into(), record.display().to_string()]);
    }
    if name == "devices" {
        v.extend([
            "--failsafe-timeout-ms".into(),
            rig.spec.failsafe.command_timeout_ms.to_string(),
        ]);
        if rig.transport() == Transport::Zenoh {
            v.extend(["--link-peer".into(), PC_PROCESS.into()]);
        }
        if s.implementation == Implementation::Real {
            let h = rig.spec.hardware.as_ref().context("hardware missing")?;
            v.extend([
                "--hal".into(),
                "real".into(),
                "--i2c".into(),
                h.i2c_bus.display().to_string(),
                "--pin-table".into(),
                h.pin_table.display().to_string(),
            ]);
        }
    }
    Ok(v)
}

fn supervise(rig: &Rig, side: Side, a: &UpArgs) -> anyhow::Result<()> {
    let stop = stop_on_signals();
    let sb = side_bus(rig, side, a)?;
    let record_dir = tempfile::tempdir()?;
    let record = a
        .record
        .clone()
        .unwrap_or_else(|| record_dir.path().join("record.json"));
    let _ = std::fs::remove_file(&record);
    let realtime = rig.spec.clock == ClockKind::Realtime;
    let mut procs = Vec::new();
    for (name, s) in rig.services_of(side) {
        procs.push(Proc {
            name: name.to_string(),
            cmd: node_command(rig, name, &sb, a, &record)?,
            restart: s.restart,
            max_restarts: s.max_restarts,
            restarts: 0,
            child: None,
        });
    }
    let peers: Vec<String> = rig
        .spec
        .services
        .iter()
        .filter(|(_, s)| s.side != side)
        .map(|(n, _)| n.clone())
        .collect();
    let sup = Supervisor {
        exe: std::env::current_exe().context("cannot find the sailbench executable")?,
        procs,
        failed: None,
        allow_restart: realtime,
    };
    let process = if side == Side::Pc {
        PC_PROCESS
    } else {
        "rig-pi"
    };
    let bus = Bus::open(&sb.own, process)
        .with_context(|| format!("cannot join the {} bus", rig.transport().name()))?;
    let links = if bus.kind() == BackendKind::Zenoh {
        Some(bus.link_watch()?)
    } else {
        None
    };
    println!(
        "rig: '{}' side {} on {} ({} clock): {} local services",
        rig.spec.name,
        side.name(),
        rig.transport().name(),
        if realtime { "real-time" } else { "lockstep" },
        sup.procs.len()
    );
    let participants: Vec<&str> = rig
        .spec
        .services
        .iter()
        .filter(|(n, s)| Rig::participates(n, s))
        .map(|(n, _)| n.as_str())
        .collect();
    let sup = Arc::new(Mutex::new(sup));
    let watch = {
        let sup = Arc::clone(&sup);
        let stop = Arc::clone(&stop);
        move || -> anyhow::Result<bool> {
            if let Some(l) = &links {
                while let Some(ev) = l.try_next() {
                    match ev {
                        LinkEvent::Up { process, zid } if peers.contains(&process) => {
                            println!("rig: peer '{process}' up ({zid})")
                        }
                        LinkEvent::Down { process, zid } if peers.contains(&process) => {
                            println!("rig: lost peer '{process}' ({zid})")
                        }
                        LinkEvent::Down { process, zid } if process == PC_PROCESS => {
                            println!("rig: lost peer '{process}' ({zid})")
                        }
                        _ => {}
                    }
                }
            }
            super::acl_watch::report_new();
            let mut s = sup.lock().unwrap_or_else(|p| p.into_inner());
            let running = s.poll()?;
            // A side with no service of its own (the PC of a rig whose services all run on
            // the Pi) runs its clock until the end or a signal.
            let ended = !s.procs.is_empty() && !running;
            Ok(stop.load(Ordering::SeqCst) || s.failed.is_some() || ended)
        }
    };
    sup.lock().unwrap_or_else(|p| p.into_inner()).start_all()?;
    let result = if side == Side::Pc && !participants.is_empty() {
        run_clock(&bus, rig, a, &participants, realtime, watch, &stop)
    } else {
        wait_side(watch)
    };
    let mut s = sup.lock().unwrap_or_else(|p| p.into_inner());
    // After a clean end the children stop by themselves (the clock's stop tick); after a
    // signal or a crash they are told to at once. When the clock itself gave up, the
    // participant it waited for is likely near its own timeout: a short grace lets it say
    // what it was waiting for.
    let grace = if stop.load(Ordering::SeqCst) || s.failed.is_some() {
        Duration::ZERO
    } else if result.is_err() {
        Duration::from_secs(2)
    } else {
        Duration::from_secs(5)
    };
    s.stop_all(grace);
    super::acl_watch::report_new();
    super::acl_watch::summary();
    result?;
    if let Some(f) = &s.failed {
        bail!("{f}");
    }
    if side == Side::Pc && !realtime && rig.spec.services.contains_key("report") {
        let text = std::fs::read_to_string(&record)
            .with_context(|| format!("no run record at {}", record.display()))?;
        emit_record(text.trim(), a)?;
    }
    Ok(())
}

/// The Pi side: until every child has ended, a signal, or a failure.
fn wait_side(mut watch: impl FnMut() -> anyhow::Result<bool>) -> anyhow::Result<()> {
    loop {
        if watch()? {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn run_clock(
    bus: &Bus,
    rig: &Rig,
    a: &UpArgs,
    participants: &[&str],
    realtime: bool,
    mut watch: impl FnMut() -> anyhow::Result<bool>,
    stop: &AtomicBool,
) -> anyhow::Result<()> {
    let setup = a.bench.setup_at(a.bench.node_theta, a.seed)?;
    let dt_ns = (setup.physics.env.sim.dt_s * 1e9).round() as u64;
    let timeout = Duration::from_secs_f64(a.timeout_s);
    let mut clock =
        Clock::new(bus, participants.len(), timeout)?.with_names(participants.iter().copied());
    let watcher = Node::new(bus, "rig-watch")?;
    let mut events = watcher.subscriber(EVENTS)?;
    let mut last_poll = Instant::now();
    let mut seen_failsafe = 0u64;
    let mut check = |_step: u64| -> Result<bool, sailbench_bus::BusError> {
        let mut done = false;
        while let Some(e) = events.try_recv()? {
            done |= e.kind == EventKind::RunDone.code();
            if e.kind == EventKind::Failsafe.code() {
                seen_failsafe += 1;
                println!(
                    "rig: boat reports failsafe engaged ({})",
                    if e.value == 2.0 {
                        "link-lost"
                    } else {
                        "command-timeout"
                    }
                );
            }
        }
        if last_poll.elapsed() > Duration::from_millis(50) {
            last_poll = Instant::now();
            match watch() {
                Ok(true) => done = true,
                Ok(false) => {}
                Err(e) => {
                    eprintln!("rig: supervisor: {e:#}");
                    done = true;
                }
            }
        }
        Ok(done || stop.load(Ordering::SeqCst))
    };
    let start = Instant::now();
    let r = if realtime {
        let steps = (a.duration_s * 1e9 / dt_ns as f64).ceil() as u64;
        let mut last_print = Instant::now();
        clock.run_realtime_until(&RunSpec::new(dt_ns, steps), |step| {
            if last_print.elapsed() > Duration::from_secs(1) {
                last_print = Instant::now();
                println!(
                    "rig: t = {:.1} s, deadline misses {}",
                    (step * dt_ns) as f64 * 1e-9,
                    DEADLINE_MISSES.load(Ordering::Relaxed)
                );
            }
            check(step)
        })?
    } else {
        let steps = (a.time_limit_s * 1e9 / dt_ns as f64).ceil() as u64;
        let mut spec = RunSpec::new(dt_ns, steps);
        spec.timeout = timeout;
        clock.run_lockstep_until(&spec, check)?
    };
    println!(
        "rig: clock: {} steps in {:.3} s, deadline misses {}{}",
        r.steps,
        start.elapsed().as_secs_f64(),
        r.missed,
        if realtime {
            ""
        } else {
            " (lockstep: none counted)"
        }
    );
    let _ = rig;
    Ok(())
}
