//! zenoh backend: each topic is the key `sailbench/<rig>/<topic>`, each payload the envelope
//! of [`sailbench_bus_schema::wire`] (8-byte schema fingerprint, then postcard), so that any
//! zenoh application can subscribe by key and decode what it gets.
//!
//! The sync API (`Wait`) is used: zenoh runs its own tokio runtime inside, service code stays
//! plain and single-threaded.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use sailbench_bus_schema::wire::{self, DecodeError};
use sailbench_bus_schema::{topic_by_name, Message, TopicInfo};
use zenoh::handlers::{FifoChannel, FifoChannelHandler};
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Locality, Sample};
use zenoh::{Session, Wait};

use crate::config::{BackendKind, BusConfig};
use crate::stats::{BusStats, DropReason};
use crate::transport::{self, Transport};
use crate::BusError;

const NAME: &str = "zenoh";

/// The variable zenoh reads its runtimes from (`zenoh-runtime`'s `ZENOH_RUNTIME_ENV`).
const ZENOH_RUNTIME_ENV: &str = "ZENOH_RUNTIME";

/// zenoh's runtimes for this process when `ZENOH_RUNTIME` does not name them: one worker
/// thread that the receive, accept, network and application runtimes hand over to; the
/// send runtime keeps its own. (With the send runtime handed over too, a two-host run over
/// zenoh's QUIC link closed its links: "Unable to push non droppable network message",
/// the send queue never drained; `tests/two_hosts.rs`.)
const ONE_RUNTIME_THREAD: &str =
    "(app: (worker_threads: 1), acc: (handover: app), rx: (handover: app), net: (handover: app))";

/// Gives zenoh's receiving side one runtime thread for the whole process unless the
/// environment's `ZENOH_RUNTIME` says otherwise; to be called first in `main`, before any
/// thread starts (zenoh reads the variable once, when it first runs a task).
///
/// Why: by default zenoh receives on a runtime of two threads and runs three more runtimes
/// besides its sender's, so one message wakes a thread for each hand-over between them. A
/// lockstep step is one message each way at a time, so the threads buy nothing and the
/// wake-ups are the step's cost: the two-process run over zenoh stepped in 0.97-1.15 s with
/// this against 1.23-1.36 s with zenoh's default (BENCHMARKS.md, "One zenoh thread").
pub fn prefer_one_zenoh_thread() {
    if std::env::var_os(ZENOH_RUNTIME_ENV).is_none() {
        std::env::set_var(ZENOH_RUNTIME_ENV, ONE_RUNTIME_THREAD);
    }
}

const CHANNEL: usize = 4096;

/// The zenoh transport: one session per bus handle (or shared by several,
/// [`crate::Bus::sharing_session`]), each topic a key, each payload an envelope.
#[derive(Debug, Clone)]
pub struct Zenoh {
    session: Session,
    rig: String,
    _presence: Arc<crate::link::Presence>,
}

impl Zenoh {
    pub(crate) fn open(config: &BusConfig, process: &str) -> Result<Self, BusError> {
        let zc = config.zenoh.to_zenoh_config()?;
        let session = zenoh::open(zc)
            .wait()
            .map_err(|e| BusError::backend(NAME, e))?;
        let presence = crate::link::Presence::declare(&session, &config.rig, process)?;
        Ok(Self {
            session,
            rig: config.rig.clone(),
            _presence: Arc::new(presence),
        })
    }

    /// Watches the liveliness tokens of the rig's processes (all when `processes` is empty).
    pub(crate) fn link_watch(
        &self,
        processes: &[&str],
    ) -> Result<crate::link::LinkWatch, BusError> {
        crate::link::LinkWatch::new(&self.session, &self.rig, processes)
    }

    /// Offers `bytes` under `name` while the offer is held.
    pub(crate) fn offer(&self, name: &str, bytes: Vec<u8>) -> Result<crate::link::Offer, BusError> {
        crate::link::offer(&self.session, &self.rig, name, bytes)
    }

    /// The document offered under `name`, if any within `timeout`.
    pub(crate) fn fetch(&self, name: &str, timeout: Duration) -> Result<Option<Vec<u8>>, BusError> {
        crate::link::fetch(&self.session, &self.rig, name, timeout)
    }

    /// Pings every process of the rig.
    pub(crate) fn ping_all(
        &self,
        timeout: Duration,
    ) -> Result<Vec<(crate::link::PingReply, Duration)>, BusError> {
        crate::link::ping_all(&self.session, &self.rig, timeout)
    }

    pub(crate) fn key(&self, topic: &str) -> String {
        format!("sailbench/{}/{}", self.rig, topic)
    }

    /// Session id, for reports.
    pub(crate) fn zid(&self) -> String {
        self.session.zid().to_string()
    }

    pub(crate) fn publisher(&self, topic: &'static TopicInfo) -> Result<PubPort, BusError> {
        let publisher = self
            .session
            .declare_publisher(self.key(topic.name))
            .congestion_control(CongestionControl::Block)
            .express(express(topic))
            .wait()
            .map_err(|e| BusError::Port {
                port: "publisher",
                topic: topic.name,
                backend: NAME,
                reason: e.to_string(),
            })?;
        Ok(PubPort {
            publisher,
            buf: Vec::with_capacity(64),
            topic,
            matching: None,
            listened: None,
        })
    }

    pub(crate) fn subscriber(
        &self,
        topic: &'static TopicInfo,
        remote_only: bool,
    ) -> Result<SubPort, BusError> {
        let subscriber = self
            .session
            .declare_subscriber(self.key(topic.name))
            .with(FifoChannel::new(CHANNEL))
            .allowed_origin(if remote_only {
                Locality::Remote
            } else {
                Locality::Any
            })
            .wait()
            .map_err(|e| BusError::Port {
                port: "subscriber",
                topic: topic.name,
                backend: NAME,
                reason: e.to_string(),
            })?;
        Ok(SubPort {
            subscriber,
            topic,
            key: self.key(topic.name),
            order: std::sync::Mutex::new(SourceOrder::default()),
        })
    }

    /// A subscriber on every key of this rig, for tools that look at all topics.
    pub(crate) fn any_subscriber(&self, stats: Arc<BusStats>) -> Result<AnySubPort, BusError> {
        let prefix = format!("sailbench/{}/", self.rig);
        let subscriber = self
            .session
            .declare_subscriber(format!("{prefix}**"))
            .with(FifoChannel::new(CHANNEL))
            .wait()
            .map_err(|e| BusError::Port {
                port: "subscriber",
                topic: "**",
                backend: NAME,
                reason: e.to_string(),
            })?;
        Ok(AnySubPort {
            subscriber,
            prefix,
            stats,
        })
    }

    /// Publishes raw bytes on a key (tests and tools: what a foreign peer could send).
    pub(crate) fn put_raw(&self, key: &str, bytes: Vec<u8>) -> Result<(), BusError> {
        self.session
            .put(key, bytes)
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(|e| BusError::Send {
                topic: "raw",
                reason: format!("{key}: {e}"),
            })
    }
}

impl Transport for Zenoh {
    const KIND: BackendKind = BackendKind::Zenoh;
    const NAME: &'static str = NAME;
    const ALIASES: &'static [&'static str] = &[];
    const ONE_PROCESS: bool = false;
    const CARRIES_BYTES: bool = true;
    type Pub<M: Message> = PubPort;
    type Sub<M: Message> = SubPort;

    fn open(config: &BusConfig, process: &str) -> Result<Self, BusError> {
        Zenoh::open(config, process)
    }

    /// The first listens on a loopback port the kernel just handed out, the second
    /// connects to it. (Another may take the port before the first binds it: a caller that
    /// cannot open the first asks again.)
    fn local_pair(rig: &str, _: &std::path::Path) -> (BusConfig, BusConfig) {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map_or(0, |a| a.port());
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let mut first = BusConfig::of(BackendKind::Zenoh, rig);
        let mut second = first.clone();
        first.zenoh.listen = vec![endpoint.clone()];
        second.zenoh.connect = vec![endpoint];
        (first, second)
    }

    fn publisher<M: Message>(
        &self,
        topic: &'static TopicInfo,
        kept: bool,
    ) -> Result<PubPort, BusError> {
        let mut port = Zenoh::publisher(self, topic)?;
        if kept {
            port.watch_listeners()?;
        }
        Ok(port)
    }

    fn subscriber<M: Message>(&self, topic: &'static TopicInfo) -> Result<SubPort, BusError> {
        Zenoh::subscriber(self, topic, false)
    }

    fn remote_subscriber<M: Message>(
        &self,
        topic: &'static TopicInfo,
    ) -> Result<SubPort, BusError> {
        Zenoh::subscriber(self, topic, true)
    }

    fn share(&self) -> Option<Self> {
        Some(self.clone())
    }

    fn session_id(&self) -> Option<String> {
        Some(self.zid())
    }

    fn link_watch(&self, processes: &[&str]) -> Result<crate::link::LinkWatch, BusError> {
        Zenoh::link_watch(self, processes)
    }

    fn ping_all(
        &self,
        timeout: Duration,
    ) -> Result<Vec<(crate::link::PingReply, Duration)>, BusError> {
        Zenoh::ping_all(self, timeout)
    }

    fn offer(&self, name: &str, bytes: Vec<u8>) -> Result<crate::link::Offer, BusError> {
        Zenoh::offer(self, name, bytes)
    }

    fn fetch(&self, name: &str, timeout: Duration) -> Result<Option<Vec<u8>>, BusError> {
        Zenoh::fetch(self, name, timeout)
    }

    fn put_raw(&self, topic_name: &str, bytes: Vec<u8>) -> Result<(), BusError> {
        Zenoh::put_raw(self, &self.key(topic_name), bytes)
    }

    fn any_subscriber(&self, stats: Arc<BusStats>) -> Result<crate::AnySubscriber, BusError> {
        Zenoh::any_subscriber(self, stats).map(crate::AnySubscriber::new)
    }
}

impl<M: Message> transport::PubPort<M> for PubPort {
    #[inline]
    fn send(&mut self, msg: &M, _: bool) -> Result<(), BusError> {
        PubPort::send(self, msg)
    }

    fn watch_routes(
        &mut self,
        routed: impl Fn(bool) + Send + Sync + 'static,
    ) -> Result<(), BusError> {
        self.on_matching(routed)
    }

    #[inline]
    fn listened(&self) -> bool {
        self.listened
            .as_ref()
            .is_some_and(|l| l.load(Ordering::Relaxed))
    }
}

impl<M: Message> transport::SubPort<M> for SubPort {
    #[inline]
    fn try_recv(&mut self, stats: &BusStats) -> Result<Option<M>, BusError> {
        SubPort::try_recv(self, stats)
    }

    fn wait(&mut self, timeout: Duration, stats: &BusStats) -> Result<Option<M>, BusError> {
        self.recv_timeout(timeout, stats)
    }
}

/// Whether a topic's messages leave at once (zenoh's express) or may wait in the link's
/// batch. Only the clock's tick is express: every participant waits for it, and it pushes
/// out the batch of its priority with it, so the data of the clock's process go in the same
/// write. Everything else batches, step-done included: a process with several members
/// sends their step-dones and its data in one write when the link's sender wakes, not one
/// write and one wake of the peer per message. (With the step-done express too, a
/// two-process run over zenoh sailed at 52-55x real time; with it batched, 90-100x; with
/// nothing express, 81-92x.) The lockstep watermarks make a step wait for its data however
/// the link delivers them, so this moves no record.
fn express(topic: &TopicInfo) -> bool {
    topic.name == sailbench_bus_schema::TICK.name()
}

/// Publishing end.
#[derive(Debug)]
pub struct PubPort {
    // Before the publisher: fields drop in order, and the listener must go first (after
    // the publisher it is already gone, and zenoh logs an error).
    matching: Option<zenoh::matching::MatchingListener<()>>,
    /// For a kept topic: whether zenoh knows a matching subscriber (of another process).
    listened: Option<Arc<AtomicBool>>,
    publisher: Publisher<'static>,
    buf: Vec<u8>,
    topic: &'static TopicInfo,
}

impl PubPort {
    /// Keeps a flag that follows whether this publisher knows a matching subscriber, for
    /// a kept topic's publisher (`Bus::open_keeping_local`), which puts only then.
    fn watch_listeners(&mut self) -> Result<(), BusError> {
        let listened = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&listened);
        self.on_matching(move |matching| flag.store(matching, Ordering::Relaxed))?;
        self.listened = Some(listened);
        Ok(())
    }

    /// Calls `f` with whether this publisher knows a matching subscriber, on every change
    /// (and at once if it matches).
    fn on_matching(&mut self, f: impl Fn(bool) + Send + Sync + 'static) -> Result<(), BusError> {
        let listener = self
            .publisher
            .matching_listener()
            .callback(move |status| f(status.matching()))
            .wait()
            .map_err(|e| BusError::Port {
                port: "matching listener",
                topic: self.topic.name,
                backend: NAME,
                reason: e.to_string(),
            })?;
        self.matching = Some(listener);
        Ok(())
    }

    pub(crate) fn send<M: Message>(&mut self, msg: &M) -> Result<(), BusError> {
        wire::encode_into(msg, &mut self.buf);
        self.publisher
            .put(self.buf.as_slice())
            .wait()
            .map_err(|e| BusError::Send {
                topic: self.topic.name,
                reason: e.to_string(),
            })
    }
}

/// Receiving end.
#[derive(Debug)]
pub struct SubPort {
    subscriber: Subscriber<FifoChannelHandler<Sample>>,
    topic: &'static TopicInfo,
    /// The topic's own key: a sample on any other key (a wildcard put matching it) is
    /// dropped and counted.
    key: String,
    /// The newest time seen per source: a message older than that is refused.
    order: std::sync::Mutex<SourceOrder>,
}

/// At most this many sources are followed per subscriber (a forged source id costs one
/// entry; past the cap, new sources are not followed and their messages pass on the
/// plausibility check alone).
const MAX_SOURCES: usize = 1024;

/// Per source (the header's node id), the sim time of the newest message taken.
///
/// A publisher stamps its messages with the time of its step, and zenoh delivers one
/// publisher's messages in order, so a source's times never go back; a message stamped
/// earlier than one already taken from the same source is a replay or a forgery. A
/// publisher's first message (`seq` 0: a restarted process, the next run of a campaign)
/// starts its source afresh.
#[derive(Debug, Default)]
struct SourceOrder {
    newest: std::collections::HashMap<u32, u64>,
}

impl SourceOrder {
    fn admit(&mut self, h: &sailbench_bus_schema::Header) -> Result<(), String> {
        match self.newest.get_mut(&h.source) {
            Some(t) if h.seq != 0 && h.time_ns < *t => Err(format!(
                "source {:08x}: seq {} stamped {} ns, before {} ns already taken from it (a replayed or forged message)",
                h.source, h.seq, h.time_ns, t
            )),
            Some(t) => {
                *t = if h.seq == 0 { h.time_ns } else { (*t).max(h.time_ns) };
                Ok(())
            }
            None => {
                if self.newest.len() < MAX_SOURCES {
                    self.newest.insert(h.source, h.time_ns);
                }
                Ok(())
            }
        }
    }
}

impl SubPort {
    fn decode<M: Message>(&self, sample: &Sample, stats: &BusStats) -> Option<M> {
        if sample.key_expr().as_str() != self.key {
            stats.record(
                DropReason::KeyMismatch,
                self.topic.name,
                &format!("zenoh key {}", sample.key_expr()),
                &format!("expected exactly the key {}", self.key),
            );
            return None;
        }
        let bytes = sample.payload().to_bytes();
        match wire::decode::<M>(&bytes) {
            Ok(m) => {
                // What another machine sent is held to the message's plausibility check
                // and to its source's order before any service sees it.
                let refused = match m.check() {
                    Err(e) => Some((
                        DropReason::Implausible,
                        format!("source {:08x}: {e}", m.header().source),
                    )),
                    Ok(()) => self
                        .order
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .admit(m.header())
                        .err()
                        .map(|e| (DropReason::OutOfOrder, e)),
                };
                match refused {
                    None => Some(m),
                    Some((reason, detail)) => {
                        stats.record(
                            reason,
                            self.topic.name,
                            &format!("zenoh key {}", sample.key_expr()),
                            &detail,
                        );
                        None
                    }
                }
            }
            Err(e) => {
                let reason = match e {
                    DecodeError::Fingerprint { .. } => DropReason::SchemaMismatch,
                    _ => DropReason::Undecodable,
                };
                stats.record(
                    reason,
                    self.topic.name,
                    &format!("zenoh key {}", sample.key_expr()),
                    &e.to_string(),
                );
                None
            }
        }
    }

    /// One result of the FIFO: a message, a dropped bad payload, or nothing.
    fn take<M: Message>(
        &self,
        got: zenoh::Result<Option<Sample>>,
        stats: &BusStats,
    ) -> Result<Polled<M>, BusError> {
        match got {
            Ok(Some(sample)) => Ok(match self.decode(&sample, stats) {
                Some(m) => Polled::Message(m),
                None => Polled::Dropped,
            }),
            Ok(None) => Ok(Polled::Empty),
            Err(e) => Err(BusError::Receive {
                topic: self.topic.name,
                reason: e.to_string(),
            }),
        }
    }

    pub(crate) fn try_recv<M: Message>(&self, stats: &BusStats) -> Result<Option<M>, BusError> {
        loop {
            match self.take(self.subscriber.try_recv(), stats)? {
                Polled::Message(m) => return Ok(Some(m)),
                Polled::Dropped => continue,
                Polled::Empty => return Ok(None),
            }
        }
    }

    /// Waits at most `timeout` for the next decodable message.
    pub(crate) fn recv_timeout<M: Message>(
        &self,
        timeout: Duration,
        stats: &BusStats,
    ) -> Result<Option<M>, BusError> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            match self.take(self.subscriber.recv_timeout(left), stats)? {
                Polled::Message(m) => return Ok(Some(m)),
                Polled::Dropped => continue,
                Polled::Empty => return Ok(None),
            }
        }
    }
}

enum Polled<M> {
    Message(M),
    Dropped,
    Empty,
}

/// What a wildcard subscriber receives: a known topic and its envelope bytes.
#[derive(Debug)]
pub struct RawMessage {
    /// The topic.
    pub topic: &'static TopicInfo,
    /// Envelope bytes (fingerprint + postcard).
    pub bytes: Vec<u8>,
}

/// Receives every key under `sailbench/<rig>/`; keys that name no topic are counted and dropped.
#[derive(Debug)]
pub(crate) struct AnySubPort {
    subscriber: Subscriber<FifoChannelHandler<Sample>>,
    prefix: String,
    stats: Arc<BusStats>,
}

impl AnySubPort {
    pub(crate) fn recv_timeout(&self, timeout: Duration) -> Result<Option<RawMessage>, BusError> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            let sample = match self.subscriber.recv_timeout(left) {
                Ok(Some(s)) => s,
                Ok(None) => return Ok(None),
                Err(e) => {
                    return Err(BusError::Receive {
                        topic: "**",
                        reason: e.to_string(),
                    })
                }
            };
            let key = sample.key_expr().as_str();
            let name = key.strip_prefix(&self.prefix).unwrap_or(key);
            match topic_by_name(name) {
                Some(topic) => {
                    return Ok(Some(RawMessage {
                        topic,
                        bytes: sample.payload().to_bytes().into_owned(),
                    }))
                }
                None => self.stats.record(
                    DropReason::UnknownTopic,
                    name,
                    &format!("zenoh key {key}"),
                    "no topic of this name in the bus schema",
                ),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::SourceOrder;
    use sailbench_bus_schema::Header;

    fn h(source: u32, seq: u64, time_ns: u64) -> Header {
        Header {
            time_ns,
            seq,
            source,
        }
    }

    #[test]
    fn a_source_never_goes_back_in_time_but_starts_afresh_at_seq_0() {
        let mut o = SourceOrder::default();
        assert!(o.admit(&h(1, 0, 100)).is_ok());
        assert!(o.admit(&h(1, 1, 200)).is_ok());
        // Two messages of one step, and another source at an earlier time.
        assert!(o.admit(&h(1, 2, 200)).is_ok());
        assert!(o.admit(&h(2, 5, 50)).is_ok());
        let e = o.admit(&h(1, 3, 150)).unwrap_err();
        assert!(
            e.contains("00000001") && e.contains("150") && e.contains("200"),
            "{e}"
        );
        // A restarted publisher (seq 0) at an earlier time is taken, and so is what follows.
        assert!(o.admit(&h(1, 0, 10)).is_ok());
        assert!(o.admit(&h(1, 1, 20)).is_ok());
        // A flood of forged sources is capped.
        for s in 0..5000 {
            let _ = o.admit(&h(1000 + s, 1, 1));
        }
        assert!(o.newest.len() <= super::MAX_SOURCES);
    }
}
