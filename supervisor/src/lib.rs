//! A supervisor of named child processes: start them, watch them end, restart them per
//! policy, inject faults, and stop them in order (SIGTERM first, SIGKILL after a bounded
//! wait). It knows nothing of what the children are: each is an executable with arguments
//! and environment ([`ProcSpec`]).
//!
//! # How children are tied to the supervisor
//!
//! Each child is started with two settings, because neither covers every case alone:
//!
//! - **Its own process group** (`setpgid(0, 0)`, the child is the group leader). Every signal
//!   the supervisor sends goes to the whole group (`kill(-pgid, sig)`), so the processes a
//!   service starts itself (a shell's commands, a helper) end with it. When a child's main
//!   process ends, whatever is left of its group is killed before the child is reaped (while
//!   the zombie still holds the group id, so the id cannot name another group): a service's
//!   process group does not outlive its main process. A group of its own also takes the child
//!   out of the terminal's foreground group: Ctrl-C reaches the supervisor only, which then
//!   stops the children in order instead of all of them being interrupted at once.
//! - **`PR_SET_PDEATHSIG(SIGKILL)`** (Linux). Process groups only help while the supervisor
//!   runs to send the signals; when it is SIGKILLed, crashes, or aborts, no destructor runs.
//!   The kernel then SIGKILLs each child itself. After asking for the signal, the child
//!   checks that its parent is still the supervisor: when the supervisor died between the
//!   fork and that request the signal would never come, and the child gives up instead of
//!   running unsupervised.
//!
//! Limits of the two: the parent-death signal reaches the direct child only. When the
//! supervisor is SIGKILLed, grandchildren survive unless the child ends them (or asks for
//! its own parent-death signal). A process that moves itself to another group or session
//! (`setsid`) leaves the group signals. The parent-death setting is cleared when a child
//! executes a set-user-ID or set-group-ID program or one with file capabilities.
//!
//! # The thread that starts a child must outlive it
//!
//! The parent-death signal fires when the *thread* that forked the child ends, not the
//! process. Every thread that starts children — [`Supervisor::start`],
//! [`Supervisor::start_all`], and [`Supervisor::poll`] when it restarts one — must stay
//! alive for as long as those children should run. Use a supervisor from one long-lived
//! thread (for example the main thread); never from a pool whose threads come and go (such
//! as an async runtime's blocking pool), or children are SIGKILLed when their thread is
//! retired.
//!
//! # Waiting
//!
//! Nothing blocks without a bound: [`Supervisor::poll`] reaps without waiting, and
//! [`Supervisor::stop_all`] and the [`Drop`] of the supervisor wait in short sleeps up to
//! fixed limits. Children are waited for by their own pids only, so other children
//! of the process are left alone; a program that sets SIGCHLD to SIG_IGN, or reaps with
//! `waitpid(-1)` elsewhere, takes the exit statuses away and gets
//! [`SupervisorError::Wait`].
//!
//! Children read from `/dev/null` and inherit the supervisor's stdout, stderr and
//! environment (plus [`ProcSpec::env`]). This module is Linux-only (`prctl`).

use std::io::{self, ErrorKind};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How long [`Supervisor::stop_all`] waits after SIGTERM before it sends SIGKILL, unless
/// [`Supervisor::with_term_wait`] says otherwise.
pub const DEFAULT_TERM_WAIT: Duration = Duration::from_secs(3);

/// How long the supervisor waits for SIGKILLed children to be reaped. Only a process stuck in
/// the kernel (uninterruptible sleep) takes longer.
const KILL_WAIT: Duration = Duration::from_secs(2);

/// The longest sleep between two looks at the children while waiting.
const POLL_INTERVAL: Duration = Duration::from_millis(20);

/// The first sleep of a wait; each next one doubles, up to [`POLL_INTERVAL`]. A child told
/// to stop (the clock's stop tick) ends a few milliseconds later: with a flat 20 ms the
/// runner could sleep up to 20 ms past that at the end of every run, of a two-process run's
/// 170 ms (BENCHMARKS.md).
const FIRST_POLL: Duration = Duration::from_micros(500);

/// What happens when a child ends with a failure (`restart` in a rig file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Restart {
    /// Report it; the failure stops the side.
    #[default]
    Never,
    /// Start it again, at most [`ProcSpec::max_restarts`] times (when the supervisor allows
    /// restarts at all).
    OnFailure,
}

/// One child process to supervise.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProcSpec {
    /// The service's name: unique in a supervisor, used in events and messages.
    pub name: String,
    /// The executable. As with [`Command::new`], a bare name is looked up in `PATH`.
    pub program: PathBuf,
    /// The arguments.
    pub args: Vec<String>,
    /// Environment variables set in addition to the supervisor's own.
    pub env: Vec<(String, String)>,
    /// What happens when it fails.
    pub restart: Restart,
    /// Most restarts with [`Restart::OnFailure`], over the supervisor's life.
    pub max_restarts: u32,
    /// The services the process hosts, named when it crashes (none: only its name).
    pub hosts: Vec<String>,
}

impl ProcSpec {
    /// A child running `program` without arguments or extra environment, never restarted.
    pub fn new(name: impl Into<String>, program: impl Into<PathBuf>) -> Self {
        Self {
            name: name.into(),
            program: program.into(),
            args: Vec::new(),
            env: Vec::new(),
            restart: Restart::Never,
            max_restarts: 0,
            hosts: Vec::new(),
        }
    }
}

/// What [`Supervisor::poll`] saw happen to a child.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Event {
    /// The child ended with success.
    Exited {
        /// The service.
        name: String,
        /// Its exit status.
        status: ExitStatus,
    },
    /// The child ended with a failure (not one asked for with [`Supervisor::kill`]).
    Crashed {
        /// The service.
        name: String,
        /// How it ended, as [`describe`] words it.
        how: String,
        /// `Some((n, max))` when it was started again: restart `n` of at most `max`. `None`
        /// when it was not: the failure is then [`Supervisor::failed`] (if it was the first).
        restart: Option<(u32, u32)>,
    },
    /// The child ended after [`Supervisor::kill`]: a fault asked for, neither restarted nor a
    /// failure.
    Killed {
        /// The service.
        name: String,
        /// How it ended, as [`describe`] words it.
        how: String,
    },
}

impl Event {
    /// The service the event is about.
    pub fn name(&self) -> &str {
        match self {
            Event::Exited { name, .. }
            | Event::Crashed { name, .. }
            | Event::Killed { name, .. } => name,
        }
    }
}

/// How [`Supervisor::stop_all`] went: the services that were running when it was called, by
/// how they ended.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct StopReport {
    /// Ended by themselves within the grace period.
    pub ended_by_themselves: Vec<String>,
    /// Of those, the ones that ended with a failure (not counting an end asked for with
    /// [`Supervisor::kill`]), worded as [`Supervisor::failed`]
    /// (`process 'NAME' crashed (exit status 3)`). Stopping does not make them a failure of
    /// the side; the caller decides.
    pub crashed: Vec<String>,
    /// Ended after SIGTERM.
    pub terminated: Vec<String>,
    /// Did not end within the wait after SIGTERM, and were SIGKILLed.
    pub killed: Vec<String>,
    /// Not reaped even after SIGKILL within a bounded wait (stuck in the kernel). They still
    /// count as running; the supervisor's [`Drop`] tries once more.
    pub still_running: Vec<String>,
}

/// What can go wrong; each error names the service.
#[derive(Debug, thiserror::Error)]
pub enum SupervisorError {
    /// The child process could not be started.
    #[error("cannot start service '{name}' (program {program}): {source}")]
    Spawn {
        /// The service.
        name: String,
        /// The executable it runs.
        program: PathBuf,
        /// Why not.
        source: io::Error,
    },
    /// [`Supervisor::add`] with a name already there.
    #[error("service '{0}' is added twice")]
    DuplicateName(String),
    /// No service has this name.
    #[error("no service named '{0}'")]
    UnknownService(String),
    /// [`Supervisor::start`] of a service that runs.
    #[error("service '{name}' is already running (pid {pid})")]
    AlreadyRunning {
        /// The service.
        name: String,
        /// Its process.
        pid: u32,
    },
    /// [`Supervisor::kill`] of a service that does not run (or has ended and is not reaped
    /// yet: the next [`Supervisor::poll`] reports how).
    #[error("service '{0}' is not running")]
    NotRunning(String),
    /// The signal could not be sent.
    #[error("cannot send signal {signal} to service '{name}': {source}")]
    Signal {
        /// The service.
        name: String,
        /// The signal.
        signal: libc::c_int,
        /// Why not.
        source: io::Error,
    },
    /// The exit status of a child could not be read. The child is out of the supervisor's
    /// reach from then on (it no longer counts as running).
    #[error("cannot wait for service '{name}': {source}")]
    Wait {
        /// The service.
        name: String,
        /// Why not.
        source: io::Error,
    },
}

/// How a child ended, in words: `exit status 3`, `killed by signal 9 (SIGKILL)`.
pub fn describe(status: ExitStatus) -> String {
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exit status {c}"),
        (None, Some(s)) => format!("killed by signal {s} ({})", signal_name(s)),
        _ => status.to_string(),
    }
}

/// The name of the signals children usually end by; `signal` for the others.
fn signal_name(signal: libc::c_int) -> &'static str {
    match signal {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGINT => "SIGINT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGILL => "SIGILL",
        libc::SIGHUP => "SIGHUP",
        libc::SIGQUIT => "SIGQUIT",
        libc::SIGPIPE => "SIGPIPE",
        _ => "signal",
    }
}

/// `process 'NAME' crashed (HOW); its services: A, B`: the wording of a failure. A child
/// is a process, which may host several services ([`ProcSpec::hosts`], named when known).
fn crash_message(name: &str, hosts: &[String], how: &str) -> String {
    match hosts {
        [] => format!("process '{name}' crashed ({how})"),
        [one] => format!("process '{name}' crashed ({how}); its service: {one}"),
        many => format!(
            "process '{name}' crashed ({how}); its services: {}",
            many.join(", ")
        ),
    }
}

/// One supervised service and its current process.
#[derive(Debug)]
struct Proc {
    spec: ProcSpec,
    /// Restarts so far, over the supervisor's life.
    restarts: u32,
    /// The running (or ended but not yet reaped) process.
    child: Option<Child>,
    /// [`Supervisor::kill`] signalled the current process: its end is no failure.
    killed_on_purpose: bool,
}

/// A child reaped while stopping.
#[derive(Debug)]
struct Reaped {
    name: String,
    /// `None` when the status could not be read.
    status: Option<ExitStatus>,
    killed_on_purpose: bool,
}

/// The children of one side: starts, watches, restarts and stops them.
///
/// See the [module documentation](self) for how children are tied to it, and why the thread
/// that starts a child must outlive it. Dropping the supervisor SIGKILLs and reaps every
/// child still running.
#[derive(Debug)]
pub struct Supervisor {
    procs: Vec<Proc>,
    allow_restart: bool,
    /// The first failure that stops the side.
    failed: Option<String>,
    term_wait: Duration,
    /// Events not handed out yet (kept when a poll returns an error).
    pending: Vec<Event>,
}

impl Supervisor {
    /// A supervisor without services. `allow_restart` lets [`Restart::OnFailure`] services be
    /// restarted; without it every failure stops the side (a lockstep run cannot take a
    /// participant back mid-run).
    pub fn new(allow_restart: bool) -> Self {
        Self {
            procs: Vec::new(),
            allow_restart,
            failed: None,
            term_wait: DEFAULT_TERM_WAIT,
            pending: Vec::new(),
        }
    }

    /// Sets how long [`Supervisor::stop_all`] waits after SIGTERM before it sends SIGKILL
    /// (default [`DEFAULT_TERM_WAIT`]).
    pub fn with_term_wait(mut self, wait: Duration) -> Self {
        self.term_wait = wait;
        self
    }

    /// Adds a service (not started yet). Names are unique.
    pub fn add(&mut self, spec: ProcSpec) -> Result<(), SupervisorError> {
        if self.procs.iter().any(|p| p.spec.name == spec.name) {
            return Err(SupervisorError::DuplicateName(spec.name));
        }
        self.procs.push(Proc {
            spec,
            restarts: 0,
            child: None,
            killed_on_purpose: false,
        });
        Ok(())
    }

    /// Starts every service that does not run, in the order they were added. Stops at the
    /// first that cannot be started; those started before it keep running (stop them with
    /// [`Supervisor::stop_all`], or drop the supervisor).
    pub fn start_all(&mut self) -> Result<(), SupervisorError> {
        for p in self.procs.iter_mut().filter(|p| p.child.is_none()) {
            start_proc(p)?;
        }
        Ok(())
    }

    /// Starts one service that does not run, and returns its pid. The restart count is kept:
    /// [`ProcSpec::max_restarts`] bounds the restarts over the supervisor's life.
    pub fn start(&mut self, name: &str) -> Result<u32, SupervisorError> {
        let p = self.proc_mut(name)?;
        if let Some(c) = &p.child {
            return Err(SupervisorError::AlreadyRunning {
                name: name.to_string(),
                pid: c.id(),
            });
        }
        start_proc(p)
    }

    /// Reaps the children that have ended, without waiting, restarts them per policy, and
    /// returns what happened, in the order the services were added.
    ///
    /// A failure that is not restarted becomes [`Supervisor::failed`] (the first one). When a
    /// restart cannot be started, or a status cannot be read, the other children are still
    /// looked at, then the first error is returned; the events of this call are then handed
    /// out by the next one.
    pub fn poll(&mut self) -> Result<Vec<Event>, SupervisorError> {
        let mut first_error = None;
        for p in &mut self.procs {
            let status = match reap(p) {
                Ok(Some(status)) => status,
                Ok(None) => continue,
                Err(source) => {
                    let e = SupervisorError::Wait {
                        name: p.spec.name.clone(),
                        source,
                    };
                    self.failed.get_or_insert_with(|| e.to_string());
                    first_error.get_or_insert(e);
                    continue;
                }
            };
            let name = p.spec.name.clone();
            let on_purpose = std::mem::take(&mut p.killed_on_purpose);
            if status.success() {
                self.pending.push(Event::Exited { name, status });
                continue;
            }
            let how = describe(status);
            if on_purpose {
                self.pending.push(Event::Killed { name, how });
                continue;
            }
            let may_restart = self.allow_restart
                && p.spec.restart == Restart::OnFailure
                && p.restarts < p.spec.max_restarts;
            let mut restart = None;
            if may_restart {
                match spawn(&p.spec) {
                    Ok(child) => {
                        p.child = Some(child);
                        p.restarts += 1;
                        restart = Some((p.restarts, p.spec.max_restarts));
                    }
                    Err(e) => {
                        first_error.get_or_insert(e);
                    }
                }
            }
            if restart.is_none() {
                self.failed
                    .get_or_insert_with(|| crash_message(&name, &p.spec.hosts, &how));
            }
            self.pending.push(Event::Crashed { name, how, restart });
        }
        match first_error {
            Some(e) => Err(e),
            None => Ok(std::mem::take(&mut self.pending)),
        }
    }

    /// The first failure that stops the side: `process 'NAME' crashed (exit status 3)`,
    /// `process 'NAME' crashed (killed by signal 9 (SIGKILL)); its services: A, B`.
    pub fn failed(&self) -> Option<&str> {
        self.failed.as_deref()
    }

    /// How many children run (as of the last reap: an ended child counts until
    /// [`Supervisor::poll`] or [`Supervisor::stop_all`] reaps it).
    pub fn running(&self) -> usize {
        self.procs.iter().filter(|p| p.child.is_some()).count()
    }

    /// Whether the service runs (as [`Supervisor::running`] counts it). `false` for an unknown
    /// name.
    pub fn is_running(&self, name: &str) -> bool {
        self.pid(name).is_some()
    }

    /// The pid of the service's process (also its process group id), if it runs.
    pub fn pid(&self, name: &str) -> Option<u32> {
        self.procs
            .iter()
            .find(|p| p.spec.name == name)
            .and_then(|p| p.child.as_ref())
            .map(Child::id)
    }

    /// A watch, for another thread, on the children running now: which of them have ended,
    /// seen without reaping them, so that [`Supervisor::poll`] still reports how each ended.
    pub fn exit_watch(&self) -> ExitWatch {
        ExitWatch {
            children: self
                .procs
                .iter()
                .filter_map(|p| Some((p.spec.name.clone(), p.child.as_ref()?.id())))
                .collect(),
        }
    }

    /// Sends `signal` to the service's process group: a fault asked for, such as SIGKILL to
    /// kill the service. The end that follows is reported as [`Event::Killed`] (or
    /// [`Event::Exited`] if the child exits with success), is not restarted and is no
    /// failure. Meant for signals that end the service: after any other signal (except 0,
    /// which only checks that the group exists) its next end still counts as asked for.
    pub fn kill(&mut self, name: &str, signal: libc::c_int) -> Result<(), SupervisorError> {
        let p = self.proc_mut(name)?;
        let Some(child) = &p.child else {
            return Err(SupervisorError::NotRunning(name.to_string()));
        };
        let pid = child.id();
        // A child that ended by itself is not killed on purpose: let poll report its end.
        match has_ended(pid) {
            Ok(false) => {}
            Ok(true) => return Err(SupervisorError::NotRunning(name.to_string())),
            Err(source) => {
                return Err(SupervisorError::Wait {
                    name: name.to_string(),
                    source,
                })
            }
        }
        signal_service(pid, signal).map_err(|source| SupervisorError::Signal {
            name: name.to_string(),
            signal,
            source,
        })?;
        if signal != 0 {
            p.killed_on_purpose = true;
        }
        Ok(())
    }

    /// Stops every child: waits up to `grace` for them to end by themselves, then sends
    /// SIGTERM to each process group and waits up to the term wait
    /// ([`Supervisor::with_term_wait`]), then SIGKILLs the rest and reaps them (a bounded
    /// wait too). Returns who ended how. Children reaped here give no [`Event`]s, and their
    /// failures do not become [`Supervisor::failed`]; nothing is restarted.
    pub fn stop_all(&mut self, grace: Duration) -> StopReport {
        let mut report = StopReport::default();
        // Each list in the order the services were added, whatever order they ended in.
        let mut ended = self.reap_until(grace);
        ended.sort_by_key(|r| self.index_of(&r.name));
        for r in ended {
            if let Some(status) = r.status {
                if !status.success() && !r.killed_on_purpose {
                    let hosts = self.hosts_of(&r.name);
                    report
                        .crashed
                        .push(crash_message(&r.name, hosts, &describe(status)));
                }
            }
            report.ended_by_themselves.push(r.name);
        }
        self.signal_all(libc::SIGTERM);
        let reaped = self.reap_until(self.term_wait);
        report.terminated = self.in_added_order(reaped);
        self.signal_all(libc::SIGKILL);
        let reaped = self.reap_until(KILL_WAIT);
        report.killed = self.in_added_order(reaped);
        report.still_running = self
            .procs
            .iter()
            .filter(|p| p.child.is_some())
            .map(|p| p.spec.name.clone())
            .collect();
        report
    }

    /// The services the child `name` hosts, as its [`ProcSpec::hosts`].
    fn hosts_of(&self, name: &str) -> &[String] {
        self.procs
            .iter()
            .find(|p| p.spec.name == name)
            .map_or(&[], |p| p.spec.hosts.as_slice())
    }

    /// A crash of the child `name` (ended `how`), worded as [`Supervisor::failed`] words it:
    /// for printing an [`Event::Crashed`].
    pub fn crash_words(&self, name: &str, how: &str) -> String {
        crash_message(name, self.hosts_of(name), how)
    }

    fn index_of(&self, name: &str) -> usize {
        self.procs
            .iter()
            .position(|p| p.spec.name == name)
            .unwrap_or(usize::MAX)
    }

    /// The names of `reaped`, in the order their services were added.
    fn in_added_order(&self, reaped: Vec<Reaped>) -> Vec<String> {
        let mut names: Vec<String> = reaped.into_iter().map(|r| r.name).collect();
        names.sort_by_key(|n| self.index_of(n));
        names
    }

    fn proc_mut(&mut self, name: &str) -> Result<&mut Proc, SupervisorError> {
        self.procs
            .iter_mut()
            .find(|p| p.spec.name == name)
            .ok_or_else(|| SupervisorError::UnknownService(name.to_string()))
    }

    /// Sends `signal` to every running child's group; best effort (a child may just have
    /// ended).
    fn signal_all(&self, signal: libc::c_int) {
        for c in self.procs.iter().filter_map(|p| p.child.as_ref()) {
            let _ = signal_service(c.id(), signal);
        }
    }

    /// Reaps children as they end, until none runs or `limit` has passed (looking at least
    /// once). A child whose status cannot be read counts as ended.
    fn reap_until(&mut self, limit: Duration) -> Vec<Reaped> {
        // An end too far away to represent means no end: the caller asked for it.
        let deadline = now().checked_add(limit);
        let mut reaped = Vec::new();
        let mut interval = FIRST_POLL;
        loop {
            for p in self.procs.iter_mut().filter(|p| p.child.is_some()) {
                let status = match reap(p) {
                    Ok(Some(status)) => Some(status),
                    Ok(None) => continue,
                    Err(_) => None,
                };
                reaped.push(Reaped {
                    name: p.spec.name.clone(),
                    status,
                    killed_on_purpose: std::mem::take(&mut p.killed_on_purpose),
                });
            }
            if self.running() == 0 {
                return reaped;
            }
            let left = match deadline {
                Some(d) => d.saturating_duration_since(now()),
                None => POLL_INTERVAL,
            };
            if left.is_zero() {
                return reaped;
            }
            pause(left.min(interval));
            interval = (interval * 2).min(POLL_INTERVAL);
        }
    }
}

impl Drop for Supervisor {
    /// SIGKILLs every child still running and reaps it (a bounded wait).
    fn drop(&mut self) {
        self.signal_all(libc::SIGKILL);
        let _ = self.reap_until(KILL_WAIT);
    }
}

/// Starts `p`'s process and returns its pid.
fn start_proc(p: &mut Proc) -> Result<u32, SupervisorError> {
    let child = spawn(&p.spec)?;
    let pid = child.id();
    p.child = Some(child);
    p.killed_on_purpose = false;
    Ok(pid)
}

/// Starts a child in its own process group, with stdin from `/dev/null`, SIGKILLed by the
/// kernel when the calling thread ends.
fn spawn(spec: &ProcSpec) -> Result<Child, SupervisorError> {
    // SAFETY: getpid has no preconditions and cannot fail.
    let parent = unsafe { libc::getpid() };
    let mut cmd = Command::new(&spec.program);
    cmd.args(&spec.args)
        .envs(spec.env.iter().map(|(k, v)| (k, v)))
        .stdin(Stdio::null())
        .process_group(0);
    // SAFETY: the closure runs in the forked child before exec. It makes only the
    // async-signal-safe system calls prctl and getppid, allocates nothing and takes no lock,
    // so the state the fork copied from other threads does not matter.
    unsafe {
        cmd.pre_exec(move || die_with_parent(parent));
    }
    cmd.spawn().map_err(|source| SupervisorError::Spawn {
        name: spec.name.clone(),
        program: spec.program.clone(),
        source,
    })
}

/// The children a [`Supervisor`] ran when [`Supervisor::exit_watch`] was called, by name and
/// pid. It only looks (`waitid` with `WNOWAIT`): the supervisor reaps.
#[derive(Debug, Clone)]
pub struct ExitWatch {
    children: Vec<(String, u32)>,
}

impl ExitWatch {
    /// The names of the watched children that have ended (or been reaped already).
    pub fn ended(&self) -> Vec<&str> {
        self.children
            .iter()
            // An error (ECHILD: reaped already) also means it does not run for us.
            .filter(|(_, pid)| has_ended(*pid).unwrap_or(true))
            .map(|(n, _)| n.as_str())
            .collect()
    }
}

/// In a forked child before exec: asks the kernel for SIGKILL when the thread that forked it
/// ends, then checks that the supervisor (`parent`) has not ended already, between the fork
/// and the request, when the signal would never come. Allocation-free: it runs between fork
/// and exec.
fn die_with_parent(parent: libc::pid_t) -> io::Result<()> {
    let sigkill = libc::SIGKILL as libc::c_ulong;
    let unused: libc::c_ulong = 0;
    // SAFETY: prctl(PR_SET_PDEATHSIG, signal) reads its integer arguments only; the unused
    // ones are passed as the unsigned longs the kernel interface reads.
    let r = unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, sigkill, unused, unused, unused) };
    if r == -1 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: getppid has no preconditions and cannot fail.
    if unsafe { libc::getppid() } != parent {
        // The supervisor is gone: do not run unsupervised (spawn fails with this error).
        return Err(io::Error::from_raw_os_error(libc::ESRCH));
    }
    Ok(())
}

/// Reaps `p`'s child if it has ended, after SIGKILLing what is left of its process group,
/// while the unreaped zombie still holds the group id. `Ok(None)`: still running (or no
/// child). On an error the child is dropped: its status is out of reach (someone else reaped
/// it), and it no longer counts as running.
fn reap(p: &mut Proc) -> io::Result<Option<ExitStatus>> {
    let Some(child) = &mut p.child else {
        return Ok(None);
    };
    let ended = match has_ended(child.id()) {
        Ok(ended) => ended,
        Err(e) => {
            p.child = None;
            return Err(e);
        }
    };
    if !ended {
        return Ok(None);
    }
    let _ = signal_group(child.id(), libc::SIGKILL);
    // It has ended, so this returns at once; `None` would mean another look is needed.
    match child.try_wait() {
        Ok(None) => Ok(None),
        Ok(Some(status)) => {
            p.child = None;
            Ok(Some(status))
        }
        Err(e) => {
            p.child = None;
            Err(e)
        }
    }
}

/// Whether our child `pid` has ended, without reaping it: its pid (and so its process group
/// id) stays reserved.
fn has_ended(pid: u32) -> io::Result<bool> {
    loop {
        // SAFETY: siginfo_t is plain data, for which all zeros is a valid value.
        let mut info: libc::siginfo_t = unsafe { std::mem::zeroed() };
        // SAFETY: waitid writes only into `info`, a siginfo_t we own. WNOHANG: it does not
        // block; WNOWAIT: the child stays waitable.
        let r = unsafe {
            libc::waitid(
                libc::P_PID,
                pid,
                &mut info,
                libc::WEXITED | libc::WNOHANG | libc::WNOWAIT,
            )
        };
        if r == 0 {
            // SAFETY: waitid succeeded, so `info` is filled in; its pid field stays 0 when no
            // child has ended (and it was zeroed).
            return Ok(unsafe { info.si_pid() } != 0);
        }
        let e = io::Error::last_os_error();
        if e.kind() != ErrorKind::Interrupted {
            return Err(e);
        }
    }
}

/// Sends `signal` to the process group led by our unreaped child `pid`.
fn signal_group(pid: u32, signal: libc::c_int) -> io::Result<()> {
    let pgid = checked_pid(pid)?;
    // SAFETY: kill(2) takes plain integers. `-pgid` names the group of our child, which
    // leads it: unreaped, its pid cannot name another process or group.
    if unsafe { libc::kill(-pgid, signal) } == -1 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// Sends `signal` to a service: to its process group, or to the process itself when it has
/// left the group and the group is empty.
fn signal_service(pid: u32, signal: libc::c_int) -> io::Result<()> {
    match signal_group(pid, signal) {
        Err(e) if e.raw_os_error() == Some(libc::ESRCH) => {
            let pid = checked_pid(pid)?;
            // SAFETY: kill(2) takes plain integers; `pid` is our unreaped child.
            if unsafe { libc::kill(pid, signal) } == -1 {
                return Err(io::Error::last_os_error());
            }
            Ok(())
        }
        r => r,
    }
}

/// A child's pid for kill(2). Refuses 0 and 1, which kill would read as "our own group" and
/// "every process" (no child has them; the check keeps a bug from becoming a disaster).
fn checked_pid(pid: u32) -> io::Result<libc::pid_t> {
    match libc::pid_t::try_from(pid) {
        Ok(p) if p > 1 => Ok(p),
        _ => Err(io::Error::from_raw_os_error(libc::EINVAL)),
    }
}

/// The wall clock, read in this one place.
#[allow(
    clippy::disallowed_methods,
    reason = "a supervisor of OS processes waits on the wall clock: children run in real time"
)]
fn now() -> Instant {
    Instant::now()
}

/// Sleeps between two looks at the children, in this one place.
#[allow(
    clippy::disallowed_methods,
    reason = "a supervisor of OS processes waits on the wall clock: children run in real time"
)]
fn pause(d: Duration) {
    std::thread::sleep(d);
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;
    use std::sync::atomic::{AtomicU32, Ordering};

    /// The longest any condition in these tests is waited for (only reached on failure).
    const LIMIT: Duration = Duration::from_secs(5);

    fn sh(name: &str, script: &str) -> ProcSpec {
        let mut spec = ProcSpec::new(name, "/bin/sh");
        spec.args = vec!["-c".into(), script.into()];
        spec
    }

    /// `sh -c SCRIPT sh FILE`: the script sees the file as `$1`.
    fn sh_with_file(name: &str, script: &str, file: &Path) -> ProcSpec {
        let mut spec = sh(name, script);
        spec.args.extend(["sh".into(), file.display().to_string()]);
        spec
    }

    /// Waits (bounded) until `cond` holds; whether it did.
    fn wait_for(mut cond: impl FnMut() -> bool) -> bool {
        let deadline = now() + LIMIT;
        loop {
            if cond() {
                return true;
            }
            if now() >= deadline {
                return false;
            }
            pause(POLL_INTERVAL);
        }
    }

    /// Polls (bounded) until `done` holds for the supervisor; every event seen.
    fn poll_until(sup: &mut Supervisor, mut done: impl FnMut(&Supervisor) -> bool) -> Vec<Event> {
        let mut events = Vec::new();
        let ok = wait_for(|| {
            events.extend(sup.poll().unwrap());
            done(sup)
        });
        assert!(ok, "condition not reached; events so far: {events:?}");
        events
    }

    /// Starts `spec` alone and polls until it is no longer running.
    fn run_alone(allow_restart: bool, spec: ProcSpec) -> (Vec<Event>, Supervisor) {
        let mut sup = Supervisor::new(allow_restart);
        sup.add(spec).unwrap();
        sup.start_all().unwrap();
        let events = poll_until(&mut sup, |s| s.running() == 0);
        (events, sup)
    }

    /// A file path of its own for each call, removed on drop.
    struct TempFile(PathBuf);

    impl TempFile {
        fn new(tag: &str) -> Self {
            static N: AtomicU32 = AtomicU32::new(0);
            let n = N.fetch_add(1, Ordering::Relaxed);
            let path = std::env::temp_dir()
                .join(format!("supervisor-test-{}-{tag}-{n}", std::process::id()));
            let _ = std::fs::remove_file(&path);
            Self(path)
        }

        /// The file's first line once a child has written it (bounded wait).
        fn wait_line(&self) -> String {
            let mut line = String::new();
            let ok = wait_for(|| {
                let text = std::fs::read_to_string(&self.0).unwrap_or_default();
                match text.lines().next() {
                    Some(l) if text.ends_with('\n') => {
                        line = l.to_string();
                        true
                    }
                    _ => false,
                }
            });
            assert!(ok, "nothing written to {}", self.0.display());
            line
        }
    }

    impl Drop for TempFile {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }

    /// Whether the process is gone: no such pid, or a zombie (dead, waiting for a parent
    /// other than us, e.g. an init that does not reap, to collect it).
    fn process_gone(pid: libc::pid_t) -> bool {
        // SAFETY: kill(2) with signal 0 only checks that the process exists.
        if unsafe { libc::kill(pid, 0) } == -1 {
            return io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH);
        }
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        // The state follows the command name, which is in parentheses.
        stat.rsplit_once(')')
            .is_some_and(|(_, rest)| rest.trim_start().starts_with('Z'))
    }

    fn crashed(name: &str, how: &str, restart: Option<(u32, u32)>) -> Event {
        Event::Crashed {
            name: name.into(),
            how: how.into(),
            restart,
        }
    }

    #[test]
    fn describe_words_exit_codes_and_signals() {
        assert_eq!(describe(ExitStatus::from_raw(3 << 8)), "exit status 3");
        assert_eq!(
            describe(ExitStatus::from_raw(libc::SIGKILL)),
            "killed by signal 9 (SIGKILL)"
        );
        assert_eq!(
            describe(ExitStatus::from_raw(libc::SIGUSR1)),
            format!("killed by signal {} (signal)", libc::SIGUSR1)
        );
    }

    #[test]
    fn success_is_exited_and_failure_is_crashed_and_fails_the_side() {
        let mut sup = Supervisor::new(false);
        sup.add(sh("ok", "exit 0")).unwrap();
        sup.add(sh("bad", "exit 3")).unwrap();
        sup.start_all().unwrap();
        let events = poll_until(&mut sup, |s| s.running() == 0);
        // The two end at about the same time; which poll sees which first
        // is up to the scheduler, so the events are looked up by name.
        assert_eq!(events.len(), 2, "{events:?}");
        assert!(
            events.iter().any(|e| matches!(
                e,
                Event::Exited { name, status } if name == "ok" && status.success()
            )),
            "{events:?}"
        );
        assert!(
            events.contains(&crashed("bad", "exit status 3", None)),
            "{events:?}"
        );
        assert_eq!(
            sup.failed(),
            Some("process \'bad\' crashed (exit status 3)")
        );
    }

    #[test]
    fn a_crash_names_the_process_and_the_services_it_hosted() {
        let mut sup = Supervisor::new(false);
        sup.add(ProcSpec {
            hosts: vec!["course".into(), "rudder".into(), "sail".into()],
            ..sh("boat", "exit 3")
        })
        .unwrap();
        sup.add(ProcSpec {
            hosts: vec!["physics".into()],
            ..sh("physics", "exit 5")
        })
        .unwrap();
        sup.start_all().unwrap();
        let events = poll_until(&mut sup, |s| s.running() == 0);
        let words: Vec<String> = events
            .iter()
            .filter_map(|e| match e {
                Event::Crashed { name, how, .. } => Some(sup.crash_words(name, how)),
                _ => None,
            })
            .collect();
        assert!(
            words.contains(
                &"process 'boat' crashed (exit status 3); its services: course, rudder, sail"
                    .to_string()
            ),
            "{words:?}"
        );
        assert!(
            words.contains(
                &"process 'physics' crashed (exit status 5); its service: physics".to_string()
            ),
            "{words:?}"
        );
        let failed = sup.failed().expect("failed");
        assert!(
            failed.starts_with("process '") && failed.contains("; its service"),
            "{failed}"
        );
    }

    #[test]
    fn the_exit_watch_sees_an_end_and_poll_still_reports_it() {
        let mut sup = Supervisor::new(false);
        sup.add(sh("quick", "exit 4")).unwrap();
        sup.add(sh("slow", "sleep 30")).unwrap();
        sup.start_all().unwrap();
        let watch = sup.exit_watch();
        assert!(
            wait_for(|| watch.ended() == ["quick"]),
            "{:?}",
            watch.ended()
        );
        let events = sup.poll().unwrap();
        assert_eq!(events, [crashed("quick", "exit status 4", None)]);
        assert!(sup.is_running("slow"));
    }

    #[test]
    fn a_signal_death_is_worded_with_the_signal() {
        let (events, sup) = run_alone(false, sh("victim", "kill -9 $$"));
        assert_eq!(
            events,
            [crashed("victim", "killed by signal 9 (SIGKILL)", None)]
        );
        assert_eq!(
            sup.failed(),
            Some("process \'victim\' crashed (killed by signal 9 (SIGKILL))")
        );
    }

    #[test]
    fn on_failure_restarts_up_to_the_limit_then_fails_the_side() {
        let mut spec = sh("flaky", "exit 3");
        spec.restart = Restart::OnFailure;
        spec.max_restarts = 2;
        let (events, sup) = run_alone(true, spec);
        assert_eq!(
            events,
            [
                crashed("flaky", "exit status 3", Some((1, 2))),
                crashed("flaky", "exit status 3", Some((2, 2))),
                crashed("flaky", "exit status 3", None),
            ]
        );
        assert_eq!(
            sup.failed(),
            Some("process \'flaky\' crashed (exit status 3)")
        );
    }

    #[test]
    fn without_allow_restart_on_failure_is_not_restarted() {
        let mut spec = sh("flaky", "exit 3");
        spec.restart = Restart::OnFailure;
        spec.max_restarts = 2;
        let (events, sup) = run_alone(false, spec);
        assert_eq!(events, [crashed("flaky", "exit status 3", None)]);
        assert_eq!(
            sup.failed(),
            Some("process \'flaky\' crashed (exit status 3)")
        );
    }

    #[test]
    fn success_is_not_restarted() {
        let mut spec = sh("once", "exit 0");
        spec.restart = Restart::OnFailure;
        spec.max_restarts = 2;
        let (events, sup) = run_alone(true, spec);
        assert_eq!(events.len(), 1, "{events:?}");
        assert!(matches!(&events[0], Event::Exited { name, .. } if name == "once"));
        assert_eq!(sup.failed(), None);
    }

    #[test]
    fn kill_on_purpose_is_killed_not_a_failure_and_not_restarted() {
        let mut sup = Supervisor::new(true);
        let mut spec = sh("target", "sleep 30");
        spec.restart = Restart::OnFailure;
        spec.max_restarts = 2;
        sup.add(spec).unwrap();
        sup.start_all().unwrap();
        sup.kill("target", libc::SIGKILL).unwrap();
        let events = poll_until(&mut sup, |s| s.running() == 0);
        assert_eq!(
            events,
            [Event::Killed {
                name: "target".into(),
                how: "killed by signal 9 (SIGKILL)".into()
            }]
        );
        assert_eq!(sup.failed(), None);
        assert!(!sup.is_running("target"));
        assert!(matches!(
            sup.kill("target", libc::SIGKILL),
            Err(SupervisorError::NotRunning(n)) if n == "target"
        ));
    }

    #[test]
    fn a_service_started_again_after_a_kill_fails_normally() {
        let mut sup = Supervisor::new(false);
        sup.add(sh("svc", "sleep 30")).unwrap();
        sup.start_all().unwrap();
        sup.kill("svc", libc::SIGKILL).unwrap();
        poll_until(&mut sup, |s| s.running() == 0);
        let pid = sup.start("svc").unwrap();
        assert_eq!(sup.pid("svc"), Some(pid));
        // SAFETY: kill(2) on our own unreaped child.
        assert_eq!(unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) }, 0);
        let events = poll_until(&mut sup, |s| s.running() == 0);
        assert_eq!(
            events,
            [crashed("svc", "killed by signal 9 (SIGKILL)", None)]
        );
        assert!(sup.failed().is_some());
    }

    #[test]
    fn stop_all_terminates_a_child_with_sigterm() {
        let mut sup = Supervisor::new(false);
        sup.add(sh("plain", "sleep 30")).unwrap();
        sup.start_all().unwrap();
        let report = sup.stop_all(Duration::ZERO);
        assert_eq!(
            report,
            StopReport {
                terminated: vec!["plain".into()],
                ..StopReport::default()
            }
        );
        assert_eq!(sup.running(), 0);
    }

    #[test]
    fn stop_all_kills_a_child_that_ignores_sigterm_after_the_term_wait() {
        let ready = TempFile::new("trap");
        let mut sup = Supervisor::new(false).with_term_wait(Duration::from_millis(100));
        sup.add(sh_with_file(
            "stubborn",
            "trap '' TERM; echo ready > \"$1\"; exec sleep 30",
            &ready.0,
        ))
        .unwrap();
        sup.start_all().unwrap();
        ready.wait_line();
        let report = sup.stop_all(Duration::ZERO);
        assert_eq!(
            report,
            StopReport {
                killed: vec!["stubborn".into()],
                ..StopReport::default()
            }
        );
        assert_eq!(sup.running(), 0);
    }

    #[test]
    fn stop_all_waits_the_grace_for_children_that_end_by_themselves() {
        let mut sup = Supervisor::new(false);
        sup.add(sh("clean", "exit 0")).unwrap();
        sup.add(sh("dirty", "exit 4")).unwrap();
        sup.start_all().unwrap();
        let report = sup.stop_all(LIMIT);
        assert_eq!(
            report,
            StopReport {
                ended_by_themselves: vec!["clean".into(), "dirty".into()],
                crashed: vec!["process \'dirty\' crashed (exit status 4)".into()],
                ..StopReport::default()
            }
        );
        // Stopping does not fail the side.
        assert_eq!(sup.failed(), None);
    }

    #[test]
    fn stop_all_ends_grandchildren_with_the_process_group() {
        let pid_file = TempFile::new("grandchild");
        let mut sup = Supervisor::new(false);
        sup.add(sh_with_file(
            "parent",
            "sleep 30 & echo $! > \"$1\"; wait",
            &pid_file.0,
        ))
        .unwrap();
        sup.start_all().unwrap();
        let grandchild: libc::pid_t = pid_file.wait_line().parse().unwrap();
        assert!(!process_gone(grandchild));
        let report = sup.stop_all(Duration::ZERO);
        assert_eq!(report.terminated, ["parent"]);
        assert!(
            wait_for(|| process_gone(grandchild)),
            "grandchild {grandchild} lives"
        );
    }

    #[test]
    fn leftovers_of_a_group_are_killed_when_its_leader_ends() {
        let pid_file = TempFile::new("leftover");
        let mut sup = Supervisor::new(false);
        sup.add(sh_with_file(
            "leaver",
            "sleep 30 & echo $! > \"$1\"",
            &pid_file.0,
        ))
        .unwrap();
        sup.start_all().unwrap();
        let events = poll_until(&mut sup, |s| s.running() == 0);
        assert!(matches!(&events[..], [Event::Exited { .. }]), "{events:?}");
        let grandchild: libc::pid_t = pid_file.wait_line().parse().unwrap();
        assert!(
            wait_for(|| process_gone(grandchild)),
            "grandchild {grandchild} lives"
        );
    }

    #[test]
    fn children_die_when_the_thread_that_started_them_ends() {
        // The parent-death signal fires when the forking thread ends: a supervisor leaked on
        // a short-lived thread stands for one whose process was SIGKILLed.
        let pid = std::thread::spawn(|| {
            let mut sup = Supervisor::new(false);
            sup.add(sh("orphan", "exec sleep 30")).unwrap();
            sup.start_all().unwrap();
            let pid = sup.pid("orphan").unwrap();
            std::mem::forget(sup);
            pid
        })
        .join()
        .unwrap();
        let pid = libc::pid_t::try_from(pid).unwrap();
        // Still our process's child: reap it here.
        let mut status = 0;
        let ok = wait_for(|| {
            // SAFETY: waitpid on our own child; it writes only into `status`.
            unsafe { libc::waitpid(pid, &mut status, libc::WNOHANG) == pid }
        });
        assert!(ok, "child {pid} outlived the thread that started it");
        assert!(libc::WIFSIGNALED(status));
        assert_eq!(libc::WTERMSIG(status), libc::SIGKILL);
    }

    #[test]
    fn drop_kills_and_reaps_every_child() {
        let mut sup = Supervisor::new(false);
        sup.add(sh("a", "trap '' TERM; sleep 30")).unwrap();
        sup.add(sh("b", "sleep 30")).unwrap();
        sup.start_all().unwrap();
        let pids: Vec<_> = ["a", "b"]
            .iter()
            .map(|n| libc::pid_t::try_from(sup.pid(n).unwrap()).unwrap())
            .collect();
        drop(sup);
        for pid in pids {
            assert!(wait_for(|| process_gone(pid)), "child {pid} lives");
        }
    }

    #[test]
    fn a_missing_program_names_the_service_and_the_program() {
        let mut sup = Supervisor::new(false);
        sup.add(ProcSpec::new("ghost", "/nonexistent/sailbench-ghost"))
            .unwrap();
        let err = sup.start_all().unwrap_err();
        assert!(matches!(err, SupervisorError::Spawn { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains("service 'ghost'"), "{msg}");
        assert!(msg.contains("/nonexistent/sailbench-ghost"), "{msg}");
        assert_eq!(sup.running(), 0);
    }

    #[test]
    fn a_restart_that_cannot_start_fails_the_side_and_keeps_the_event() {
        // A link to sh that the first run removes: the restart finds no program. (A link,
        // not a script written here: a script still open for writing in a child another
        // test thread forks at that moment would make exec fail with ETXTBSY.)
        let link = TempFile::new("vanishing");
        std::os::unix::fs::symlink("/bin/sh", &link.0).unwrap();
        let mut sup = Supervisor::new(true);
        let mut spec = ProcSpec::new("vanishing", &link.0);
        spec.args = vec![
            "-c".into(),
            "rm -f \"$0\"; exit 3".into(),
            link.0.display().to_string(),
        ];
        spec.restart = Restart::OnFailure;
        spec.max_restarts = 1;
        sup.add(spec).unwrap();
        sup.start_all().unwrap();
        let mut error = None;
        assert!(wait_for(|| match sup.poll() {
            Ok(events) => {
                assert!(events.is_empty(), "{events:?}");
                false
            }
            Err(e) => {
                error = Some(e);
                true
            }
        }));
        let error = error.unwrap();
        assert!(matches!(&error, SupervisorError::Spawn { name, .. } if name == "vanishing"));
        assert_eq!(
            sup.poll().unwrap(),
            [crashed("vanishing", "exit status 3", None)]
        );
        assert_eq!(
            sup.failed(),
            Some("process \'vanishing\' crashed (exit status 3)")
        );
    }

    #[test]
    fn env_reaches_the_child() {
        let mut spec = sh("env", "exit \"$CODE\"");
        spec.env = vec![("CODE".into(), "5".into())];
        let (events, _sup) = run_alone(false, spec);
        assert_eq!(events, [crashed("env", "exit status 5", None)]);
    }

    #[test]
    fn bad_names_and_double_starts_are_errors() {
        let mut sup = Supervisor::new(false);
        sup.add(sh("one", "sleep 30")).unwrap();
        assert!(matches!(
            sup.add(sh("one", "true")),
            Err(SupervisorError::DuplicateName(n)) if n == "one"
        ));
        assert!(matches!(
            sup.start("nope"),
            Err(SupervisorError::UnknownService(n)) if n == "nope"
        ));
        assert!(matches!(
            sup.kill("nope", libc::SIGKILL),
            Err(SupervisorError::UnknownService(n)) if n == "nope"
        ));
        assert!(matches!(
            sup.kill("one", libc::SIGKILL),
            Err(SupervisorError::NotRunning(n)) if n == "one"
        ));
        let pid = sup.start("one").unwrap();
        assert!(matches!(
            sup.start("one"),
            Err(SupervisorError::AlreadyRunning { name, pid: p }) if name == "one" && p == pid
        ));
        // start_all skips what runs.
        sup.start_all().unwrap();
        assert_eq!(sup.pid("one"), Some(pid));
        assert!(sup.is_running("one"));
        assert!(!sup.is_running("nope"));
        assert_eq!(sup.pid("nope"), None);
        assert!(matches!(
            sup.kill("one", -1),
            Err(SupervisorError::Signal { name, .. }) if name == "one"
        ));
        assert_eq!(sup.stop_all(Duration::ZERO).terminated, ["one"]);
    }
}
