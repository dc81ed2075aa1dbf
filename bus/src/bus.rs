//! The bus handle: one per process (or per test), opened on the backend chosen at start-up.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use sailbench_bus_schema::{Message, Topic};

use crate::config::{BackendKind, BusConfig};
use crate::fault::{LinkLoss, LossState};
use crate::inproc::InProcess;
use crate::port::PubInner;
use crate::stats::BusStats;
use crate::transport::{refuse, AnySub, Backend, Transport};
use crate::zenoh_backend::{AnySubPort, RawMessage};
use crate::BusError;

struct Inner {
    config: BusConfig,
    backend: Backend,
    /// Topics (bits by index) kept in this handle (see [`Bus::open_keeping_local`]): its
    /// ports on them meet in `queues`, and the transport carries them only to other
    /// processes' subscribers. None on a transport of one process, which is all queues.
    local: u32,
    queues: InProcess,
    stats: Arc<BusStats>,
    /// Injected loss per topic index, with its seed and the subscribers made so far.
    losses: Mutex<Vec<(usize, LinkLoss, u64)>>,
}

/// A handle on the bus. Cheap to clone; every clone talks over the same backend instance.
#[derive(Clone)]
pub struct Bus {
    inner: Arc<Inner>,
}

impl std::fmt::Debug for Bus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bus")
            .field("backend", &self.kind().name())
            .field("rig", &self.inner.config.rig)
            .finish()
    }
}

impl Bus {
    /// Opens the backend `config` names. `process` names this process on the backend
    /// (the iceoryx2 node name).
    pub fn open(config: &BusConfig, process: &str) -> Result<Self, BusError> {
        Self::open_keeping_local(config, process, 0)
    }

    /// As [`Bus::open`], with the topics of `local` (bits by topic index) kept in this
    /// handle. The caller knows that no other process publishes them and, on zenoh, that
    /// no lockstep participant of another process subscribes to them (a layout knows what
    /// each of its processes publishes and subscribes to). Its subscribers on them read
    /// only what its own publishers send, through in-process queues; its publishers send
    /// to those queues and, only while another process listens (a peer of the layout on
    /// iceoryx2, a tool looking on), on the backend as well. Between the services of one
    /// process a message then costs what it costs in one process, not a shared-memory
    /// loan, send and receive, or a zenoh put through the session's routing
    /// (BENCHMARKS.md, "A process's own topics stay in the process"). The lockstep topics
    /// (`sys/`) always travel on the backend. On zenoh a kept topic's publisher counts as
    /// routed at once for the clock: no participant elsewhere waits for it. Ignored in
    /// one process, where every topic is local already.
    pub fn open_keeping_local(
        config: &BusConfig,
        process: &str,
        local: u32,
    ) -> Result<Self, BusError> {
        config.validate()?;
        let backend = Backend::open(config, process)?;
        Ok(Self::with_backend(config.clone(), backend, local))
    }

    /// A handle on `backend` keeping the topics of `local` (none on a transport of one
    /// process, which keeps them all; never the lockstep topics), with queues, statistics
    /// and losses of its own.
    fn with_backend(config: BusConfig, backend: Backend, local: u32) -> Self {
        let local = if backend.one_process() {
            0
        } else {
            local & !sailbench_bus_schema::sys_mask()
        };
        Self {
            inner: Arc::new(Inner {
                config,
                backend,
                local,
                queues: InProcess::new(),
                stats: Arc::new(BusStats::default()),
                losses: Mutex::new(Vec::new()),
            }),
        }
    }

    /// Another handle on this handle's zenoh session, keeping the topics of `local` (as
    /// [`Bus::open_keeping_local`] does) for the services of `process` that it carries:
    /// the services a runner steps itself then reach the other processes through the
    /// runner's own session, as the runner's clock does, and what they publish reaches the
    /// runner's own subscribers at once. Its ports, hub and statistics are its own. Only
    /// on zenoh: an iceoryx2 handle opens a node of its own ([`Bus::open_keeping_local`]).
    pub fn sharing_session(&self, process: &str, local: u32) -> Result<Self, BusError> {
        let Some(shared) = self.inner.backend.share() else {
            return Err(refuse(
                self.kind(),
                &format!("zenoh (process '{process}' can share only a zenoh session)"),
            ));
        };
        Ok(Self::with_backend(self.inner.config.clone(), shared, local))
    }

    /// A fresh in-process bus.
    pub fn in_process() -> Self {
        Self::with_backend(
            BusConfig::default(),
            Backend::InProcess(InProcess::new()),
            0,
        )
    }

    /// The backend in use.
    pub fn kind(&self) -> BackendKind {
        self.inner.backend.kind()
    }

    /// The configuration it was opened with.
    pub fn config(&self) -> &BusConfig {
        &self.inner.config
    }

    /// Loses messages of `topic` (by name) with `loss` at every subscriber made from now on,
    /// each with its own generator derived from `seed`. Returns false for an unknown topic.
    pub fn inject_loss(&self, topic: &str, loss: LinkLoss, seed: u64) -> bool {
        let Some(info) = sailbench_bus_schema::topic_by_name(topic) else {
            return false;
        };
        let mut l = self.inner.losses.lock().unwrap_or_else(|p| p.into_inner());
        l.retain(|e| e.0 != info.index);
        l.push((info.index, loss, seed));
        true
    }

    /// The loss state of a subscriber of node `node_id` on topic `index`, if loss is injected
    /// there: seeded by the topic and the node, not by the order subscribers are made, so a
    /// run with loss is the same in one process and as processes.
    pub(crate) fn loss_for(&self, index: usize, node_id: u32) -> Option<LossState> {
        let l = self.inner.losses.lock().unwrap_or_else(|p| p.into_inner());
        let e = l.iter().find(|e| e.0 == index)?;
        let seed =
            e.2 ^ (index as u64) << 32 ^ u64::from(node_id).wrapping_mul(0x2545_f491_4f6c_dd1d);
        Some(LossState::new(e.1, seed))
    }

    /// Counters of dropped bad input.
    pub fn stats(&self) -> &Arc<BusStats> {
        &self.inner.stats
    }

    /// zenoh session id, when on zenoh.
    pub fn zenoh_id(&self) -> Option<String> {
        self.inner.backend.session_id()
    }

    /// Whether this handle keeps topic `index` (see [`Bus::open_keeping_local`]).
    fn keeps(&self, index: usize) -> bool {
        self.inner.local & (1 << index) != 0
    }

    pub(crate) fn pub_port<M: Message>(&self, topic: Topic<M>) -> Result<PubInner<M>, BusError> {
        let info = topic.info();
        let kept = self.keeps(info.index);
        let port = self.inner.backend.publisher::<M>(info, kept)?;
        let queues = if kept {
            Some(self.inner.queues.publisher::<M>(info, false)?)
        } else {
            None
        };
        Ok(PubInner::new(port, queues))
    }

    pub(crate) fn sub_port<M: Message>(
        &self,
        topic: Topic<M>,
        remote_only: bool,
    ) -> Result<AnySub<M>, BusError> {
        let info = topic.info();
        if self.keeps(info.index) {
            return Ok(AnySub::InProcess(self.inner.queues.subscriber::<M>(info)?));
        }
        self.inner.backend.subscriber::<M>(info, remote_only)
    }

    /// Publishers and subscribers on a topic, where the backend can tell (iceoryx2).
    pub fn port_counts<M: Message>(&self, topic: Topic<M>) -> Option<(usize, usize)> {
        self.inner.backend.port_counts::<M>(topic.info())
    }

    /// A subscriber on every key of the rig (zenoh only): tools that look at all topics.
    pub fn any_subscriber(&self) -> Result<AnySubscriber, BusError> {
        self.inner
            .backend
            .any_subscriber(Arc::clone(&self.inner.stats))
    }

    /// Watches the liveliness of the rig's processes (zenoh): who is up, whose link is lost.
    pub fn link_watch(&self) -> Result<crate::link::LinkWatch, BusError> {
        self.link_watch_of(&[])
    }

    /// Watches the liveliness tokens of the processes named only (zenoh): what a process
    /// that follows its peers asks for, and all its access rules need allow.
    pub fn link_watch_of(&self, processes: &[&str]) -> Result<crate::link::LinkWatch, BusError> {
        self.inner.backend.link_watch(processes)
    }

    /// Pings every process of the rig (zenoh); each reply with its round trip.
    pub fn ping_all(
        &self,
        timeout: Duration,
    ) -> Result<Vec<(crate::link::PingReply, Duration)>, BusError> {
        self.inner.backend.ping_all(timeout)
    }

    /// Offers a document (zenoh) to the rig's other processes while the offer is held.
    pub fn offer(&self, name: &str, bytes: Vec<u8>) -> Result<crate::link::Offer, BusError> {
        self.inner.backend.offer(name, bytes)
    }

    /// The document another process offers under `name` (zenoh), if any within `timeout`.
    pub fn fetch(&self, name: &str, timeout: Duration) -> Result<Option<Vec<u8>>, BusError> {
        self.inner.backend.fetch(name, timeout)
    }

    /// Puts raw bytes on the zenoh key of `topic_name` (which need not be a schema topic).
    /// For tests and tools that play a foreign or broken peer.
    pub fn put_raw(&self, topic_name: &str, bytes: Vec<u8>) -> Result<(), BusError> {
        self.inner.backend.put_raw(topic_name, bytes)
    }
}

/// Receives every key under `sailbench/<rig>/` (zenoh).
#[derive(Debug)]
pub struct AnySubscriber {
    port: AnySubPort,
}

impl AnySubscriber {
    pub(crate) fn new(port: AnySubPort) -> Self {
        Self { port }
    }

    /// The next message on a known topic within `timeout`; unknown keys are counted and dropped.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Option<RawMessage>, BusError> {
        self.port.recv_timeout(timeout)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::{Iceoryx2, Zenoh};
    use crate::Node;
    use sailbench_bus_schema::{NavState, COMPASS, NAV, STEP_DONE, TICK};

    fn iox_config(root: &std::path::Path) -> BusConfig {
        Iceoryx2::local_pair(&format!("keep{}", std::process::id()), root).0
    }

    fn nav(heading_error_deg: f32) -> NavState {
        NavState {
            heading_error_deg,
            ..NavState::default()
        }
    }

    fn errors(sub: &mut crate::Subscriber<NavState>) -> Vec<f32> {
        let mut out = Vec::new();
        while let Some(m) = sub.try_recv().expect("receive") {
            out.push(m.heading_error_deg);
        }
        out
    }

    #[test]
    fn a_kept_topic_reaches_its_process_once_and_other_processes_only_when_they_listen() {
        let root = tempfile::tempdir().expect("tempdir");
        let config = iox_config(root.path());
        let kept = Bus::open_keeping_local(&config, "pc", 1 << NAV.index).expect("open pc");
        let other = Bus::open(&config, "boat").expect("open boat");
        let course = Node::new(&kept, "course").expect("node");
        let report = Node::new(&kept, "report").expect("node");
        let mut nav_pub = course.publisher(NAV).expect("publisher");
        let mut here = report.subscriber(NAV).expect("subscriber");

        // With no other process listening, nothing of it is on iceoryx2.
        nav_pub.publish(0, nav(1.0)).expect("publish");
        assert_eq!(kept.port_counts(NAV), Some((1, 0)));
        assert_eq!(errors(&mut here), vec![1.0]);

        // A subscriber of another process gets it from then on; the process's own
        // subscriber still gets each message once.
        let boat = Node::new(&other, "compass").expect("node");
        let mut there = boat.subscriber(NAV).expect("subscriber");
        nav_pub.publish(1, nav(2.0)).expect("publish");
        nav_pub.publish(2, nav(3.0)).expect("publish");
        assert_eq!(errors(&mut here), vec![2.0, 3.0]);
        assert_eq!(errors(&mut there), vec![2.0, 3.0]);

        // A topic not kept travels on iceoryx2 both ways, as before.
        let mut compass_pub = boat.publisher(COMPASS).expect("publisher");
        let mut compass_here = report.subscriber(COMPASS).expect("subscriber");
        compass_pub
            .publish(3, sailbench_bus_schema::CompassHeading::default())
            .expect("publish");
        assert!(compass_here.try_recv().expect("receive").is_some());
    }

    #[test]
    fn over_zenoh_a_kept_topic_is_put_only_once_another_process_subscribes() {
        let scratch = tempfile::tempdir().expect("tempdir");
        let (pc_cfg, boat_cfg) =
            Zenoh::local_pair(&format!("keep{}", std::process::id()), scratch.path());
        let kept = Bus::open_keeping_local(&pc_cfg, "pc", 1 << NAV.index).expect("open pc");
        let other = Bus::open(&boat_cfg, "boat").expect("open boat");
        let course = Node::new(&kept, "course").expect("node");
        let report = Node::new(&kept, "report").expect("node");
        let mut nav_pub = course.publisher(NAV).expect("publisher");
        // Routed for the clock at once: no participant elsewhere waits for it.
        assert!(course.masks().2 & (1 << NAV.index) != 0);
        let mut here = report.subscriber(NAV).expect("subscriber");
        nav_pub.publish(0, nav(1.0)).expect("publish");
        assert_eq!(errors(&mut here), vec![1.0]);

        let boat = Node::new(&other, "compass").expect("node");
        let mut there = boat.subscriber(NAV).expect("subscriber");
        // Put from when the route is known; the process's own subscriber gets each
        // message once, whatever zenoh does.
        let start = std::time::Instant::now();
        let mut got = Vec::new();
        let mut sent = 0u32;
        while got.is_empty() && start.elapsed() < Duration::from_secs(10) {
            sent += 1;
            nav_pub
                .publish(u64::from(sent), nav(10.0))
                .expect("publish");
            if let Some(m) = there
                .recv_timeout(Duration::from_millis(20))
                .expect("receive")
            {
                got.push(m.heading_error_deg);
            }
        }
        assert_eq!(
            got,
            vec![10.0],
            "the other process never got the kept topic"
        );
        assert_eq!(errors(&mut here), vec![10.0; sent as usize]);
    }

    #[test]
    fn a_shared_session_hands_its_messages_to_the_runners_subscribers_at_once() {
        // The runner's stop check reads what the services it hosts published in the step
        // just run: on the shared session that is there when the put returns.
        let runner_cfg = BusConfig::of(BackendKind::Zenoh, &format!("share{}", std::process::id()));
        let runner = Bus::open(&runner_cfg, "runner").expect("open runner");
        let hosted = runner.sharing_session("pc", 0).expect("share");
        let watch = Node::new(&runner, "rig-watch").expect("node");
        let mut seen = watch.subscriber(NAV).expect("subscriber");
        let course = Node::new(&hosted, "course").expect("node");
        let mut nav_pub = course.publisher(NAV).expect("publisher");
        for k in 0..20 {
            nav_pub.publish(k, nav(k as f32)).expect("publish");
            assert_eq!(errors(&mut seen), vec![k as f32], "message {k}");
        }

        let root = tempfile::tempdir().expect("tempdir");
        let iox = Bus::open(&iox_config(root.path()), "runner").expect("open iox");
        let err = iox
            .sharing_session("pc", 0)
            .expect_err("iceoryx2 has no session");
        assert!(
            err.to_string()
                .contains("process 'pc' can share only a zenoh session"),
            "{err}"
        );
    }

    #[test]
    fn the_lockstep_topics_are_never_kept() {
        let root = tempfile::tempdir().expect("tempdir");
        let config = iox_config(root.path());
        let kept = Bus::open_keeping_local(&config, "pc", u32::MAX).expect("open pc");
        let other = Bus::open(&config, "boat").expect("open boat");
        let clock = Node::new(&kept, "clock").expect("node");
        let boat = Node::new(&other, "actuators").expect("node");
        let mut ticks = boat.subscriber(TICK).expect("subscriber");
        let mut dones = clock.subscriber(STEP_DONE).expect("subscriber");
        let mut tick = clock.publisher(TICK).expect("publisher");
        let mut done = boat.publisher(STEP_DONE).expect("publisher");
        tick.publish(0, sailbench_bus_schema::ClockTick::default())
            .expect("publish");
        done.publish(0, sailbench_bus_schema::StepDone::default())
            .expect("publish");
        assert!(ticks.try_recv().expect("receive").is_some());
        assert!(dones.try_recv().expect("receive").is_some());
    }
}
