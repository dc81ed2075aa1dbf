//! Time for the bench: the lockstep clock with its tick / step-done barrier, the real-time
//! clock for rigs with real hardware, and the runners that step services.
//!
//! Lockstep protocol:
//! 1. each participant joins by sending `StepDone { step: READY_STEP }` every 20 ms until it
//!    sees the first tick;
//! 2. once the expected number of participants has joined, and every participant's publisher
//!    of a topic another participant subscribes to knows a subscriber (on zenoh a route is
//!    there only once the subscriber's declaration has reached the publisher), the clock sends
//!    `ClockTick { step: k, watermarks }` where `watermarks[t]` is how many messages all
//!    participants had published on topic `t` by the end of step k-1;
//! 3. each participant runs its step: `Subscriber::drain` waits until the watermark of its
//!    topic is reached, then hands out the messages stamped before the step's time; the
//!    participant publishes its outputs stamped with the step's time and answers
//!    `StepDone { step: k, published }`;
//! 4. the clock sends tick k+1 only when every participant has answered step k;
//! 5. after the last step the clock sends `STOP_STEP`.
//!
//! When the clock's own process steps every participant but one other process
//! ([`Clock::run_lockstep_hosting`] with `one_hop`), step 4 differs: the clock ticks step k+1
//! once its own participants have run step k, with their counts only, and the other process
//! adds its own; both then run each step at once, one crossing of the transport apart.
//!
//! A step therefore sees exactly the messages of earlier steps, whatever the transport and
//! however the processes are scheduled: the outputs of a run are bit-identical in one
//! process, across processes over iceoryx2 or across a zenoh link.

use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use sailbench_bus_schema::{
    ClockMode, ClockTick, Header, NodeStateCode, StepDone, HEARTBEAT, READY_STEP, STEP_DONE,
    STOP_STEP, TICK, TOPICS, TOPIC_SLOTS,
};

use crate::port::{Publisher, Subscriber};
use crate::service::{Service, ServiceError, StepCtx};
use crate::{BusError, Node};

/// How a run is stepped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSpec {
    /// Step length, ns.
    pub dt_ns: u64,
    /// Number of steps.
    pub steps: u64,
    /// Longest wait for a participant before the run fails.
    pub timeout: Duration,
    /// Heartbeat every this many steps.
    pub heartbeat_every: u64,
}

impl RunSpec {
    /// `steps` steps of `dt_ns`, 10 s timeout, a heartbeat each simulated second.
    pub fn new(dt_ns: u64, steps: u64) -> Self {
        Self {
            dt_ns,
            steps,
            timeout: Duration::from_secs(10),
            heartbeat_every: (1_000_000_000 / dt_ns.max(1)).max(1),
        }
    }
}

/// A service failed; names which.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// A service's step returned an error.
    #[error("service '{service}' failed at step {step}: {source}")]
    Service {
        /// Node name.
        service: String,
        /// Step.
        step: u64,
        /// The service's error.
        source: ServiceError,
    },
}

/// How [`run_in_thread`] steps its members: for how long, which stop early, and when the
/// run may end before its last step.
pub struct InThread<'a> {
    /// Step length, ns.
    pub dt_ns: u64,
    /// At most this many steps.
    pub max_steps: u64,
    /// Per member, in order: the sim time (ns) from which it is no longer stepped (a killed
    /// service; the others go on without it). Members past the end of the list step to the
    /// end of the run.
    pub stop_at_ns: Vec<u64>,
    /// A heartbeat from every member at the start and after every this many steps (the
    /// demo's watchers see the nodes' states); `None`: no heartbeats, so that what a run puts
    /// on the bus is only what its services publish.
    pub heartbeat_every: Option<u64>,
    /// Set by a member (a report's stop rule) to end the run after the step in which it was
    /// set.
    pub done: Option<Arc<AtomicBool>>,
    /// Called after every step (e.g. to pace the run to the wall clock for a live view).
    pub after_step: Option<AfterStep<'a>>,
}

/// Called after every step of an in-thread run.
pub type AfterStep<'a> = Box<dyn FnMut(&StepCtx) + 'a>;

impl std::fmt::Debug for InThread<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("InThread")
            .field("dt_ns", &self.dt_ns)
            .field("max_steps", &self.max_steps)
            .field("stop_at_ns", &self.stop_at_ns)
            .field("heartbeat_every", &self.heartbeat_every)
            .finish_non_exhaustive()
    }
}

impl InThread<'_> {
    /// `steps` steps of `dt_ns`, every member to the end, no heartbeats.
    pub fn new(dt_ns: u64, steps: u64) -> Self {
        Self {
            dt_ns,
            max_steps: steps,
            stop_at_ns: Vec::new(),
            heartbeat_every: None,
            done: None,
            after_step: None,
        }
    }
}

/// The one in-thread step loop: every member in this thread, one after the other each step,
/// then `finish` for each. No clock messages are needed: every service sees the messages of
/// earlier steps because `drain` hands out only what was stamped before the step. Returns
/// the steps run; a failing member is named with its step.
pub fn run_in_thread(
    members: &mut [(Node, Box<dyn Service>)],
    plan: InThread<'_>,
) -> Result<u64, RunError> {
    let InThread {
        dt_ns,
        max_steps,
        stop_at_ns,
        heartbeat_every,
        done,
        mut after_step,
    } = plan;
    // Called only on an error: the service's name is copied then, not on every step.
    let fail = |node: &Node, step: u64, source| RunError::Service {
        service: node.name().to_string(),
        step,
        source,
    };
    let stop_at = |i: usize| stop_at_ns.get(i).copied().unwrap_or(u64::MAX);
    if heartbeat_every.is_some() {
        for (node, _) in members.iter_mut() {
            node.heartbeat(0, NodeStateCode::Running, true)?;
        }
    }
    let mut step = 0;
    while step < max_steps {
        let ctx = StepCtx {
            step,
            now_ns: step * dt_ns,
            dt_ns,
        };
        let beat = heartbeat_every.is_some_and(|every| step > 0 && step.is_multiple_of(every));
        for (i, (node, svc)) in members.iter_mut().enumerate() {
            if ctx.now_ns >= stop_at(i) {
                continue;
            }
            svc.step(&ctx).map_err(|e| fail(node, step, e))?;
            if beat {
                node.heartbeat(ctx.now_ns, NodeStateCode::Running, true)?;
            }
        }
        if let Some(f) = after_step.as_mut() {
            f(&ctx);
        }
        step += 1;
        if done.as_ref().is_some_and(|d| d.load(Ordering::Relaxed)) {
            break;
        }
    }
    for (node, svc) in members.iter_mut() {
        svc.finish().map_err(|e| fail(node, step, e))?;
    }
    Ok(step)
}

/// What a participant did.
#[derive(Debug, Clone, Copy, Default)]
pub struct ParticipantReport {
    /// Steps run.
    pub steps: u64,
}

/// Runs one service as a lockstep participant until the clock sends `STOP_STEP`.
pub fn run_participant(
    node: &mut Node,
    svc: &mut dyn Service,
    timeout: Duration,
) -> Result<ParticipantReport, RunError> {
    run_members(&mut [(node, svc)], timeout)
}

/// Runs several services of one process as lockstep participants: one wake per tick for
/// the process, every service stepped in order, then one step-done per service (each with
/// its own node's counts, so the clock sees the same participants as one process each)
/// sent together with one wake of the clock for the whole process.
pub fn run_group(
    members: &mut [(Node, Box<dyn Service>)],
    timeout: Duration,
) -> Result<ParticipantReport, RunError> {
    let mut refs: Vec<(&mut Node, &mut dyn Service)> = members
        .iter_mut()
        .map(|(n, s)| (n, s.as_mut() as &mut dyn Service))
        .collect();
    run_members(&mut refs, timeout)
}

fn run_members(
    members: &mut [(&mut Node, &mut dyn Service)],
    timeout: Duration,
) -> Result<ParticipantReport, RunError> {
    let Some((first, _)) = members.first() else {
        return Ok(ParticipantReport::default());
    };
    let mut ticks = first.subscriber(TICK)?;
    let mut dones = Vec::with_capacity(members.len());
    for (node, _) in members.iter_mut() {
        dones.push(node.publisher(STEP_DONE)?);
        node.heartbeat(0, NodeStateCode::Starting, true)?;
    }
    let names = members
        .iter()
        .map(|(n, _)| n.name())
        .collect::<Vec<_>>()
        .join(", ");

    // What this process's step-dones last said it had published (summed over its
    // members): a one-hop tick counts only the clock's process, and these complete it.
    let mut last_sent: [u64; TOPIC_SLOTS];
    let joined = Instant::now();
    let mut tick = loop {
        last_sent = [0; TOPIC_SLOTS];
        for ((node, _), done) in members.iter().zip(dones.iter_mut()) {
            add_counts(&mut last_sent, &send_done(node, done, 0, READY_STEP, true)?);
        }
        if let Some(t) = ticks.recv_timeout(join_every(joined.elapsed()))? {
            break t;
        }
        if joined.elapsed() > timeout {
            return Err(BusError::Timeout {
                what: format!("the clock's first tick (node '{names}')"),
                waited_ms: timeout.as_millis() as u64,
            }
            .into());
        }
    };
    let lockstep = matches!(
        ClockMode::from_code(tick.mode),
        Some(ClockMode::Lockstep | ClockMode::LockstepOneHop)
    );
    for (node, _) in members.iter_mut() {
        node.set_lockstep(lockstep, timeout);
    }
    let heartbeat_every = (1_000_000_000 / tick.dt_ns.max(1)).max(1);

    let mut report = ParticipantReport::default();
    loop {
        if tick.step == STOP_STEP {
            finish_members(members, report.steps, tick.header.time_ns, lockstep)?;
            return Ok(report);
        }
        if tick.step != READY_STEP {
            let mut watermarks = tick.watermarks;
            if tick.mode == ClockMode::LockstepOneHop.code() {
                add_counts(&mut watermarks, &last_sent);
            }
            // Each member's step-done without a wake, then one wake for the clock for all
            // of them (one notification per process and step, not per service).
            last_sent = [0; TOPIC_SLOTS];
            step_members(
                members,
                &tick,
                &watermarks,
                heartbeat_every,
                lockstep,
                |i, node| {
                    let sent =
                        send_done(node, &mut dones[i], tick.header.time_ns, tick.step, false)?;
                    add_counts(&mut last_sent, &sent);
                    Ok(())
                },
            )?;
            if let Some(done) = dones.last() {
                done.wake()?;
            }
            report.steps += 1;
        }
        let last = Waited {
            step: tick.step,
            time_ns: tick.header.time_ns,
            realtime: !lockstep,
        };
        tick = next_tick(&mut ticks, last, timeout, &names, members)?;
    }
}

/// Adds `counts` to `sum`, topic by topic.
fn add_counts(sum: &mut [u64; TOPIC_SLOTS], counts: &[u64; TOPIC_SLOTS]) {
    for (s, c) in sum.iter_mut().zip(counts) {
        *s += c;
    }
}

/// Steps every member for `tick` with `watermarks`, in order, then gives each member's
/// answer to `answer` (with the member's index).
fn step_members(
    members: &mut [(&mut Node, &mut dyn Service)],
    tick: &ClockTick,
    watermarks: &[u64; TOPIC_SLOTS],
    heartbeat_every: u64,
    lockstep: bool,
    mut answer: impl FnMut(usize, &Node) -> Result<(), BusError>,
) -> Result<(), RunError> {
    let ctx = StepCtx {
        step: tick.step,
        now_ns: tick.header.time_ns,
        dt_ns: tick.dt_ns,
    };
    for (node, svc) in members.iter_mut() {
        node.set_watermarks(watermarks);
        svc.step(&ctx).map_err(|source| RunError::Service {
            service: node.name().to_string(),
            step: tick.step,
            source,
        })?;
    }
    for (i, (node, _)) in members.iter_mut().enumerate() {
        answer(i, node)?;
        if tick.step.is_multiple_of(heartbeat_every) {
            node.heartbeat(ctx.now_ns, NodeStateCode::Running, lockstep)?;
        }
    }
    Ok(())
}

/// Ends every member after `steps` steps and says so in its heartbeat at `time_ns`.
fn finish_members(
    members: &mut [(&mut Node, &mut dyn Service)],
    steps: u64,
    time_ns: u64,
    lockstep: bool,
) -> Result<(), RunError> {
    for (node, svc) in members.iter_mut() {
        svc.finish().map_err(|source| RunError::Service {
            service: node.name().to_string(),
            step: steps,
            source,
        })?;
        node.heartbeat(time_ns, NodeStateCode::Stopping, lockstep)?;
    }
    Ok(())
}

/// The tick a participant last saw.
#[derive(Debug, Clone, Copy)]
struct Waited {
    step: u64,
    time_ns: u64,
    realtime: bool,
}

/// How often a participant that has waited `waited` for the first tick says again that it is
/// ready (with its routes as they are now): every 2 ms for the first 200 ms, since the clock
/// starts once the last participant's routes are there and the run should not wait a whole
/// period more for the news; every 20 ms after that (a peer still starting).
fn join_every(waited: Duration) -> Duration {
    if waited < Duration::from_millis(200) {
        Duration::from_millis(2)
    } else {
        Duration::from_millis(20)
    }
}

/// How often a waiting participant's service gets [`Service::idle`].
const IDLE_EVERY: Duration = Duration::from_millis(10);

/// Publishes `node`'s step-done and returns the counts it carries; without `wake` the
/// clock is not woken (the caller wakes it once for the whole process).
fn send_done(
    node: &Node,
    done: &mut Publisher<StepDone>,
    time_ns: u64,
    step: u64,
    wake: bool,
) -> Result<[u64; TOPIC_SLOTS], BusError> {
    let msg = step_done(node, time_ns, step);
    let counts = msg.published;
    if wake {
        done.publish(time_ns, msg)?;
    } else {
        done.publish_quiet(time_ns, msg)?;
    }
    Ok(counts)
}

fn step_done(node: &Node, time_ns: u64, step: u64) -> StepDone {
    let (publishes, subscribes, matched) = node.masks();
    StepDone {
        header: Header::at(time_ns),
        step,
        node: node.id(),
        published: node.published_counts(),
        publishes,
        subscribes,
        matched,
    }
}

fn next_tick(
    ticks: &mut Subscriber<ClockTick>,
    waited: Waited,
    timeout: Duration,
    name: &str,
    members: &mut [(&mut Node, &mut dyn Service)],
) -> Result<ClockTick, RunError> {
    let last = waited.step;
    let start = Instant::now();
    loop {
        let left = timeout.saturating_sub(start.elapsed());
        if left.is_zero() {
            return Err(BusError::Timeout {
                what: format!("tick after step {last} (node '{name}')"),
                waited_ms: timeout.as_millis() as u64,
            }
            .into());
        }
        match ticks.recv_timeout(left.min(IDLE_EVERY))? {
            // Ticks are sent once each; an old one can only be a duplicate.
            Some(t) if t.step == STOP_STEP || t.step > last || last == READY_STEP => return Ok(t),
            Some(_) => continue,
            None => {
                let now_ns = if waited.realtime {
                    waited.time_ns + start.elapsed().as_nanos() as u64
                } else {
                    waited.time_ns
                };
                for (node, svc) in members.iter_mut() {
                    svc.idle(now_ns).map_err(|source| RunError::Service {
                        service: node.name().to_string(),
                        step: last,
                        source,
                    })?;
                }
            }
        }
    }
}

/// What the clock measured.
#[derive(Debug, Clone, Default)]
pub struct ClockReport {
    /// Steps run.
    pub steps: u64,
    /// Wall time of the stepping, s.
    pub wall_s: f64,
    /// Per step, tick sent to last step-done received, ns (lockstep mode).
    pub step_ns: Vec<u64>,
    /// Real-time mode: steps whose answers were not all in before the next tick was due,
    /// plus ticks the clock itself sent late.
    pub missed: u64,
    /// Real-time mode: lateness of each tick against its schedule, ns.
    pub tick_lateness_ns: Vec<u64>,
}

impl ClockReport {
    fn for_steps(spec: &RunSpec) -> Self {
        Self {
            step_ns: Vec::with_capacity(spec.steps as usize),
            ..Self::default()
        }
    }
}

/// The clock that drives lockstep or real-time runs of separate processes.
pub struct Clock {
    node: Node,
    ticks: Publisher<ClockTick>,
    done: Subscriber<StepDone>,
    participants: usize,
    timeout: Duration,
    counts: HashMap<u32, [u64; TOPIC_SLOTS]>,
    names: HashMap<u32, String>,
    retire: Retire,
    retired: HashSet<u32>,
    /// Answers of a step later than the one being collected.
    early: Vec<StepDone>,
}

/// How often a lockstep step that waits for answers looks for participants retired meanwhile.
const RETIRE_LOOK: Duration = Duration::from_millis(20);

/// Participants the clock stops waiting for (a service killed by a fault, or whose process
/// died): from the next tick on, or, in lockstep, within the step it waits for. What they
/// published before still counts in the watermarks.
#[derive(Debug, Clone, Default)]
pub struct Retire(std::sync::Arc<RetireQueue>);

#[derive(Debug, Default)]
struct RetireQueue {
    /// Set when `ids` holds something: the clock looks at it once a step, and takes the
    /// lock only then.
    pending: std::sync::atomic::AtomicBool,
    ids: std::sync::Mutex<Vec<u32>>,
}

impl Retire {
    /// Stop waiting for the participant `name`.
    pub fn retire(&self, name: &str) {
        self.0
            .ids
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push(crate::node::node_id(name));
        self.0.pending.store(true, Ordering::Release);
    }
}

/// What the steps of one lockstep run build up: its report, when they began, and the
/// answers of the step in progress (reused from step to step).
struct RunSteps {
    report: ClockReport,
    run_start: Instant,
    local_answers: Vec<(u32, [u64; TOPIC_SLOTS])>,
    answered: HashSet<u32>,
}

impl RunSteps {
    fn begin(spec: &RunSpec, participants: usize) -> Self {
        Self {
            local_answers: Vec::new(),
            report: ClockReport::for_steps(spec),
            run_start: Instant::now(),
            answered: HashSet::with_capacity(participants),
        }
    }
}

impl std::fmt::Debug for Clock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Clock")
            .field("participants", &self.participants)
            .finish()
    }
}

impl Clock {
    /// A clock on `bus` that waits for `participants` participants.
    pub fn new(bus: &crate::Bus, participants: usize, timeout: Duration) -> Result<Self, BusError> {
        let node = Node::new(bus, "clock")?;
        let ticks = node.publisher(TICK)?;
        let done = node.subscriber(STEP_DONE)?;
        Ok(Self {
            node,
            ticks,
            done,
            participants,
            timeout,
            counts: HashMap::new(),
            names: HashMap::new(),
            retire: Retire::default(),
            retired: HashSet::new(),
            early: Vec::new(),
        })
    }

    /// A handle to retire participants while a run goes on (see [`Retire`]).
    pub fn retire_handle(&self) -> Retire {
        self.retire.clone()
    }

    fn take_retired(&mut self) {
        if !self.retire.0.pending.swap(false, Ordering::Acquire) {
            return;
        }
        let mut q = self.retire.0.ids.lock().unwrap_or_else(|p| p.into_inner());
        self.retired.extend(q.drain(..));
    }

    /// Participants still answering.
    fn expected(&self) -> usize {
        self.participants.saturating_sub(self.retired.len())
    }

    /// Names the participants expected, so that a timeout can say who did not answer.
    pub fn with_names<'a>(mut self, names: impl IntoIterator<Item = &'a str>) -> Self {
        self.names = names
            .into_iter()
            .map(|n| (crate::node::node_id(n), n.to_string()))
            .collect();
        self
    }

    /// The joined participants not in `answered`, by name where known.
    fn missing(&self, answered: &HashSet<u32>) -> String {
        let mut out: Vec<String> = self
            .counts
            .keys()
            .filter(|id| !answered.contains(id) && !self.retired.contains(id))
            .map(|id| self.name_of(*id))
            .collect();
        out.sort();
        out.join(", ")
    }

    /// Who has not joined: the named participants missing ("missing 'devices', 'motor'"),
    /// or, when the clock was not told their names, how many are missing and who has joined.
    fn not_joined(&self) -> String {
        if self.names.is_empty() {
            let mut joined: Vec<String> = self.counts.keys().map(|id| self.name_of(*id)).collect();
            joined.sort();
            let joined = if joined.is_empty() {
                "none".to_string()
            } else {
                joined.join(", ")
            };
            return format!(
                "{} missing, not named (the clock was given no names); joined: {joined}",
                self.participants.saturating_sub(self.counts.len())
            );
        }
        let mut out: Vec<&str> = self
            .names
            .iter()
            .filter(|(id, _)| !self.counts.contains_key(id))
            .map(|(_, n)| n.as_str())
            .collect();
        out.sort_unstable();
        let named: Vec<String> = out.iter().map(|n| format!("'{n}'")).collect();
        format!("missing {}", named.join(", "))
    }

    /// Waits until every participant has joined and every publisher of a participant knows
    /// a subscriber on each topic another participant subscribes to: a message sent before
    /// its route exists would be lost, and its subscriber would wait for it forever.
    pub fn wait_ready(&mut self) -> Result<(), BusError> {
        self.wait_ready_with(&mut |_| {})
    }

    /// [`Clock::wait_ready`], taking the joins `join` pushes before each look at the
    /// answers as if they had come over the bus (the services the clock's own thread hosts
    /// join this way, again and again, as a participant in another process does, so that
    /// their route masks stay current).
    fn wait_ready_with(
        &mut self,
        join: &mut dyn FnMut(&mut Vec<StepDone>),
    ) -> Result<(), BusError> {
        let start = Instant::now();
        self.node.heartbeat(0, NodeStateCode::Starting, true)?;
        let mut masks: HashMap<u32, (u32, u32, u32)> = HashMap::new();
        let mut local = Vec::new();
        loop {
            self.take_retired();
            if let Some(&id) = self.retired.iter().min() {
                return Err(BusError::RetiredBeforeStart {
                    name: self.name_of(id),
                });
            }
            let joined = self.counts.len() >= self.participants;
            let unmatched = if joined {
                self.unmatched(&masks)
            } else {
                Vec::new()
            };
            if joined && unmatched.is_empty() {
                tracing::debug!(
                    joined_s = start.elapsed().as_secs_f64(),
                    "lockstep participants joined"
                );
                return Ok(());
            }
            let left = self.timeout.saturating_sub(start.elapsed());
            if left.is_zero() {
                let what = if !joined {
                    format!(
                        "{} participants to join ({} joined; {})",
                        self.participants,
                        self.counts.len(),
                        self.not_joined()
                    )
                } else {
                    format!(
                        "the routes of the joined participants ({})",
                        unmatched.join("; ")
                    )
                };
                return Err(BusError::Timeout {
                    what,
                    waited_ms: self.timeout.as_millis() as u64,
                });
            }
            join(&mut local);
            let received = self
                .done
                .recv_timeout(left.min(join_every(start.elapsed())))?;
            for d in local.drain(..).chain(received) {
                // With the participants named, only they join: a stray node (one the runner
                // did not count) must not take the place of one still starting.
                let expected = self.names.is_empty() || self.names.contains_key(&d.node);
                if d.step == READY_STEP && expected {
                    self.counts.insert(d.node, d.published);
                    masks.insert(d.node, (d.publishes, d.subscribes, d.matched));
                }
            }
        }
    }

    fn name_of(&self, id: u32) -> String {
        match self.names.get(&id) {
            Some(n) => format!("'{n}'"),
            None => format!("node {id:08x}"),
        }
    }

    /// Per participant and topic it publishes that another participant subscribes to, but
    /// whose publisher knows no subscriber yet: "'motor' publishes motor/cmd ('devices'
    /// subscribes), no route yet".
    fn unmatched(&self, masks: &HashMap<u32, (u32, u32, u32)>) -> Vec<String> {
        let clock_topics = (1u32 << TICK.index) | (1 << STEP_DONE.index) | (1 << HEARTBEAT.index);
        let mut out = Vec::new();
        for (&id, &(publishes, _, matched)) in masks {
            let owed = publishes & !matched & !clock_topics;
            for t in (0..TOPIC_SLOTS).filter(|t| owed & (1 << t) != 0) {
                let mut subs: Vec<String> = masks
                    .iter()
                    .filter(|(&other, m)| other != id && m.1 & (1 << t) != 0)
                    .map(|(&other, _)| self.name_of(other))
                    .collect();
                if !subs.is_empty() {
                    subs.sort();
                    let topic = TOPICS.get(t).map_or("?", |i| i.name);
                    out.push(format!(
                        "{} publishes {topic} ({} subscribes), no route yet",
                        self.name_of(id),
                        subs.join(", ")
                    ));
                }
            }
        }
        out.sort();
        out
    }

    /// The participants' counts summed, topic by topic: of those in `only`, or of all.
    fn watermarks(&self, only: Option<&HashSet<u32>>) -> [u64; TOPIC_SLOTS] {
        let mut w = [0u64; TOPIC_SLOTS];
        for (id, counts) in &self.counts {
            if only.is_none_or(|o| o.contains(id)) {
                add_counts(&mut w, counts);
            }
        }
        w
    }

    fn send_tick(
        &mut self,
        step: u64,
        now_ns: u64,
        dt_ns: u64,
        mode: ClockMode,
    ) -> Result<ClockTick, BusError> {
        let tick = tick_at(step, now_ns, dt_ns, mode, self.watermarks(None));
        self.ticks.publish(now_ns, tick)?;
        Ok(tick)
    }

    /// Waits until every participant still expected has answered `step` (those in
    /// `answered` have), taking each answer's counts; fails after `spec.timeout` from
    /// `since`, naming who did not answer.
    fn collect(
        &mut self,
        step: u64,
        answered: &mut HashSet<u32>,
        since: Instant,
        spec: &RunSpec,
    ) -> Result<(), BusError> {
        // Answers of a later step that came first (one hop: the other process may be a
        // step ahead, and a subscriber need not hand out several publishers' messages in
        // the order they were sent).
        let later = |d: &StepDone| d.step > step && d.step != READY_STEP && d.step != STOP_STEP;
        for d in std::mem::take(&mut self.early) {
            if d.step == step {
                self.take_answer(d, answered);
            } else if later(&d) {
                self.early.push(d);
            }
        }
        while answered.len() < self.expected() {
            let left = spec.timeout.saturating_sub(since.elapsed());
            // Waits in slices, so that a participant retired during the step (its
            // process died) is not waited for until the timeout.
            match self.done.recv_timeout(left.min(RETIRE_LOOK))? {
                Some(d) if later(&d) => self.early.push(d),
                Some(d) if d.step == step => self.take_answer(d, answered),
                Some(_) => {}
                None if left > RETIRE_LOOK => {
                    self.take_retired();
                    answered.retain(|id| !self.retired.contains(id));
                }
                None => {
                    return Err(BusError::Timeout {
                        what: format!(
                            "step-done of step {step} ({} of {} answered; missing {})",
                            answered.len(),
                            self.expected(),
                            self.missing(answered)
                        ),
                        waited_ms: spec.timeout.as_millis() as u64,
                    })
                }
            }
        }
        Ok(())
    }

    /// Takes `d`, an answer of the step being collected, unless it is from a participant
    /// that has not joined or is retired.
    fn take_answer(&mut self, d: StepDone, answered: &mut HashSet<u32>) {
        if self.counts.contains_key(&d.node) && !self.retired.contains(&d.node) {
            answered.insert(d.node);
            self.counts.insert(d.node, d.published);
        }
    }

    /// Runs `spec.steps` lockstep steps, then stops the participants.
    pub fn run_lockstep(&mut self, spec: &RunSpec) -> Result<ClockReport, BusError> {
        self.run_lockstep_until(spec, |_| Ok(false))
    }

    /// Runs lockstep steps until `spec.steps` or until `done(step)` says so after a step
    /// (every participant has answered it, so what they published in it has arrived).
    pub fn run_lockstep_until(
        &mut self,
        spec: &RunSpec,
        done: impl FnMut(u64) -> Result<bool, BusError>,
    ) -> Result<ClockReport, BusError> {
        self.wait_ready()?;
        self.lockstep_steps(spec, done, |_, _| Ok(()))
    }

    /// As [`Clock::run_lockstep_until`], with `members` stepped on the clock's own thread:
    /// each step, after the tick is sent and before the answers are collected, as one more
    /// process would, but without a wake of its own in either direction. A layout whose
    /// runner hosts one of its processes this way has one process fewer to schedule per
    /// step; on two cores that decides whether the others can wait by spinning. The
    /// members are full participants: they join, answer every step and count in the
    /// watermarks, so the run is the same.
    ///
    /// With `one_hop`, every participant not hosted here is of one other process, and the
    /// step costs one crossing instead of two: the clock ticks step k+1
    /// ([`ClockMode::LockstepOneHop`]) as soon as its members have run step k, and waits
    /// for the other process's answer of step k only before its members run step k+1. The
    /// two processes then run each step at the same time, each on the other's counts of
    /// the step before, so every step sees the same messages as in the star. `done(step)`
    /// is then asked before the other process has answered `step`: what ends the run
    /// must come from the members (the report's `RunDone`), and the caller keeps the
    /// `kill_service` faults, which retire participants at a given step, to the star. A run
    /// that ends waits for the other process's last answer before the stop tick.
    pub fn run_lockstep_hosting(
        &mut self,
        spec: &RunSpec,
        members: &mut [(Node, Box<dyn Service>)],
        one_hop: bool,
        done: impl FnMut(u64) -> Result<bool, BusError>,
    ) -> Result<ClockReport, RunError> {
        let mut refs: Vec<(&mut Node, &mut dyn Service)> = members
            .iter_mut()
            .map(|(n, s)| (n, s.as_mut() as &mut dyn Service))
            .collect();
        for (node, _) in refs.iter_mut() {
            node.heartbeat(0, NodeStateCode::Starting, true)?;
        }
        // Their joins and step-dones need not cross the bus (nor their step-done
        // publishers be made: on iceoryx2 that was a third of a two-process run's
        // start-up): the clock takes each member's counts and masks straight from its
        // node, as it would take them from its message.
        {
            let refs = &refs;
            self.wait_ready_with(&mut |joins| {
                joins.extend(refs.iter().map(|(node, _)| step_done(node, 0, READY_STEP)));
            })?;
        }
        for (node, _) in refs.iter_mut() {
            node.set_lockstep(true, spec.timeout);
        }
        let heartbeat_every = (1_000_000_000 / spec.dt_ns.max(1)).max(1);
        let hosted: HashSet<u32> = if one_hop {
            refs.iter().map(|(node, _)| node.id()).collect()
        } else {
            HashSet::new()
        };
        let step = |tick: &ClockTick, answers: &mut Vec<(u32, [u64; TOPIC_SLOTS])>| {
            step_members(
                &mut refs,
                tick,
                &tick.watermarks,
                heartbeat_every,
                true,
                |_, node| {
                    answers.push((node.id(), node.published_counts()));
                    Ok(())
                },
            )
        };
        let report = if one_hop {
            self.one_hop_steps(spec, &hosted, done, step)?
        } else {
            self.lockstep_steps(spec, done, step)?
        };
        finish_members(&mut refs, report.steps, report.steps * spec.dt_ns, true)?;
        Ok(report)
    }

    /// The steps of a lockstep run (after the join) and the stop tick; `local` runs on
    /// each tick right after it is sent, and pushes the answers (node id, published
    /// counts) of the participants it stepped.
    fn lockstep_steps<E: From<BusError>>(
        &mut self,
        spec: &RunSpec,
        mut done: impl FnMut(u64) -> Result<bool, BusError>,
        mut local: impl FnMut(&ClockTick, &mut Vec<(u32, [u64; TOPIC_SLOTS])>) -> Result<(), E>,
    ) -> Result<ClockReport, E> {
        let mut run = RunSteps::begin(spec, self.participants);
        for step in 0..spec.steps {
            let now_ns = step * spec.dt_ns;
            let sent = Instant::now();
            self.take_retired();
            let tick = self.send_tick(step, now_ns, spec.dt_ns, ClockMode::Lockstep)?;
            run.answered.clear();
            local(&tick, &mut run.local_answers)?;
            self.take_local(&mut run.local_answers, &mut run.answered);
            self.collect(step, &mut run.answered, sent, spec)?;
            self.stepped(&mut run.report, step, now_ns, sent, spec)?;
            run.report.steps += 1;
            if done(step)? {
                break;
            }
        }
        Ok(self.end_steps(run, spec)?)
    }

    /// Ends a lockstep run's steps: the report's wall time, then the stop tick.
    fn end_steps(&mut self, run: RunSteps, spec: &RunSpec) -> Result<ClockReport, BusError> {
        let mut report = run.report;
        report.wall_s = run.run_start.elapsed().as_secs_f64();
        tracing::debug!(
            steps = report.steps,
            wall_s = report.wall_s,
            "lockstep steps done"
        );
        let end = report.steps * spec.dt_ns;
        self.send_tick(STOP_STEP, end, spec.dt_ns, ClockMode::Lockstep)?;
        Ok(report)
    }

    /// The steps of a one-hop run (see [`Clock::run_lockstep_hosting`]) and the stop tick:
    /// `local` steps the members of `hosted` on each step's tick (with every participant's
    /// counts), the other process gets the tick of step k+1 (with only the members'
    /// counts) as soon as they have run step k.
    fn one_hop_steps(
        &mut self,
        spec: &RunSpec,
        hosted: &HashSet<u32>,
        mut done: impl FnMut(u64) -> Result<bool, BusError>,
        mut local: impl FnMut(&ClockTick, &mut Vec<(u32, [u64; TOPIC_SLOTS])>) -> Result<(), RunError>,
    ) -> Result<ClockReport, RunError> {
        let mut run = RunSteps::begin(spec, self.participants);
        let mode = ClockMode::LockstepOneHop;
        self.take_retired();
        if spec.steps > 0 {
            let first = tick_at(0, 0, spec.dt_ns, mode, self.watermarks(Some(hosted)));
            self.publish_tick(first)?;
        }
        let mut last = None;
        for step in 0..spec.steps {
            let now_ns = step * spec.dt_ns;
            let started = Instant::now();
            if step > 0 {
                // `answered` holds the members' answers of the step before.
                self.collect(step - 1, &mut run.answered, started, spec)?;
            }
            let tick = tick_at(step, now_ns, spec.dt_ns, mode, self.watermarks(None));
            local(&tick, &mut run.local_answers)?;
            run.answered.clear();
            self.take_local(&mut run.local_answers, &mut run.answered);
            self.stepped(&mut run.report, step, now_ns, started, spec)?;
            run.report.steps += 1;
            last = Some(step);
            if done(step)? || step + 1 == spec.steps {
                break;
            }
            self.take_retired();
            let next = tick_at(
                step + 1,
                now_ns + spec.dt_ns,
                spec.dt_ns,
                mode,
                self.watermarks(Some(hosted)),
            );
            self.publish_tick(next)?;
        }
        if let Some(step) = last {
            // The other process's last step: what it published in it is in before the end.
            self.collect(step, &mut run.answered, Instant::now(), spec)?;
        }
        Ok(self.end_steps(run, spec)?)
    }

    /// Takes the answers of the members the clock's thread stepped.
    fn take_local(
        &mut self,
        answers: &mut Vec<(u32, [u64; TOPIC_SLOTS])>,
        answered: &mut HashSet<u32>,
    ) {
        for (id, counts) in answers.drain(..) {
            if self.counts.contains_key(&id) && !self.retired.contains(&id) {
                answered.insert(id);
                self.counts.insert(id, counts);
            }
        }
    }

    /// Notes a step that began at `began` in `report`, with the clock's heartbeat when due.
    fn stepped(
        &mut self,
        report: &mut ClockReport,
        step: u64,
        now_ns: u64,
        began: Instant,
        spec: &RunSpec,
    ) -> Result<(), BusError> {
        report.step_ns.push(began.elapsed().as_nanos() as u64);
        if step.is_multiple_of(spec.heartbeat_every) {
            self.node.heartbeat(now_ns, NodeStateCode::Running, true)?;
        }
        Ok(())
    }

    fn publish_tick(&mut self, tick: ClockTick) -> Result<(), BusError> {
        self.ticks.publish(tick.header.time_ns, tick)
    }

    /// Real-time mode: ticks at a fixed wall-clock rate whatever the participants do; a step
    /// whose answers are not all in when the next tick is due counts as missed, and so does
    /// a tick the clock itself sends more than one period late.
    pub fn run_realtime(&mut self, spec: &RunSpec) -> Result<ClockReport, BusError> {
        self.run_realtime_until(spec, |_| Ok(false))
    }

    /// As [`Self::run_realtime`], stopping early when `done(step)` says so after a step.
    pub fn run_realtime_until(
        &mut self,
        spec: &RunSpec,
        mut done: impl FnMut(u64) -> Result<bool, BusError>,
    ) -> Result<ClockReport, BusError> {
        self.wait_ready()?;
        let period = Duration::from_nanos(spec.dt_ns);
        let mut report = ClockReport::default();
        let start = Instant::now();
        let mut answered: HashSet<u32> = HashSet::new();
        for step in 0..spec.steps {
            let due = start + period * step as u32;
            wait_until(due);
            let late = Instant::now().saturating_duration_since(due);
            report.tick_lateness_ns.push(late.as_nanos() as u64);
            let before = report.missed;
            if late > period {
                report.missed += 1;
            }
            if step > 0 && answered.len() < self.expected() {
                report.missed += 1;
            }
            crate::link::DEADLINE_MISSES.fetch_add(report.missed - before, Ordering::Relaxed);
            answered.clear();
            self.take_retired();
            self.send_tick(step, step * spec.dt_ns, spec.dt_ns, ClockMode::RealTime)?;
            let next_due = due + period;
            // Collect answers until shortly before the next tick is due.
            loop {
                let left = next_due.saturating_duration_since(Instant::now());
                if left < Duration::from_micros(200) || answered.len() >= self.expected() {
                    break;
                }
                match self.done.recv_timeout(left - Duration::from_micros(150))? {
                    Some(d) if d.step == step && !self.retired.contains(&d.node) => {
                        answered.insert(d.node);
                    }
                    Some(_) => {}
                    None => break,
                }
            }
            report.steps += 1;
            if done(step)? {
                break;
            }
        }
        if answered.len() < self.expected() {
            report.missed += 1;
            crate::link::DEADLINE_MISSES.fetch_add(1, Ordering::Relaxed);
        }
        report.wall_s = start.elapsed().as_secs_f64();
        self.send_tick(
            STOP_STEP,
            report.steps * spec.dt_ns,
            spec.dt_ns,
            ClockMode::RealTime,
        )?;
        Ok(report)
    }
}

fn tick_at(
    step: u64,
    now_ns: u64,
    dt_ns: u64,
    mode: ClockMode,
    watermarks: [u64; TOPIC_SLOTS],
) -> ClockTick {
    ClockTick {
        header: Header::at(now_ns),
        step,
        dt_ns,
        mode: mode.code(),
        watermarks,
    }
}

/// Sleeps coarsely, then spins the last stretch, to hit `due` within microseconds.
pub fn wait_until(due: Instant) {
    loop {
        let now = Instant::now();
        if now >= due {
            return;
        }
        let left = due - now;
        if left > Duration::from_micros(1500) {
            std::thread::sleep(left - Duration::from_micros(1000));
        } else {
            std::hint::spin_loop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Bus;

    /// A participant that does nothing in its steps.
    struct Idle;

    impl Service for Idle {
        fn step(&mut self, _: &StepCtx) -> Result<(), ServiceError> {
            Ok(())
        }
    }

    /// Participants `names` on `bus`, each in a thread of its own, waiting at most
    /// `timeout` for the clock.
    fn join(
        bus: &Bus,
        names: &[&str],
        timeout: Duration,
    ) -> Vec<std::thread::JoinHandle<Result<ParticipantReport, RunError>>> {
        names
            .iter()
            .map(|name| {
                let mut node = Node::new(bus, name).expect("node");
                std::thread::spawn(move || run_participant(&mut node, &mut Idle, timeout))
            })
            .collect()
    }

    /// A clock on `bus` for the participants `names` (as many as there are names), waiting
    /// `wait` for them.
    fn named_clock(bus: &Bus, names: &[&str], wait: Duration) -> Clock {
        Clock::new(bus, names.len(), wait)
            .expect("clock")
            .with_names(names.iter().copied())
    }

    #[test]
    fn a_join_timeout_names_the_participants_that_did_not_join() {
        let bus = Bus::in_process();
        let wait = Duration::from_millis(300);
        let mut clock = named_clock(&bus, &["physics", "devices", "motor", "report"], wait);
        let joined = join(&bus, &["physics", "report"], wait);
        let e = clock.wait_ready().expect_err("two never join").to_string();
        assert!(
            e.contains("4 participants to join (2 joined; missing 'devices', 'motor')"),
            "{e}"
        );
        assert!(!e.contains("'physics'") && !e.contains("'report'"), "{e}");
        for t in joined {
            // They give up on the first tick in turn.
            let e = t.join().expect("thread").expect_err("no tick").to_string();
            assert!(e.contains("first tick"), "{e}");
        }
    }

    #[test]
    fn a_join_timeout_of_an_unnamed_clock_says_how_many_are_missing_and_who_joined() {
        let bus = Bus::in_process();
        let wait = Duration::from_millis(300);
        let mut clock = Clock::new(&bus, 3, wait).expect("clock");
        let joined = join(&bus, &["physics"], wait);
        let e = clock.wait_ready().expect_err("two never join").to_string();
        let id = crate::node::node_id("physics");
        assert!(
            e.contains(&format!(
                "3 participants to join (1 joined; 2 missing, not named (the clock was given no names); joined: node {id:08x})"
            )),
            "{e}"
        );
        for t in joined {
            let _ = t.join().expect("thread");
        }
    }

    /// What a member of the in-thread loop saw: the steps it was given and whether it
    /// was finished.
    #[derive(Default)]
    struct Seen {
        steps: Vec<(u64, u64, u64)>,
        finished: bool,
    }

    /// An in-thread member that notes what it sees, fails at step `fail_at` and sets `done`
    /// in step `done_at`.
    struct Noting {
        seen: Arc<std::sync::Mutex<Seen>>,
        fail_at: Option<u64>,
        done_at: Option<(u64, Arc<AtomicBool>)>,
    }

    impl Service for Noting {
        fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
            self.seen
                .lock()
                .expect("lock")
                .steps
                .push((ctx.step, ctx.now_ns, ctx.dt_ns));
            if self.fail_at == Some(ctx.step) {
                return Err("the test's failure".into());
            }
            if let Some((at, done)) = &self.done_at {
                if *at == ctx.step {
                    done.store(true, Ordering::Relaxed);
                }
            }
            Ok(())
        }

        fn finish(&mut self) -> Result<(), ServiceError> {
            self.seen.lock().expect("lock").finished = true;
            Ok(())
        }
    }

    type Members = Vec<(Node, Box<dyn Service>)>;

    /// In-thread members `names` on `bus`, each noting what it sees.
    fn noting(bus: &Bus, names: &[&str]) -> (Members, Vec<Arc<std::sync::Mutex<Seen>>>) {
        let mut members: Members = Vec::new();
        let mut seen = Vec::new();
        for name in names {
            let s = Arc::new(std::sync::Mutex::new(Seen::default()));
            let svc = Noting {
                seen: Arc::clone(&s),
                fail_at: None,
                done_at: None,
            };
            members.push((Node::new(bus, name).expect("node"), Box::new(svc)));
            seen.push(s);
        }
        (members, seen)
    }

    fn steps_of(seen: &std::sync::Mutex<Seen>) -> Vec<u64> {
        seen.lock()
            .expect("lock")
            .steps
            .iter()
            .map(|s| s.0)
            .collect()
    }

    #[test]
    fn in_thread_every_member_steps_on_the_loops_time_and_is_finished() {
        let bus = Bus::in_process();
        let (mut members, seen) = noting(&bus, &["a", "b"]);
        let calls = std::cell::Cell::new(Vec::new());
        let mut plan = InThread::new(20_000_000, 4);
        plan.after_step = Some(Box::new(|ctx: &StepCtx| {
            let mut v = calls.take();
            v.push(ctx.step);
            calls.set(v);
        }));
        assert_eq!(run_in_thread(&mut members, plan).expect("run"), 4);
        let want: Vec<(u64, u64, u64)> = (0..4).map(|k| (k, k * 20_000_000, 20_000_000)).collect();
        for s in &seen {
            let s = s.lock().expect("lock");
            assert_eq!(s.steps, want);
            assert!(s.finished);
        }
        assert_eq!(calls.take(), vec![0, 1, 2, 3], "after_step once per step");
    }

    #[test]
    fn in_thread_a_killed_member_stops_at_its_time_and_the_others_go_on() {
        let bus = Bus::in_process();
        let (mut members, seen) = noting(&bus, &["sail", "pid", "report"]);
        let mut plan = InThread::new(10, 10);
        // sail from 35 ns (steps 0..=3 run), pid never; report past the list's end.
        plan.stop_at_ns = vec![35, u64::MAX];
        assert_eq!(run_in_thread(&mut members, plan).expect("run"), 10);
        assert_eq!(steps_of(&seen[0]), vec![0, 1, 2, 3]);
        assert_eq!(steps_of(&seen[1]), (0..10).collect::<Vec<_>>());
        assert_eq!(steps_of(&seen[2]), (0..10).collect::<Vec<_>>());
        // A killed member is still finished (its files flushed), as before.
        assert!(seen[0].lock().expect("lock").finished);
    }

    #[test]
    fn in_thread_a_member_ends_the_run_after_the_step_it_says_done_in() {
        let bus = Bus::in_process();
        let (mut members, seen) = noting(&bus, &["physics", "report", "recorder"]);
        let done = Arc::new(AtomicBool::new(false));
        let s = Arc::new(std::sync::Mutex::new(Seen::default()));
        members[1].1 = Box::new(Noting {
            seen: Arc::clone(&s),
            fail_at: None,
            done_at: Some((6, Arc::clone(&done))),
        });
        let mut plan = InThread::new(10, 1000);
        plan.done = Some(done);
        assert_eq!(run_in_thread(&mut members, plan).expect("run"), 7);
        // The step it said so in is whole: the members after it step too.
        assert_eq!(steps_of(&seen[2]), (0..7).collect::<Vec<_>>());
        assert_eq!(steps_of(&s), (0..7).collect::<Vec<_>>());
        assert!(seen[0].lock().expect("lock").finished);
    }

    #[test]
    fn in_thread_a_failing_member_is_named_with_its_step_and_the_run_stops_there() {
        let bus = Bus::in_process();
        let (mut members, seen) = noting(&bus, &["physics", "motor", "report"]);
        let s = Arc::new(std::sync::Mutex::new(Seen::default()));
        members[1].1 = Box::new(Noting {
            seen: Arc::clone(&s),
            fail_at: Some(3),
            done_at: None,
        });
        let e = run_in_thread(&mut members, InThread::new(10, 100)).expect_err("motor fails");
        let text = e.to_string();
        assert!(text.contains("service 'motor' failed at step 3"), "{text}");
        assert!(text.contains("the test's failure"), "{text}");
        assert_eq!(steps_of(&seen[0]), vec![0, 1, 2, 3]);
        // The member after it does not step in the failed step.
        assert_eq!(steps_of(&seen[2]), vec![0, 1, 2]);
    }

    #[test]
    fn in_thread_heartbeats_only_when_asked_at_the_start_and_every_k_steps() {
        let bus = Bus::in_process();
        let beats = |every: Option<u64>| {
            let (mut members, _) = noting(&bus, &["a"]);
            let mut plan = InThread::new(10, 10);
            plan.heartbeat_every = every;
            run_in_thread(&mut members, plan).expect("run");
            members[0].0.published_counts()[HEARTBEAT.index]
        };
        assert_eq!(beats(None), 0);
        // At the start, then after steps 4 and 8.
        assert_eq!(beats(Some(4)), 3);
        assert_eq!(beats(Some(1)), 10);
    }

    /// A participant whose step fails at `at`: its thread ends there, unanswering.
    struct FailsAt {
        at: u64,
        ctx: Vec<(u64, u64, u64)>,
    }

    impl Service for FailsAt {
        fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
            self.ctx.push((ctx.step, ctx.now_ns, ctx.dt_ns));
            if ctx.step == self.at {
                return Err("the test's failure".into());
            }
            Ok(())
        }
    }

    #[test]
    fn a_participant_that_stops_answering_is_named_by_the_step_timeout() {
        let bus = Bus::in_process();
        let wait = Duration::from_secs(10);
        let mut clock = named_clock(&bus, &["steady", "flaky"], wait);
        // The steady one gives up 2 s after the clock stops ticking.
        let steady = join(&bus, &["steady"], Duration::from_secs(2));
        let mut node = Node::new(&bus, "flaky").expect("node");
        let flaky = std::thread::spawn(move || {
            let mut svc = FailsAt {
                at: 3,
                ctx: Vec::new(),
            };
            let r = run_participant(&mut node, &mut svc, Duration::from_secs(10));
            (r, svc.ctx)
        });
        let mut spec = RunSpec::new(20_000_000, 50);
        spec.timeout = Duration::from_millis(400);
        let e = clock
            .run_lockstep(&spec)
            .expect_err("flaky stopped")
            .to_string();
        assert!(e.contains("step-done of step 3"), "{e}");
        assert!(e.contains("1 of 2 answered; missing 'flaky'"), "{e}");
        let (r, ctx) = flaky.join().expect("thread");
        let e = r.expect_err("its step failed").to_string();
        assert!(e.contains("'flaky'") && e.contains("step 3"), "{e}");
        // Time is the clock's: step k at k * dt, from step 0.
        let want: Vec<(u64, u64, u64)> = (0..=3).map(|k| (k, k * 20_000_000, 20_000_000)).collect();
        assert_eq!(ctx, want);
        drop(clock);
        for t in steady {
            let _ = t.join().expect("thread");
        }
    }

    #[test]
    fn a_retired_participant_is_not_waited_for() {
        let bus = Bus::in_process();
        let wait = Duration::from_secs(10);
        let mut clock = named_clock(&bus, &["steady", "gone"], wait);
        let retire = clock.retire_handle();
        let steady = join(&bus, &["steady"], wait);
        let mut node = Node::new(&bus, "gone").expect("node");
        let gone = std::thread::spawn(move || {
            let mut svc = FailsAt {
                at: 2,
                ctx: Vec::new(),
            };
            run_participant(&mut node, &mut svc, Duration::from_secs(10))
        });
        // Its end is told to the clock (as the supervisor or the peer watch tells a lost
        // process): the step it misses is not waited for to the timeout, and the run goes on
        // without it.
        let told = std::thread::spawn(move || {
            let r = gone.join().expect("thread");
            retire.retire("gone");
            r
        });
        let mut spec = RunSpec::new(20_000_000, 10);
        spec.timeout = Duration::from_secs(30);
        let report = clock.run_lockstep(&spec).expect("the run goes on");
        assert_eq!(report.steps, 10);
        assert!(told.join().expect("thread").is_err(), "its step 2 failed");
        for t in steady {
            assert_eq!(t.join().expect("thread").expect("participant").steps, 10);
        }
    }

    #[test]
    fn every_participant_joined_runs_and_stops() {
        let bus = Bus::in_process();
        let wait = Duration::from_secs(10);
        let mut clock = named_clock(&bus, &["a", "b"], wait);
        let joined = join(&bus, &["a", "b"], wait);
        let report = clock
            .run_lockstep(&RunSpec::new(1_000_000, 5))
            .expect("run");
        assert_eq!(report.steps, 5);
        for t in joined {
            assert_eq!(t.join().expect("thread").expect("participant").steps, 5);
        }
    }
}
