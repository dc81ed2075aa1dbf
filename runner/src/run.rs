//! The one run entry point: [`sail_run`] sails one run of a scenario on a layout and returns
//! its outputs, whether every service is in this process or the services are processes
//! (iceoryx2 on one machine, zenoh across two) under the lockstep or real-time clock.
//!
//! On a process layout this process is the PC's: it writes the run's setup to a run file
//! ([`RunFile`]), starts the PC's processes (`sailbench node --run-file … <services>`) under
//! the [`Supervisor`] (in lockstep the report's process runs here instead, on the clock's
//! thread: `ProcessRun::hosted`), runs the clock (and, on zenoh, is the router), kills a
//! service's process when a `kill_service` fault is due, and reads the record and series
//! back from the report's directory. With one process left to tick, a step costs one
//! crossing of the transport instead of two (`Clock::run_lockstep_hosting`, `one_hop`).
//! The Pi's processes are started by the Pi's own `rig up --side pi` ([`serve_side`]).
//!
//! This module waits on the wall clock (processes, timeouts): it is the bench's runner, not a
//! service, so it may read the time.
#![allow(clippy::disallowed_methods)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use sailbench_boat::BoatSetup;
use sailbench_bus::link::LinkEvent;
use sailbench_bus::lockstep::{Clock, Retire, RunSpec};
use sailbench_bus::{BackendKind, Bus, BusConfig, Node, Service, ZenohMode};
use sailbench_bus_schema::{topics_in, EventKind, BOAT_EVENTS, EVENTS};
use sailbench_control::{ControllerConfig, ForceMap, MapBits, SailChooser};
use sailbench_physics::{BoatParams, EnvParams, Params};
use sailbench_sensors::{ElectricalParams, SensorsParams, StarParams};

use crate::AfterStep;
use sailbench_params::ParamsFile;
use sailbench_rigs::layout::{layout_peers, PC_PROCESS, PI_PROCESS, RUN_OFFER};
use sailbench_rigs::layout::{Layout, Process};
use sailbench_rigs::registry::ServiceKind;
use sailbench_rigs::rig::{ClockKind, Side};
use sailbench_rigs::{
    EmulationSetup, Faults, KillAt, RunOutput, RunPlan, RunRecord, SailError, SeriesRow,
    RECORD_FILE, SERIES_FILE,
};
use sailbench_supervisor::{ProcSpec, Restart, Supervisor};

use crate::processes::{Children, Ending, ProcessPlan, Stepping};

/// A run's setup and plan as a file: what each process of a rig builds its services from.
/// JSON, every number in its round-trip form (the force map as the bits of its values), so a
/// process builds bit for bit the services the in-process runner would.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunFile {
    /// Boat physics.
    pub boat: BoatParams,
    /// Pool, wind and simulation.
    pub env: EnvParams,
    /// Compass and servos.
    pub sensors: SensorsParams,
    /// STAr cameras.
    pub star: StarParams,
    /// Electrical model.
    pub electrical: ElectricalParams,
    /// PID, motor rule, course.
    pub controller: ControllerConfig,
    /// The forward-force map, as the bits of its values (`MapBits` says why not CSV).
    pub force_map: MapBits,
    /// Seed of the noise.
    pub seed: u64,
    /// Faults of the run.
    pub faults: Faults,
    /// Loops, limits, stop rules, series.
    pub plan: RunPlan,
}

impl RunFile {
    /// The file of a run.
    pub fn new(setup: &EmulationSetup, plan: &RunPlan) -> Self {
        Self {
            boat: setup.physics.boat,
            env: setup.physics.env,
            sensors: setup.sensors,
            star: setup.star.clone(),
            electrical: setup.electrical,
            controller: setup.boat.controller.clone(),
            force_map: setup.boat.sail.map().to_bits(),
            seed: setup.seed,
            faults: setup.faults.clone(),
            plan: *plan,
        }
    }

    /// Writes it to `path`.
    pub fn write(&self, path: &Path) -> Result<(), SailError> {
        let text = serde_json::to_string(self)
            .map_err(|e| SailError::Setup(format!("cannot encode the run file: {e}")))?;
        std::fs::write(path, text).map_err(|e| {
            SailError::Setup(format!(
                "{}: cannot write the run file: {e}",
                path.display()
            ))
        })
    }

    /// Reads a run file and checks every part by the rules of its own file.
    pub fn read(path: &Path) -> Result<(EmulationSetup, RunPlan), SailError> {
        let file = path.display().to_string();
        let bad = |what: String| SailError::Setup(format!("{file}: {what}"));
        // A run file is a few hundred kB (the force map): a device or a huge file is refused.
        let text = sailbench_params::read_text(path)
            .map_err(|e| bad(format!("cannot read a regular run file here: {e}")))?;
        let f: RunFile =
            serde_json::from_str(&text).map_err(|e| bad(format!("not a run file: {e}")))?;
        let physics = Params {
            boat: f.boat,
            env: f.env,
        };
        physics.validate().map_err(|e| bad(e.to_string()))?;
        f.controller
            .validate(path)
            .map_err(|e| bad(e.to_string()))?;
        f.sensors.validate(&file).map_err(|e| bad(e.to_string()))?;
        f.star.validate(&file).map_err(|e| bad(e.to_string()))?;
        f.electrical
            .validate(&file)
            .map_err(|e| bad(e.to_string()))?;
        let map = ForceMap::from_bits(&f.force_map, path).map_err(|e| bad(e.to_string()))?;
        Ok((
            EmulationSetup {
                physics,
                sensors: f.sensors,
                star: f.star,
                electrical: f.electrical,
                boat: BoatSetup {
                    controller: f.controller,
                    sail: SailChooser::new(map),
                },
                seed: f.seed,
                faults: f.faults,
            },
            f.plan,
        ))
    }
}

/// Where the processes of a process rig come from and how they find each other (ignored
/// in one process).
#[derive(Debug, Clone)]
pub struct ProcessSettings {
    /// The `sailbench` program the processes run.
    pub exe: Option<PathBuf>,
    /// iceoryx2 file prefix of the run's services (as given, so `sailbench echo` on the
    /// same prefix sees the run).
    pub iox_prefix: Option<String>,
    /// iceoryx2 root directory.
    pub iox_root: Option<PathBuf>,
    /// Where the PC listens for the Pi (overrides the rig's `zenoh.endpoint`).
    pub endpoint: Option<String>,
    /// The certificate directory (overrides the rig's `zenoh.tls.certs_dir`).
    pub certs: Option<PathBuf>,
    /// The `<rig>` of the bus keys (overrides the rig's `bus_rig`).
    pub bus_rig: Option<String>,
    /// Longest wait for a participant or the clock.
    pub timeout: Duration,
    /// Print the supervisor's events (started, crashed, restarted).
    pub verbose: bool,
    /// The PC runner's zenoh bus, kept across the runs of a campaign (see [`RunnerBus`]).
    pub runner_bus: RunnerBus,
}

/// The PC runner's zenoh bus (the router), opened by the first run and used by every later
/// run made with the same settings: a QUIC listener's port is not free again at once after
/// its session closes, so a router per run could not bind it, and the Pi's clients stay
/// connected between runs.
#[derive(Clone, Default)]
pub struct RunnerBus(Arc<std::sync::Mutex<Option<Bus>>>);

impl std::fmt::Debug for RunnerBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunnerBus").finish_non_exhaustive()
    }
}

impl RunnerBus {
    fn get_or_open(&self, config: &BusConfig) -> Result<Bus, SailError> {
        let mut slot = self.0.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(b) = slot.as_ref() {
            return Ok(b.clone());
        }
        let b = Bus::open(config, PC_PROCESS)?;
        *slot = Some(b.clone());
        Ok(b)
    }
}

impl Default for ProcessSettings {
    fn default() -> Self {
        Self {
            exe: None,
            iox_prefix: None,
            iox_root: None,
            endpoint: None,
            certs: None,
            bus_rig: None,
            timeout: Duration::from_secs(30),
            verbose: false,
            runner_bus: RunnerBus::default(),
        }
    }
}

/// How a run is started besides its setup and layout.
#[derive(Default)]
pub struct RunEnv<'a> {
    /// The processes of a process rig.
    pub processes: ProcessSettings,
    /// Record every topic of the run to this MCAP file.
    pub mcap: Option<PathBuf>,
    /// When the run started by the wall clock (Unix ns), read by the command that starts it;
    /// the recording notes it in its metadata.
    pub wall_clock_start_unix_ns: Option<u64>,
    /// Real-time rigs: wall-clock length of a run at most (the sim time limit counts too).
    pub duration: Option<Duration>,
    /// Set from outside (Ctrl-C) to stop the run between two steps.
    pub stop: Option<Arc<AtomicBool>>,
    /// Called between steps about every 50 ms with the run's progress (progress bars, the
    /// access-control watch).
    pub on_poll: Option<Box<dyn FnMut(Progress) + 'a>>,
    /// In-process rigs: more members, each built on the run's bus when the run starts (a
    /// live view, a probe), stepped after the bench's services and the recorder.
    pub members: Vec<MemberMaker<'a>>,
    /// In-process rigs: called after every step (e.g. to pace the run to the wall clock for
    /// a live view).
    pub after_step: Option<AfterStep<'a>>,
}

/// Builds one member of a run on the run's bus.
pub type MemberMaker<'a> =
    Box<dyn FnOnce(&Bus) -> Result<(Node, Box<dyn Service>), SailError> + 'a>;

/// How far a run is, for a progress bar.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Progress {
    /// Sim time, ns.
    pub now_ns: u64,
    /// Loops finished (the course's `LoopDone` events).
    pub loops_done: u32,
}

impl std::fmt::Debug for RunEnv<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunEnv")
            .field("processes", &self.processes)
            .field("mcap", &self.mcap)
            .finish_non_exhaustive()
    }
}

/// Sails one run of `setup` and `plan` on `layout` and returns its record and series.
pub fn sail_run(
    layout: &Layout,
    setup: &EmulationSetup,
    plan: &RunPlan,
    env: &mut RunEnv<'_>,
) -> Result<RunOutput, SailError> {
    if let Some(m) = layout.missing_for_a_run() {
        return Err(SailError::Setup(format!(
            "{}: the rig lacks services a run needs: {m}",
            layout.rig.file.display()
        )));
    }
    if layout.in_process() {
        let kinds: Vec<ServiceKind> = layout
            .services()
            .map(|p| p.kind)
            .filter(|k| !matches!(*k, ServiceKind::Report | ServiceKind::Recorder))
            .collect();
        return in_thread(&kinds, setup, plan, env);
    }
    ProcessRun::new(layout, Side::Pc, env)?
        .sail(setup, plan, env)?
        .ok_or_else(|| SailError::Setup("the rig has no report".into()))
}

/// The in-thread driver: `kinds` on one in-process bus with the report, the recorder when
/// `env` asks for one, and `env`'s members, stepped by the one in-thread step loop.
pub(crate) fn in_thread(
    kinds: &[ServiceKind],
    setup: &EmulationSetup,
    plan: &RunPlan,
    env: &mut RunEnv<'_>,
) -> Result<RunOutput, SailError> {
    let bus = Bus::in_process();
    let mut members = Vec::new();
    if let Some(path) = env.mcap.as_deref() {
        let opts = sailbench_recorder::RecorderOptions {
            wall_clock_start_unix_ns: env.wall_clock_start_unix_ns,
            ..sailbench_recorder::RecorderOptions::default()
        };
        members.push(crate::recording::recorder_member(&bus, path, opts)?);
    }
    for make in env.members.drain(..) {
        members.push(make(&bus)?);
    }
    let extras = crate::recording::RunExtras {
        services: Some(kinds.to_vec()),
        members,
        after_step: env.after_step.take(),
    };
    let o = crate::recording::sail_on(&bus, setup, plan, extras)?;
    Ok(RunOutput {
        record: o.record,
        series: o.series,
        published: Some(o.published),
    })
}

/// The PC's side of one run on a process layout that need not make a record (a rig of
/// devices only, driven by its clock): the run's outputs when the rig has a report.
pub fn drive_pc_side(
    layout: &Layout,
    setup: &EmulationSetup,
    plan: &RunPlan,
    env: &mut RunEnv<'_>,
) -> Result<Option<RunOutput>, SailError> {
    if layout.in_process() {
        return sail_run(layout, setup, plan, env).map(Some);
    }
    ProcessRun::new(layout, Side::Pc, env)?.sail(setup, plan, env)
}

/// The bus configs of one side: the runner's own and its children's (as a file).
struct SideBus {
    own: BusConfig,
    child_file: PathBuf,
}

/// One run of a process layout, on one side.
struct ProcessRun<'l> {
    layout: &'l Layout,
    side: Side,
    dir: tempfile::TempDir,
    bus: SideBus,
    exe: PathBuf,
}

impl<'l> ProcessRun<'l> {
    fn new(layout: &'l Layout, side: Side, env: &RunEnv<'_>) -> Result<Self, SailError> {
        let exe =
            env.processes.exe.clone().ok_or_else(|| {
                SailError::Setup("a process rig needs the sailbench program".into())
            })?;
        let dir = tempfile::tempdir()
            .map_err(|e| SailError::Setup(format!("cannot make a run directory: {e}")))?;
        let bus = side_bus(layout, side, env, dir.path())?;
        Ok(Self {
            layout,
            side,
            dir,
            bus,
            exe,
        })
    }

    /// The supervisor entry of one process.
    fn proc_spec(&self, p: &Process, run_file: &Path, env: &RunEnv<'_>, kept: u32) -> ProcSpec {
        let rig = &self.layout.rig;
        let child = self.bus.child_file.display().to_string();
        let timeout = env.processes.timeout.as_secs_f64().to_string();
        let mut args: Vec<String>;
        if p.services.len() == 1
            && p.services[0].kind == ServiceKind::Star
            && p.services[0].is_real()
        {
            let bind = rig
                .spec
                .star_link
                .as_ref()
                .map_or("127.0.0.1:5005".into(), |s| s.bind.clone());
            args = vec![
                "star-link".into(),
                "--udp".into(),
                bind,
                "--bus-config".into(),
                child,
            ];
        } else {
            args = vec![
                "node".into(),
                p.service_list(),
                "--run-file".into(),
                run_file.display().to_string(),
                "--bus-config".into(),
                child,
                "--timeout-s".into(),
                timeout,
            ];
            let kept: Vec<&str> = topics_in(kept).map(|t| t.name).collect();
            if !kept.is_empty() {
                args.extend(["--keep-local".into(), kept.join(",")]);
            }
            if p.holds(ServiceKind::Report) {
                args.extend(["--report-dir".into(), self.dir.path().display().to_string()]);
                if let Some(m) = &env.mcap {
                    args.extend(["--mcap".into(), m.display().to_string()]);
                    if let Some(t) = env.wall_clock_start_unix_ns {
                        args.extend(["--wall-clock-start-unix-ns".into(), t.to_string()]);
                    }
                }
            }
            if p.holds(ServiceKind::Devices) {
                args.extend([
                    "--failsafe-timeout-ms".into(),
                    rig.spec.failsafe.command_timeout_ms.to_string(),
                ]);
                if self.layout.transport() == BackendKind::Zenoh {
                    args.extend(["--link-peer".into(), PC_PROCESS.into()]);
                }
                if self.layout.real_devices() {
                    if let Some(h) = &rig.spec.hardware {
                        args.extend([
                            "--hal".into(),
                            "real".into(),
                            "--i2c".into(),
                            h.i2c_bus.display().to_string(),
                            "--pin-table".into(),
                            h.pin_table.display().to_string(),
                        ]);
                    }
                }
            }
        }
        ProcSpec {
            name: p.name.clone(),
            program: self.exe.clone(),
            args,
            env: Vec::new(),
            restart: p.restart,
            max_restarts: p.max_restarts,
            hosts: p
                .services
                .iter()
                .map(|s| s.kind.name().to_string())
                .collect(),
        }
    }

    /// The process of this side that the runner steps itself, on the clock's thread
    /// ([`Clock::run_lockstep_hosting`]), instead of starting it: the report's, when the
    /// layout is in lockstep, the process holds only emulated services the registry
    /// builds, nothing is to restart it, and no `kill_service` fault is aimed at it (the
    /// runner cannot kill itself). Its services are built as `sailbench node` builds
    /// them, so the run is the same; there is one process fewer to schedule per step, and
    /// over zenoh one link fewer to cross (they share the runner's session, the router).
    fn hosted(&self, setup: &EmulationSetup) -> Option<&'l Process> {
        if self.layout.clock() != ClockKind::Lockstep {
            return None;
        }
        let layout: &'l Layout = self.layout;
        layout.processes_of(self.side).find(|p| {
            p.holds(ServiceKind::Report)
                && p.restart == Restart::Never
                && p.services
                    .iter()
                    .all(|s| !s.is_real() && s.kind != ServiceKind::Devices)
                && !setup.faults.kills.iter().any(|k| p.holds(k.service))
        })
    }

    /// The services of the hosted process, on a bus handle of their own, built and ordered
    /// as `sailbench node` builds a process's services (with the recorder when the run is
    /// recorded).
    fn host(
        &self,
        runner: &Bus,
        p: &Process,
        kept: u32,
        setup: &EmulationSetup,
        plan: &RunPlan,
        env: &RunEnv<'_>,
    ) -> Result<(Bus, sailbench_rigs::Members), SailError> {
        let name = p.service_list().replace(',', "+");
        // On zenoh the runner's session is the rig's router: the services share it.
        let bus = match runner.kind() {
            BackendKind::Zenoh => runner.sharing_session(&name, kept)?,
            _ => Bus::open_keeping_local(&self.bus.own, &name, kept)?,
        };
        setup.faults.inject_losses(&bus, setup.seed)?;
        let opts = sailbench_rigs::registry::BuildOptions {
            failsafe_timeout_ns: None,
            report_dir: Some(self.dir.path().to_path_buf()),
            mcap: env.mcap.clone(),
            wall_clock_start_unix_ns: env.mcap.as_ref().and(env.wall_clock_start_unix_ns),
        };
        let kinds: Vec<ServiceKind> = p.services.iter().map(|s| s.kind).collect();
        // `hosted` admits no device service.
        let members =
            sailbench_rigs::registry::build_process(&bus, &kinds, setup, plan, &opts, |_| {
                Err(SailError::Setup(format!(
                    "process '{}': the runner does not host the device service",
                    p.name
                )))
            })?;
        Ok((bus, members))
    }

    /// The side's processes but the hosted one, each with the topics it keeps (`kept`, of
    /// [`Layout::kept_local`]), as the process driver's plan.
    fn plan(
        &self,
        run_file: &Path,
        kept: &BTreeMap<&str, u32>,
        env: &RunEnv<'_>,
        hosted: Option<&Process>,
    ) -> ProcessPlan {
        let children = self
            .layout
            .processes_of(self.side)
            .filter(|p| hosted.is_none_or(|h| h.name != p.name))
            .map(|p| {
                let kept = kept.get(p.name.as_str()).copied().unwrap_or(0);
                self.proc_spec(p, run_file, env, kept)
            })
            .collect();
        ProcessPlan {
            children,
            realtime: self.layout.clock() == ClockKind::Realtime,
            verbose: env.processes.verbose,
        }
    }

    /// The PC's side of one run: children, clock, kills, the record back.
    fn sail(
        self,
        setup: &EmulationSetup,
        plan: &RunPlan,
        env: &mut RunEnv<'_>,
    ) -> Result<Option<RunOutput>, SailError> {
        let run_file = self.dir.path().join("run.json");
        RunFile::new(setup, plan).write(&run_file)?;
        let realtime = self.layout.clock() == ClockKind::Realtime;
        let hosted = self.hosted(setup);
        let kept = self.layout.kept_local(setup)?;
        let children_plan = self.plan(&run_file, &kept, env, hosted);
        let bus = if self.layout.transport() == BackendKind::Zenoh {
            env.processes.runner_bus.get_or_open(&self.bus.own)?
        } else {
            Bus::open(&self.bus.own, PC_PROCESS)?
        };
        // The Pi's `rig up` builds its processes from this run's file: offered for the run.
        let remote = self.layout.processes.iter().any(|p| p.side != self.side);
        let _offer = if remote && self.layout.transport() == BackendKind::Zenoh {
            Some(bus.offer(RUN_OFFER, run_offer(&run_file)?)?)
        } else {
            None
        };
        let mut participants = self.layout.participants();
        if env.mcap.is_some() {
            // The report's process records the run too (`--mcap`).
            participants.push(ServiceKind::Recorder.name());
        }
        let mut clock = Clock::new(&bus, participants.len(), env.processes.timeout)?
            .with_names(participants.iter().copied());
        let retire = clock.retire_handle();
        let watcher = Node::new(&bus, "rig-watch")?;
        let mut events = watcher.subscriber(EVENTS)?;
        let mut boat_events = watcher.subscriber(BOAT_EVENTS)?;
        let links = if bus.kind() == BackendKind::Zenoh {
            Some(PeerWatch::new(
                bus.link_watch()?,
                self.layout,
                self.side,
                env.processes.verbose,
                !realtime,
            ))
        } else {
            None
        };
        let dt_ns = setup.physics.env.sim.dt_ns();
        let mut kills: Vec<(KillAt, bool)> =
            setup.faults.kills.iter().map(|k| (*k, false)).collect();
        let mut children = Children::start(children_plan)?;
        let mut local = match hosted {
            Some(p) => {
                let k = kept.get(p.name.as_str()).copied().unwrap_or(0);
                Some(self.host(&bus, p, k, setup, plan, env)?)
            }
            None => None,
        };
        if env.processes.verbose {
            if let Some(p) = hosted {
                println!("rig: '{}' runs in this process, with the clock", p.name);
            }
            for p in self
                .layout
                .processes_of(self.side)
                .filter(|p| hosted.is_none_or(|h| h.name != p.name))
            {
                println!(
                    "rig: started '{}' (pid {})",
                    p.name,
                    children.pid(&p.name).map_or("?".into(), |p| p.to_string())
                );
            }
        }
        // One hop a step when one process is left to tick and no fault retires it at a
        // given step (`Clock::run_lockstep_hosting`).
        let one_hop =
            hosted.is_some() && self.layout.processes.len() == 2 && setup.faults.kills.is_empty();
        let mut failure: Option<String> = None;
        let mut last_poll = Instant::now();
        let started = Instant::now();
        let stop = env.stop.clone();
        let verbose = env.processes.verbose;
        let layout = self.layout;
        let mut on_poll = env.on_poll.take();
        let mut loops_done = 0u32;
        let duration = env.duration;
        let steps = plan.max_steps(dt_ns);
        let check = |step: u64, sup: &mut Supervisor| -> Result<bool, sailbench_bus::BusError> {
            let mut done = false;
            // The boat's own events: its failsafe trips, nothing that ends or counts a run.
            while let Some(e) = boat_events.try_recv()? {
                if e.kind == EventKind::Failsafe.code() && verbose {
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
            while let Some(e) = events.try_recv()? {
                done |= e.kind == EventKind::RunDone.code();
                loops_done += u32::from(e.kind == EventKind::LoopDone.code());
            }
            let next_ns = (step + 1) * dt_ns;
            for (kill, fired) in kills.iter_mut().filter(|k| !k.1) {
                if next_ns >= kill.at_ns {
                    *fired = true;
                    if let Some(p) = layout.process_of(kill.service) {
                        for s in &p.services {
                            retire.retire(s.kind.name());
                        }
                        let _ = sup.kill(&p.name, libc::SIGKILL);
                        if verbose {
                            println!(
                                "rig: fault: killed '{}' at {} s",
                                p.name,
                                kill.at_ns as f64 * 1e-9
                            );
                        }
                    }
                }
            }
            if last_poll.elapsed() > Duration::from_millis(50) {
                last_poll = Instant::now();
                if let Some(f) = on_poll.as_mut() {
                    f(Progress {
                        now_ns: step * dt_ns,
                        loops_done,
                    });
                }
                if let Some(l) = &links {
                    // The run steps: every participant has joined, so each remote process
                    // has its token up, and from now on its loss fails the run.
                    l.stepping(&retire);
                    l.poll(&retire);
                    if let Some(lost) = l.lost() {
                        failure.get_or_insert(lost);
                    }
                }
                if failure.is_some() {
                    done = true;
                }
                if duration.is_some_and(|d| started.elapsed() >= d) {
                    done = true;
                }
            }
            let done = done || stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst));
            if let Some(l) = links.as_ref().filter(|_| done || step + 1 >= steps) {
                // The clock stops the run now: the other side's processes end with it.
                l.ended();
            }
            Ok(done)
        };
        let mut spec = RunSpec::new(dt_ns, steps);
        spec.timeout = env.processes.timeout;
        let stepping = if realtime {
            Stepping::Realtime
        } else {
            Stepping::Lockstep {
                hosted: local.as_mut().map(|(_, m)| (&mut m[..], one_hop)),
            }
        };
        let prefix = (self.bus.own.backend == BackendKind::Iceoryx2)
            .then_some(self.bus.own.iceoryx2.prefix.as_str());
        let result = children.step(&mut clock, &spec, stepping, links.as_ref(), prefix, check);
        let interrupted = stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst));
        let ending = Ending::of(result.is_ok(), interrupted, failure.is_some());
        let stopped = children.stop(ending);
        env.on_poll = on_poll;
        if let Some(f) = failure.or(stopped.failure) {
            return Err(SailError::Setup(f));
        }
        let report = result?;
        if interrupted {
            return Err(SailError::Setup(format!(
                "interrupted at {:.1} s (sim time)",
                (report.steps * dt_ns) as f64 * 1e-9
            )));
        }
        if !stopped.report.killed.is_empty() && env.processes.verbose {
            println!(
                "rig: did not stop by themselves: {}",
                stopped.report.killed.join(", ")
            );
        }
        if self.layout.service(ServiceKind::Report).is_none() {
            return Ok(None);
        }
        let mut out = read_outputs(self.dir.path())?;
        out.record.faults = setup.faults.kill_notes(report.steps * dt_ns);
        Ok(Some(out))
    }
}

/// The other side's processes as the runner sees them over zenoh: their liveliness tokens
/// (`sailbench_bus::link`), up and lost. A remote process has no child here for the
/// supervisor to watch: when it dies (or its link does), its token is all that goes, and in
/// lockstep the clock would wait for its services' answers until its timeout. Once the run
/// steps, a remote process whose last token goes is a lost peer: said at once, its services
/// retired (the clock stops waiting for them within the step) and, in lockstep, the run
/// fails naming it. Before the run steps a token that goes is no loss: it may be the last
/// run's process ending (a join that does not come is the join timeout's to name).
pub(crate) struct PeerWatch {
    links: sailbench_bus::link::LinkWatch,
    /// Peer processes whose coming and going is told (`verbose`): the other side's and the
    /// runner.
    peers: Vec<String>,
    /// The other side's processes, by bus process name, with their services.
    remote: Vec<(String, Vec<&'static str>)>,
    verbose: bool,
    fail_on_loss: bool,
    state: std::sync::Mutex<PeerState>,
}

#[derive(Default)]
struct PeerState {
    /// Live tokens (zenoh session ids) per process.
    live: BTreeMap<String, std::collections::BTreeSet<String>>,
    stepping: bool,
    /// The run's steps are over: its processes end with it.
    ended: bool,
    /// The first loss, worded as the run's failure.
    lost: Option<String>,
}

impl PeerWatch {
    /// A watch on `links` for the runner of `side` of `layout`; `fail_on_loss` for a
    /// lockstep run (a real-time run goes on, the boat's failsafe takes over). Not in real
    /// time: there the run steps before every process of the other side has its token up
    /// (its clock waits for no one to join), so "stepping" is no proof of a peer's arrival.
    pub(crate) fn new(
        links: sailbench_bus::link::LinkWatch,
        layout: &Layout,
        side: Side,
        verbose: bool,
        fail_on_loss: bool,
    ) -> Self {
        let remote = layout
            .processes
            .iter()
            .filter(|p| p.side != side)
            .map(|p| {
                let names = p.services.iter().map(|s| s.kind.name()).collect();
                (p.service_list().replace(',', "+"), names)
            })
            .collect();
        Self {
            links,
            peers: layout_peers(layout, side),
            remote,
            verbose,
            fail_on_loss,
            state: std::sync::Mutex::new(PeerState::default()),
        }
    }

    fn state(&self) -> std::sync::MutexGuard<'_, PeerState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The run steps: from now on a remote process whose last live token goes is lost.
    ///
    /// A remote process with no token seen yet is not lost here: its services have just
    /// answered the join, so it is alive, and its token is still on its way (zenoh delivers
    /// liveliness apart from the data; in a campaign the new run's process comes up as the
    /// last run's goes, and a PC that took the late token for a loss failed good runs).
    /// Should it die before its token arrives, the clock's step timeout names it.
    pub(crate) fn stepping(&self, retire: &Retire) {
        self.poll(retire);
        let mut st = self.state();
        if st.stepping || st.ended {
            return;
        }
        st.stepping = true;
        if self.verbose {
            println!("rig: every participant joined, the run steps");
        }
    }

    /// The run's steps are over: a token that goes from now on is a process ending with
    /// the run.
    pub(crate) fn ended(&self) {
        let mut st = self.state();
        st.stepping = false;
        st.ended = true;
    }

    /// Takes the pending link events: prints them, and retires the services of a remote
    /// process that is lost.
    pub(crate) fn poll(&self, retire: &Retire) {
        while let Some(ev) = self.links.try_next() {
            let mut st = self.state();
            match ev {
                LinkEvent::Up { process, zid } => {
                    if self.verbose && self.peers.contains(&process) {
                        println!("rig: peer '{process}' up ({zid})");
                    }
                    st.live.entry(process).or_default().insert(zid);
                }
                LinkEvent::Down { process, zid } => {
                    let left = st.live.get_mut(&process).map(|z| {
                        z.remove(&zid);
                        z.len()
                    });
                    let remote = self.remote.iter().any(|(p, _)| *p == process);
                    if remote && left.unwrap_or(0) == 0 && st.stepping {
                        self.lose(&mut st, &process, &zid, retire);
                    } else if self.verbose && self.peers.contains(&process) {
                        println!("rig: lost peer '{process}' ({zid})");
                    }
                }
            }
        }
    }

    fn lose(&self, st: &mut PeerState, process: &str, zid: &str, retire: &Retire) {
        println!("rig: lost peer '{process}' ({zid})");
        let Some((_, services)) = self.remote.iter().find(|(p, _)| p == process) else {
            return;
        };
        if !self.fail_on_loss {
            return;
        }
        for s in services {
            retire.retire(s);
        }
        st.lost.get_or_insert_with(|| {
            format!(
                "lost peer '{process}' (services {}): its process ended or the link to it \
                 was lost",
                services.join(", ")
            )
        });
    }

    /// The run's failure, once a remote process is lost (lockstep).
    pub(crate) fn lost(&self) -> Option<String> {
        self.state().lost.clone()
    }
}

/// The record and series a report left in `dir`.
fn read_outputs(dir: &Path) -> Result<RunOutput, SailError> {
    let path = dir.join(RECORD_FILE);
    let text = sailbench_params::read_text(&path)
        .map_err(|e| SailError::Setup(format!("no run record at {}: {e}", path.display())))?;
    let record: RunRecord = serde_json::from_str(&text)
        .map_err(|e| SailError::Setup(format!("{}: not a run record: {e}", path.display())))?;
    let spath = dir.join(SERIES_FILE);
    // A series grows with the run (a row of some 300 bytes per kept step).
    let series: Vec<SeriesRow> = match sailbench_params::read_text_up_to(&spath, 256 << 20) {
        Ok(t) => serde_json::from_str(&t)
            .map_err(|e| SailError::Setup(format!("{}: not a series: {e}", spath.display())))?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => {
            return Err(SailError::Setup(format!(
                "{}: cannot read the series: {e}",
                spath.display()
            )))
        }
    };
    Ok(RunOutput {
        record,
        series,
        published: None,
    })
}

/// The side's bus configs: this process's (router or client) and the children's file.
fn side_bus(
    layout: &Layout,
    side: Side,
    env: &RunEnv<'_>,
    dir: &Path,
) -> Result<SideBus, SailError> {
    let rig = &layout.rig;
    let mut own = BusConfig {
        rig: env
            .processes
            .bus_rig
            .clone()
            .unwrap_or_else(|| rig.bus_rig().to_string()),
        backend: layout.transport(),
        ..BusConfig::default()
    };
    let mut child = own.clone();
    match layout.transport() {
        BackendKind::Iceoryx2 => {
            // The prefix as given, so that `sailbench echo` or a STAr feed on the same
            // prefix sees the run.
            if let Some(p) = &env.processes.iox_prefix {
                own.iceoryx2.prefix = p.clone();
            }
            own.iceoryx2.root_path = env.processes.iox_root.clone();
            child = own.clone();
        }
        BackendKind::Zenoh => {
            let z = rig.spec.zenoh.as_ref().ok_or_else(|| {
                SailError::Setup(format!(
                    "{}: a zenoh rig without [zenoh]",
                    rig.file.display()
                ))
            })?;
            let mut z = z.clone();
            if let Some(ep) = &env.processes.endpoint {
                z.endpoint = ep.clone();
            }
            let certs = env
                .processes
                .certs
                .clone()
                .or_else(|| z.tls.as_ref().map(|t| t.certs_dir.clone()));
            let router = z.topology == "router";
            let connect_ms = env.processes.timeout.as_millis() as u64;
            let ident = side.name();
            let child_z = dir.join(format!("{ident}-zenoh.json5"));
            write(
                &child_z,
                &sailbench_rigs::zenoh_config::session_json5(
                    &z,
                    certs.as_deref(),
                    ident,
                    None,
                    connect_ms,
                )?,
            )?;
            child.zenoh.config_file = Some(child_z.clone());
            child.zenoh.mode = if router {
                ZenohMode::Client
            } else {
                ZenohMode::Peer
            };
            child.zenoh.connect = vec![z.endpoint.clone()];
            if side == Side::Pc {
                let own_z = dir.join("router-zenoh.json5");
                let acl = match &z.acl {
                    Some(acl) => {
                        Some(sailbench_rigs::acl::AccessRules::of(layout, acl, &own.rig)?.json5())
                    }
                    None => None,
                };
                let who = if router { "router" } else { "pc" };
                write(
                    &own_z,
                    &sailbench_rigs::zenoh_config::session_json5(
                        &z,
                        certs.as_deref(),
                        who,
                        acl,
                        connect_ms,
                    )?,
                )?;
                own.zenoh.config_file = Some(own_z);
                own.zenoh.mode = if router {
                    ZenohMode::Router
                } else {
                    ZenohMode::Peer
                };
                own.zenoh.listen = vec![z.endpoint.clone()];
            } else {
                own.zenoh.mode = ZenohMode::Client;
                own.zenoh.config_file = Some(child_z);
                own.zenoh.connect = vec![z.endpoint.clone()];
            }
        }
        BackendKind::InProcess => {
            return Err(SailError::Setup(
                "an in-process rig has no processes".into(),
            ))
        }
    }
    own.validate()?;
    child.validate()?;
    let child_file = dir.join("bus.toml");
    let text = toml::to_string(&child)
        .map_err(|e| SailError::Setup(format!("cannot encode the bus config: {e}")))?;
    write(&child_file, &text)?;
    Ok(SideBus { own, child_file })
}

fn write(path: &Path, text: &str) -> Result<(), SailError> {
    std::fs::write(path, text)
        .map_err(|e| SailError::Setup(format!("cannot write {}: {e}", path.display())))
}

/// The offer of a run: a line with a nonce unique to this run, then the run file.
fn run_offer(run_file: &Path) -> Result<Vec<u8>, SailError> {
    static RUNS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = RUNS.fetch_add(1, Ordering::Relaxed);
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let mut bytes = format!("{}-{n}-{t}\n", std::process::id()).into_bytes();
    bytes.extend(
        sailbench_params::read_bytes(run_file)
            .map_err(|e| SailError::Setup(format!("cannot read {}: {e}", run_file.display())))?,
    );
    Ok(bytes)
}

/// The other side of a two-machine rig, without the clock: what the Pi's `rig up` runs.
/// It serves run after run: it fetches the run the PC's runner offers (its run file), starts
/// the side's processes on it, supervises them (restart per policy on real-time rigs) until
/// they end with the run, and waits for the next, until `env.stop` or a failure (named).
pub fn serve_side(layout: &Layout, side: Side, env: &mut RunEnv<'_>) -> Result<(), SailError> {
    if layout.transport() != BackendKind::Zenoh {
        return Err(SailError::Setup(format!(
            "{}: only a zenoh rig has a side of its own to serve",
            layout.rig.file.display()
        )));
    }
    let run = ProcessRun::new(layout, side, env)?;
    let run_file = run.dir.path().join("run.json");
    let bus = Bus::open(&run.bus.own, PI_PROCESS)?;
    let peers = layout_peers(layout, side);
    let links = bus.link_watch_of(&peers.iter().map(String::as_str).collect::<Vec<_>>())?;
    let stopped = |env: &RunEnv<'_>| env.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst));
    let watch_links = || {
        while let Some(ev) = links.try_next() {
            match ev {
                LinkEvent::Up { process, zid } if peers.contains(&process) => {
                    println!("rig: peer '{process}' up ({zid})")
                }
                LinkEvent::Down { process, zid } if peers.contains(&process) => {
                    println!("rig: lost peer '{process}' ({zid})")
                }
                _ => {}
            }
        }
    };
    let mut last: Option<Vec<u8>> = None;
    let mut served = 0u32;
    println!("rig: waiting for the PC's runs");
    while !stopped(env) {
        watch_links();
        if let Some(f) = env.on_poll.as_mut() {
            f(Progress::default());
        }
        let offered = bus.fetch(RUN_OFFER, Duration::from_millis(500))?;
        let Some(bytes) = offered else {
            std::thread::sleep(Duration::from_millis(100));
            continue;
        };
        let Some(cut) = bytes.iter().position(|b| *b == b'\n') else {
            return Err(SailError::Setup(
                "the PC's run offer has no nonce line".into(),
            ));
        };
        let (nonce, body) = (bytes[..cut].to_vec(), &bytes[cut + 1..]);
        if last.as_ref() == Some(&nonce) {
            std::thread::sleep(Duration::from_millis(100));
            continue;
        }
        std::fs::write(&run_file, body)
            .map_err(|e| SailError::Setup(format!("cannot write {}: {e}", run_file.display())))?;
        // The processes read it again; this names a damaged offer before anything starts.
        let (setup, _) = RunFile::read(&run_file)?;
        served += 1;
        println!("rig: run {served} from the PC");
        let kept = layout.kept_local(&setup)?;
        // The Pi side says every start, exit and restart: nothing else reports them there.
        let mut children_plan = run.plan(&run_file, &kept, env, None);
        children_plan.verbose = true;
        let mut children = Children::start(children_plan)?;
        for p in layout.processes_of(side) {
            println!(
                "rig: started '{}' (pid {})",
                p.name,
                children.pid(&p.name).map_or("?".into(), |p| p.to_string())
            );
        }
        // No clock on this side: the children end with the PC's run (its stop tick).
        while !children.poll() && children.supervisor().running() > 0 && !stopped(env) {
            watch_links();
            if let Some(f) = env.on_poll.as_mut() {
                f(Progress::default());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let failure = children.stop(Ending::Cut).failure;
        if let Some(f) = failure {
            return Err(SailError::Setup(f));
        }
        last = Some(nonce);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_file_gives_back_the_setup_bit_for_bit() {
        let mut setup = EmulationSetup::generated(40.0, 7).expect("setup");
        setup.faults.kills.push(KillAt {
            service: ServiceKind::Sail,
            at_ns: 3_000_000_000,
        });
        setup.faults.gusts.push(sailbench_physics::GustEvent {
            start_s: 1.25,
            duration_s: 0.1 + 0.2,
            speed_delta_m_s: 1.0 / 3.0,
            direction_delta_deg: -7.5,
        });
        let plan = RunPlan::new(2, 123.456);
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("run.json");
        RunFile::new(&setup, &plan).write(&path).expect("write");
        let (back, plan2) = RunFile::read(&path).expect("read");
        assert_eq!(plan2, plan);
        assert_eq!(back.physics, setup.physics);
        assert_eq!(back.faults, setup.faults);
        assert_eq!(back.boat.controller, setup.boat.controller);
        assert_eq!(
            back.boat.sail.map().grid(sailbench_control::Tack::Left),
            setup.boat.sail.map().grid(sailbench_control::Tack::Left)
        );
        assert_eq!(
            back.boat.sail.map().grid(sailbench_control::Tack::Right),
            setup.boat.sail.map().grid(sailbench_control::Tack::Right)
        );
        assert_eq!(back.seed, 7);
    }

    #[test]
    fn a_damaged_run_file_is_a_clear_error() {
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("run.json");
        let setup = EmulationSetup::generated(40.0, 1).expect("setup");
        RunFile::new(&setup, &RunPlan::new(1, 10.0))
            .write(&path)
            .expect("write");
        let text = std::fs::read_to_string(&path).expect("read");
        std::fs::write(&path, &text[..text.len() / 2]).expect("cut");
        let e = RunFile::read(&path).expect_err("cut").to_string();
        assert!(
            e.contains("run.json") && e.contains("not a run file"),
            "{e}"
        );
        let e = RunFile::read(Path::new("/dev/zero"))
            .expect_err("device")
            .to_string();
        assert!(e.contains("regular run file"), "{e}");
        std::fs::write(&path, text.replace("\"seed\":1", "\"seed\":1,\"extra\":2")).expect("write");
        let e = RunFile::read(&path).expect_err("unknown key").to_string();
        assert!(e.contains("extra"), "{e}");
    }

    #[test]
    fn a_rig_that_cannot_sail_a_run_is_refused_before_anything_starts() {
        let text =
            "name = \"thin\"\n[services.physics]\nside = \"pc\"\ntransport = \"in-process\"\n";
        let rig =
            sailbench_rigs::rig::Rig::parse(text, Path::new("thin.toml")).expect("valid file");
        let setup = EmulationSetup::generated(40.0, 1).expect("setup");
        let e = sail_run(
            &Layout::of(rig),
            &setup,
            &RunPlan::new(1, 1.0),
            &mut RunEnv::default(),
        )
        .expect_err("refused")
        .to_string();
        assert!(e.contains("thin.toml") && e.contains("course"), "{e}");
    }
}
