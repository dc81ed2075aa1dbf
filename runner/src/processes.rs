//! The process driver: a run's children under the supervisor, stepped by this process's
//! clock. Every process run goes through it, a rig layout's (`run::ProcessRun`) and the
//! demo exchange's ([`crate::demo`]), so the order is written once: start the children
//! ([`Children::start`]), step the clock ([`Children::step`]: lockstep, with or without
//! services hosted on the clock's thread, or real time) while a watcher thread retires the
//! services of every child that dies and the supervisor is polled for crashes, then stop the
//! children with a grace that fits how the run ended ([`Children::stop`]).
//!
//! This module waits on the wall clock (processes, polls): it is the bench's runner, not a
//! service, so it may read the time.
#![allow(clippy::disallowed_methods)]

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use sailbench_bus::lockstep::{Clock, ClockReport, Retire, RunError, RunSpec};
use sailbench_bus::{BusError, Node, Service};
use sailbench_rigs::SailError;
use sailbench_supervisor::{Event, ExitWatch, ProcSpec, StopReport, Supervisor};

use crate::run::PeerWatch;

/// How often the driver polls the supervisor between steps.
const POLL_EVERY: Duration = Duration::from_millis(50);

/// The children of one run: what the process driver starts.
#[derive(Debug, Clone)]
pub struct ProcessPlan {
    /// One entry per child; its [`ProcSpec::hosts`] are the clock names of the services it
    /// steps (retired when it dies, so the clock stops waiting for them).
    pub children: Vec<ProcSpec>,
    /// Real time: children restart per their policy (a lockstep run restarts none).
    pub realtime: bool,
    /// Say every start, exit and restart (crashes are always said).
    pub verbose: bool,
}

/// Services this process steps on the clock's thread.
pub type Hosted<'a> = &'a mut [(Node, Box<dyn Service>)];

/// How the clock steps the children.
pub enum Stepping<'a> {
    /// Lockstep; `hosted`: services this process steps on the clock's thread, and whether
    /// a step is one hop (`Clock::run_lockstep_hosting`).
    Lockstep {
        /// The hosted services and the one-hop flag.
        hosted: Option<(Hosted<'a>, bool)>,
    },
    /// At the wall-clock rate.
    Realtime,
}

impl std::fmt::Debug for Stepping<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Lockstep { hosted } => f
                .debug_struct("Lockstep")
                .field(
                    "hosted",
                    &hosted.as_ref().map(|(m, one_hop)| (m.len(), one_hop)),
                )
                .finish(),
            Self::Realtime => f.write_str("Realtime"),
        }
    }
}

/// What [`Children::stop`] found.
#[derive(Debug)]
pub struct Stopped {
    /// The first failure: a crash, a restart budget spent, a poll error (named).
    pub failure: Option<String>,
    /// How each child ended.
    pub report: StopReport,
}

/// How a run ended, which sets how long [`Children::stop`] lets the children finish by
/// themselves before they are told to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// The run sailed to its end: 10 s, for the children to write what they record.
    Finished,
    /// The run was cut short: the clock gave up (2 s, so that the participant it waited for
    /// can say what it was waiting for), or a signal stopped a run that was going well, or
    /// the Pi side's run ended.
    Cut,
    /// A child failed, or a failing run was interrupted: none.
    Failed,
}

impl Ending {
    /// The ending of a run whose clock returned `clean`, stopped by a signal or not
    /// (`interrupted`), with a child's failure seen (`failed`) or not.
    pub fn of(clean: bool, interrupted: bool, failed: bool) -> Self {
        match (clean, interrupted, failed) {
            (_, _, true) | (false, true, _) => Self::Failed,
            (true, false, false) => Self::Finished,
            _ => Self::Cut,
        }
    }

    fn grace(self) -> Duration {
        match self {
            Self::Finished => Duration::from_secs(10),
            Self::Cut => Duration::from_secs(2),
            Self::Failed => Duration::ZERO,
        }
    }
}

/// A run's children, started.
pub struct Children {
    sup: Supervisor,
    /// Per child, the clock names of its services.
    hosts: Vec<(String, Vec<String>)>,
    verbose: bool,
    failure: Option<String>,
}

impl std::fmt::Debug for Children {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Children")
            .field("hosts", &self.hosts)
            .finish_non_exhaustive()
    }
}

impl Children {
    /// Starts every child of `plan`. Start them after the clock is made (its subscriptions
    /// are up before any child sends), from a thread that outlives them (the supervisor's
    /// parent-death signal follows the thread).
    pub fn start(plan: ProcessPlan) -> Result<Self, SailError> {
        let setup = |e: sailbench_supervisor::SupervisorError| SailError::Setup(e.to_string());
        let mut sup = Supervisor::new(plan.realtime);
        let hosts = plan
            .children
            .iter()
            .map(|c| (c.name.clone(), c.hosts.clone()))
            .collect();
        for c in plan.children {
            sup.add(c).map_err(setup)?;
        }
        sup.start_all().map_err(setup)?;
        Ok(Self {
            sup,
            hosts,
            verbose: plan.verbose,
            failure: None,
        })
    }

    /// The supervisor, for what a caller does between steps (kill a child on a fault) or
    /// instead of a clock (the Pi side waits for its children to end with the run).
    pub fn supervisor(&mut self) -> &mut Supervisor {
        &mut self.sup
    }

    /// The pid of child `name`, if it runs.
    pub fn pid(&self, name: &str) -> Option<u32> {
        self.sup.pid(name)
    }

    /// Polls the supervisor: says what it saw, keeps its first failure. True once failed.
    pub fn poll(&mut self) -> bool {
        match self.sup.poll() {
            Ok(evs) => report_events(&self.sup, evs, self.verbose),
            Err(e) => {
                self.failure.get_or_insert_with(|| e.to_string());
            }
        }
        if let Some(f) = self.sup.failed() {
            self.failure.get_or_insert_with(|| f.to_string());
        }
        self.failure.is_some()
    }

    /// Steps `clock` through `spec` with `stepping`. After every step `check(step,
    /// supervisor)` says whether the run is done; every [`POLL_EVERY`] the supervisor is
    /// polled, and a failure ends the run. In lockstep a watcher thread retires the
    /// services of every child that dies (and of every remote process `links` sees lost),
    /// so the step ends without them and the next poll names the crash, instead of the
    /// clock waiting for them until its timeout; on iceoryx2 prefix `iox_prefix` it removes
    /// the shared memory a killed child left unfinished.
    pub(crate) fn step(
        &mut self,
        clock: &mut Clock,
        spec: &RunSpec,
        stepping: Stepping<'_>,
        links: Option<&PeerWatch>,
        iox_prefix: Option<&str>,
        mut check: impl FnMut(u64, &mut Supervisor) -> Result<bool, BusError>,
    ) -> Result<ClockReport, RunError> {
        let retire = clock.retire_handle();
        let watch = self.sup.exit_watch();
        let hosts = self.hosts.clone();
        let mut last_poll = Instant::now();
        let mut done = |step: u64| -> Result<bool, BusError> {
            let mut done = check(step, &mut self.sup)?;
            if last_poll.elapsed() > POLL_EVERY {
                last_poll = Instant::now();
                done |= self.poll();
            }
            Ok(done)
        };
        match stepping {
            Stepping::Realtime => clock.run_realtime_until(spec, done).map_err(RunError::from),
            Stepping::Lockstep { hosted } => {
                let ran = AtomicBool::new(true);
                std::thread::scope(|scope| {
                    let watcher = scope.spawn(|| {
                        retire_the_dead(&watch, &hosts, &retire, links, iox_prefix, &ran)
                    });
                    let result = match hosted {
                        Some((members, one_hop)) => {
                            clock.run_lockstep_hosting(spec, members, one_hop, &mut done)
                        }
                        None => clock
                            .run_lockstep_until(spec, &mut done)
                            .map_err(RunError::from),
                    };
                    ran.store(false, Ordering::SeqCst);
                    watcher.thread().unpark();
                    result
                })
            }
        }
    }

    /// Stops the children, with the grace `ending` gives them (see [`Ending`]). After a clean
    /// end they stop by themselves (the clock's stop tick), and so after a signal that stopped
    /// the clock: ending by themselves they drop their buses, and iceoryx2 removes their
    /// shared memory and files (which a SIGTERM would leave behind). After a failure this
    /// driver saw they are told to at once, whatever `ending` says. A child that died while
    /// the clock waited is named before the clock's own error.
    pub fn stop(mut self, ending: Ending) -> Stopped {
        self.poll();
        let grace = if self.failure.is_some() {
            Duration::ZERO
        } else {
            ending.grace()
        };
        let report = self.sup.stop_all(grace);
        let failure = self
            .failure
            .take()
            .or_else(|| self.sup.failed().map(str::to_string));
        Stopped { failure, report }
    }
}

/// Until `ran` goes false: retires the services of every watched process that has ended,
/// and of every remote process `links` sees lost, and, on iceoryx2 prefix `iox_prefix`,
/// removes the shared memory it left unfinished.
fn retire_the_dead(
    watch: &ExitWatch,
    hosts: &[(String, Vec<String>)],
    retire: &Retire,
    links: Option<&PeerWatch>,
    iox_prefix: Option<&str>,
    ran: &AtomicBool,
) {
    let mut retired: Vec<String> = Vec::new();
    while ran.load(Ordering::SeqCst) {
        if let Some(l) = links {
            l.poll(retire);
        }
        let mut died = false;
        for name in watch.ended() {
            if retired.iter().any(|r| r == name) {
                continue;
            }
            retired.push(name.to_string());
            died = true;
            for (_, services) in hosts.iter().filter(|(p, _)| p == name) {
                for s in services {
                    retire.retire(s);
                }
            }
        }
        // A process killed while it made a segment leaves it unsized, and every live
        // process that connects to it waits for it for ever (`unfinished`): after the
        // retirements, so that the clock stops waiting for the dead first.
        if let Some(prefix) = iox_prefix.filter(|_| died) {
            sailbench_bus::unfinished::remove_unfinished_segments(prefix);
        }
        // Woken at once when the run ends (`ran` cleared, then unparked): the run's scope
        // waits for this thread, and a plain sleep held every run's end up to 10 ms.
        std::thread::park_timeout(Duration::from_millis(10));
    }
}

/// Prints what the supervisor saw: a crash always (with its restart, if any), the rest
/// with `verbose`.
pub(crate) fn report_events(sup: &Supervisor, events: Vec<Event>, verbose: bool) {
    for ev in events {
        match ev {
            Event::Crashed {
                name,
                how,
                restart: Some((n, max)),
            } if verbose => println!(
                "rig: {}; restart {n} of {max}",
                sup.crash_words(&name, &how)
            ),
            Event::Crashed {
                name,
                how,
                restart: None,
            } => println!("rig: {}", sup.crash_words(&name, &how)),
            Event::Exited { name, .. } if verbose => println!("rig: '{name}' finished"),
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_bus::{BackendKind, Bus, BusConfig};

    fn shell(name: &str, script: &str) -> ProcSpec {
        ProcSpec {
            args: vec!["-c".into(), script.into()],
            hosts: vec![name.to_string()],
            ..ProcSpec::new(name, "/bin/sh")
        }
    }

    fn iox_bus(tag: &str) -> (tempfile::TempDir, Bus) {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut cfg = BusConfig {
            backend: BackendKind::Iceoryx2,
            ..BusConfig::default()
        };
        cfg.iceoryx2.prefix = format!("drv_{tag}_{}_", std::process::id());
        cfg.iceoryx2.root_path = Some(dir.path().to_path_buf());
        let bus = Bus::open(&cfg, "clock").expect("bus");
        (dir, bus)
    }

    #[test]
    fn a_child_that_dies_before_joining_is_named_and_the_run_fails() {
        let (_dir, bus) = iox_bus("die");
        let mut clock = Clock::new(&bus, 1, Duration::from_secs(5))
            .expect("clock")
            .with_names(["lost"]);
        let mut children = Children::start(ProcessPlan {
            children: vec![shell("lost", "exit 3")],
            realtime: false,
            verbose: false,
        })
        .expect("start");
        let r = children.step(
            &mut clock,
            &RunSpec::new(20_000_000, 10),
            Stepping::Lockstep { hosted: None },
            None,
            None,
            |_, _| Ok(false),
        );
        let stopped = children.stop(Ending::of(r.is_ok(), false, false));
        let failure = stopped.failure.expect("a failure");
        assert!(failure.contains("'lost'"), "{failure}");
    }

    #[test]
    fn children_that_end_by_themselves_in_the_grace_leave_no_failure() {
        let children = Children::start(ProcessPlan {
            children: vec![shell("a", "sleep 0.2"), shell("b", "sleep 0.2")],
            realtime: false,
            verbose: false,
        })
        .expect("start");
        // A clean end: the grace is long enough for both to end by themselves.
        let stopped = children.stop(Ending::Finished);
        assert_eq!(stopped.failure, None);
        assert_eq!(stopped.report.ended_by_themselves, ["a", "b"]);
        assert!(stopped.report.terminated.is_empty() && stopped.report.killed.is_empty());
    }

    #[test]
    fn after_a_failure_the_children_are_stopped_at_once() {
        let children = Children::start(ProcessPlan {
            children: vec![shell("slow", "sleep 30")],
            realtime: false,
            verbose: false,
        })
        .expect("start");
        let stopped = children.stop(Ending::Failed);
        assert!(stopped.report.ended_by_themselves.is_empty());
        assert_eq!(stopped.report.terminated, ["slow"]);
    }
}
