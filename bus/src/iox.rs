//! iceoryx2 backend: one publish-subscribe service per topic, zero-copy in shared memory.
//!
//! Services are named `sailbench/<rig>/<topic>` and carry the schema fingerprint as the
//! attribute `sailbench.schema`; a peer built from another schema fails to open them and gets
//! [`BusError::SchemaMismatch`]. iceoryx2 also checks the payload type name and layout.
//!
//! The lockstep topics (tick, step-done) have a companion event service
//! `sailbench/<rig>/<topic>/wake` so that waiting processes block instead of spinning.
//!
//! `ipc_threadsafe` is used so that ports can move between threads (the bridge, the CLI).

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use iceoryx2::config::Config;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeKey, AttributeValue};
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use iceoryx2::service::port_factory::PortFactory as _;
use sailbench_bus_schema::{Message, TopicInfo, SCHEMA_FINGERPRINT};

use crate::config::{BackendKind, BusConfig, IceoryxSettings};
use crate::stats::BusStats;
use crate::transport::{self, Transport};
use crate::BusError;

pub(crate) type Svc = ipc_threadsafe::Service;

const NAME: &str = "iceoryx2";
/// Samples a subscriber can hold before the oldest is overwritten.
pub(crate) const SUBSCRIBER_BUFFER: usize = 256;
const MAX_NODES: usize = 64;

/// Publisher and subscriber capacity of a topic's service. A publisher's send walks its
/// subscriber slots, so data topics are kept small (measured: 16 -> 32 slots costs ~0.1 us
/// per message); the `sys/` topics, which every node and tool joins, get room.
fn capacity(topic: &TopicInfo) -> (usize, usize) {
    if topic.name.starts_with("sys/") {
        (64, 64)
    } else {
        (8, 16)
    }
}
const SCHEMA_KEY: &str = "sailbench.schema";
/// The longest a waiting subscriber yields the core before it blocks on the wake event.
const SPIN_MAX: Duration = Duration::from_micros(40);
/// The shortest: a wait that usually outlasts [`SPIN_MAX`] still looks this long first.
const SPIN_MIN: Duration = Duration::from_micros(2);

/// The iceoryx2 config for these settings (own prefix and root path for isolation).
pub fn iceoryx_config(settings: &IceoryxSettings) -> Result<Config, BusError> {
    let mut config = Config::default();
    config.global.prefix =
        FileName::new(settings.prefix.as_bytes()).map_err(|e| BusError::Config {
            key: "iceoryx2.prefix".into(),
            value: settings.prefix.clone(),
            expected: format!("a valid file name ({e:?})"),
        })?;
    if let Some(root) = &settings.root_path {
        let mut text = root.display().to_string();
        if !text.ends_with('/') {
            text.push('/');
        }
        std::fs::create_dir_all(root).map_err(|e| BusError::Config {
            key: "iceoryx2.root_path".into(),
            value: text.clone(),
            expected: format!("a directory that can be created ({e})"),
        })?;
        let path = Path::new(text.as_bytes()).map_err(|e| BusError::Config {
            key: "iceoryx2.root_path".into(),
            value: text.clone(),
            expected: format!("a valid absolute path ({e:?})"),
        })?;
        config.global.set_root_path(&path);
    }
    Ok(config)
}

/// The iceoryx2 transport: one node per bus handle, a publish-subscribe service per topic.
#[derive(Debug)]
pub struct Iceoryx2 {
    // Ports are made under the lock, from any thread holding the handle.
    bus: std::sync::Mutex<IoxBus>,
}

impl Iceoryx2 {
    fn bus(&self) -> std::sync::MutexGuard<'_, IoxBus> {
        self.bus.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// Topics whose subscribers block on a wake event instead of polling (the lockstep pair).
fn wakes(topic: &TopicInfo) -> bool {
    topic.index == sailbench_bus_schema::TICK.index
        || topic.index == sailbench_bus_schema::STEP_DONE.index
}

impl Transport for Iceoryx2 {
    const KIND: BackendKind = BackendKind::Iceoryx2;
    const NAME: &'static str = NAME;
    const ALIASES: &'static [&'static str] = &["iox2"];
    const ONE_PROCESS: bool = false;
    const CARRIES_BYTES: bool = false;
    type Pub<M: Message> = PubPort<M>;
    type Sub<M: Message> = SubPort<M>;

    fn open(config: &BusConfig, process: &str) -> Result<Self, BusError> {
        Ok(Self {
            bus: std::sync::Mutex::new(IoxBus::open(&config.iceoryx2, &config.rig, process)?),
        })
    }

    /// Both processes on one prefix (made of `rig`) with their files under `scratch`.
    fn local_pair(rig: &str, scratch: &std::path::Path) -> (BusConfig, BusConfig) {
        let mut c = BusConfig::of(BackendKind::Iceoryx2, rig);
        c.iceoryx2.prefix = format!("tc{rig}_");
        c.iceoryx2.root_path = Some(scratch.to_path_buf());
        (c.clone(), c)
    }

    /// A kept topic is never a lockstep topic (`sys/`), so it never wakes; whether another
    /// process listens is the service's subscriber count (none is of this process).
    fn publisher<M: Message>(
        &self,
        topic: &'static TopicInfo,
        _: bool,
    ) -> Result<PubPort<M>, BusError> {
        self.bus().publisher(topic, wakes(topic))
    }

    /// iceoryx2 cannot tell a sample's process, so a remote subscriber hears its own
    /// process too; the bridge ignores its own publisher's samples instead
    /// ([`Transport::ignore_own`]).
    fn subscriber<M: Message>(&self, topic: &'static TopicInfo) -> Result<SubPort<M>, BusError> {
        self.bus().subscriber(topic, wakes(topic))
    }

    fn ignore_own<M: Message>(sub: &mut SubPort<M>, publisher: &PubPort<M>) {
        sub.ignore(publisher.id());
    }

    fn port_counts<M: Message>(&self, topic: &'static TopicInfo) -> Option<(usize, usize)> {
        self.bus().port_counts::<M>(topic)
    }
}

impl<M: Message> transport::PubPort<M> for PubPort<M> {
    #[inline]
    fn send(&mut self, msg: &M, wake: bool) -> Result<(), BusError> {
        PubPort::send(self, msg, wake)
    }

    fn wake(&self) -> Result<(), BusError> {
        PubPort::wake(self)
    }

    #[inline]
    fn listened(&self) -> bool {
        self.subscribers() > 0
    }
}

impl<M: Message> transport::SubPort<M> for SubPort<M> {
    #[inline]
    fn try_recv(&mut self, _: &BusStats) -> Result<Option<M>, BusError> {
        SubPort::try_recv(self)
    }

    /// Blocks on the wake event (on the lockstep topics; elsewhere it yields), then takes
    /// what came.
    fn wait(&mut self, timeout: Duration, _: &BusStats) -> Result<Option<M>, BusError> {
        SubPort::wait(self, timeout)?;
        SubPort::try_recv(self)
    }
}

/// One iceoryx2 node per bus handle.
#[derive(Debug)]
pub(crate) struct IoxBus {
    node: Node<Svc>,
    rig: String,
    prefix: String,
}

impl Drop for IoxBus {
    fn drop(&mut self) {
        // Before the node's drop cleans up after dead nodes, which never returns from a
        // segment a killed process left unsized (`crate::unfinished`).
        crate::unfinished::remove_unfinished_segments(&self.prefix);
    }
}

/// What iceoryx2 answered when a `port` on `topic` could not be made, after `what`.
fn port_error(
    port: &'static str,
    topic: &'static TopicInfo,
    what: &'static str,
) -> impl Fn(&dyn std::fmt::Debug) -> BusError {
    move |e| BusError::Port {
        port,
        topic: topic.name,
        backend: NAME,
        reason: format!("{what}{e:?}"),
    }
}

fn schema_attribute() -> Result<(AttributeKey, AttributeValue), BusError> {
    let key = AttributeKey::new(SCHEMA_KEY.as_bytes())
        .map_err(|e| BusError::backend(NAME, format!("{e:?}")))?;
    let value = AttributeValue::new(format!("{SCHEMA_FINGERPRINT:016x}").as_bytes())
        .map_err(|e| BusError::backend(NAME, format!("{e:?}")))?;
    Ok((key, value))
}

impl IoxBus {
    pub(crate) fn open(
        settings: &IceoryxSettings,
        rig: &str,
        name: &str,
    ) -> Result<Self, BusError> {
        let config = iceoryx_config(settings)?;
        // Before the node's creation cleans up after dead nodes (see the drop).
        crate::unfinished::remove_unfinished_segments(&settings.prefix);
        let node_name = NodeName::new(name)
            .map_err(|e| BusError::backend(NAME, format!("node name {name:?}: {e:?}")))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Svc>()
            .map_err(|e| BusError::backend(NAME, format!("{e:?}")))?;
        Ok(Self {
            node,
            rig: rig.to_string(),
            prefix: settings.prefix.clone(),
        })
    }

    fn service_name(&self, topic: &str, suffix: &str) -> Result<ServiceName, BusError> {
        let text = format!("sailbench/{}/{}{}", self.rig, topic, suffix);
        ServiceName::new(&text)
            .map_err(|e| BusError::backend(NAME, format!("service name {text:?}: {e:?}")))
    }

    pub(crate) fn pubsub<M: Message>(
        &self,
        topic: &'static TopicInfo,
        port: &'static str,
    ) -> Result<PortFactory<Svc, M, ()>, BusError> {
        let (key, value) = schema_attribute()?;
        let (max_publishers, max_subscribers) = capacity(topic);
        let verifier = AttributeVerifier::new()
            .require(&key, &value)
            .map_err(|e| BusError::backend(NAME, format!("{e:?}")))?;
        self.node
            .service_builder(&self.service_name(topic.name, "")?)
            .publish_subscribe::<M>()
            .max_publishers(max_publishers)
            .max_subscribers(max_subscribers)
            .max_nodes(MAX_NODES)
            .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
            .history_size(0)
            .enable_safe_overflow(true)
            .open_or_create_with_attributes(&verifier)
            .map_err(|e| match e {
                PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(open)
                    if matches!(
                        open,
                        iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError::IncompatibleAttributes
                            | iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError::IncompatibleTypes
                    ) =>
                {
                    BusError::SchemaMismatch {
                        topic: topic.name,
                        ours: SCHEMA_FINGERPRINT,
                        detail: format!("iceoryx2 refused to open the service: {open:?}"),
                    }
                }
                other => port_error(port, topic, "")(&other),
            })
    }

    /// The topic's wake end for a `port` (a notifier or a listener on its event service,
    /// made by `make`) if the topic `wakes`.
    fn wake_end<T, E: std::fmt::Debug>(
        &self,
        topic: &'static TopicInfo,
        port: &'static str,
        wakes: bool,
        make: impl FnOnce(&iceoryx2::service::port_factory::event::PortFactory<Svc>) -> Result<T, E>,
    ) -> Result<Option<T>, BusError> {
        if !wakes {
            return Ok(None);
        }
        let err = port_error(port, topic, "wake event: ");
        let event = self
            .node
            .service_builder(&self.service_name(topic.name, "/wake")?)
            .event()
            .max_nodes(MAX_NODES)
            .max_listeners(64)
            .max_notifiers(64)
            .open_or_create()
            .map_err(|e| err(&e))?;
        make(&event).map(Some).map_err(|e| err(&e))
    }

    pub(crate) fn publisher<M: Message>(
        &self,
        topic: &'static TopicInfo,
        wakes: bool,
    ) -> Result<PubPort<M>, BusError> {
        let service = self.pubsub::<M>(topic, "publisher")?;
        let publisher = service
            .publisher_builder()
            .create()
            .map_err(|e| port_error("publisher", topic, "")(&e))?;
        let notifier = self.wake_end(topic, "publisher", wakes, |ev| {
            ev.notifier_builder().create()
        })?;
        Ok(PubPort {
            publisher,
            notifier,
            service,
            topic,
        })
    }

    pub(crate) fn subscriber<M: Message>(
        &self,
        topic: &'static TopicInfo,
        wakes: bool,
    ) -> Result<SubPort<M>, BusError> {
        let service = self.pubsub::<M>(topic, "subscriber")?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(SUBSCRIBER_BUFFER)
            .create()
            .map_err(|e| port_error("subscriber", topic, "")(&e))?;
        let listener = self.wake_end(topic, "subscriber", wakes, |ev| {
            ev.listener_builder().create()
        })?;
        Ok(SubPort {
            subscriber,
            listener,
            ignore: Vec::new(),
            topic,
            waited_ns: AtomicU64::new(0),
        })
    }

    /// Number of (publishers, subscribers) on a topic right now, if the service exists.
    pub(crate) fn port_counts<M: Message>(
        &self,
        topic: &'static TopicInfo,
    ) -> Option<(usize, usize)> {
        let service = self.pubsub::<M>(topic, "subscriber").ok()?;
        let dc = service.dynamic_config();
        Some((dc.number_of_publishers(), dc.number_of_subscribers()))
    }
}

/// Publishing end.
#[derive(Debug)]
pub struct PubPort<M: Message> {
    publisher: Publisher<Svc, M, ()>,
    notifier: Option<Notifier<Svc>>,
    service: PortFactory<Svc, M, ()>,
    topic: &'static TopicInfo,
}

impl<M: Message> PubPort<M> {
    /// Sends `msg`; with `wake`, also notifies the topic's wake event (if it has one).
    pub(crate) fn send(&self, msg: &M, wake: bool) -> Result<(), BusError> {
        let err = |e: &dyn std::fmt::Debug| BusError::Send {
            topic: self.topic.name,
            reason: format!("{e:?}"),
        };
        let sample = self.publisher.loan_uninit().map_err(|e| err(&e))?;
        let sample = sample.write_payload(*msg);
        sample.send().map_err(|e| err(&e))?;
        if wake {
            self.wake()?;
        }
        Ok(())
    }

    /// Notifies the topic's wake event, if it has one: a socket send per listening process,
    /// so several samples sent together are worth one notification.
    pub(crate) fn wake(&self) -> Result<(), BusError> {
        if let Some(n) = &self.notifier {
            n.notify().map_err(|e| BusError::Send {
                topic: self.topic.name,
                reason: format!("wake event: {e:?}"),
            })?;
        }
        Ok(())
    }

    pub(crate) fn id(&self) -> iceoryx2::identifiers::UniquePublisherId {
        self.publisher.id()
    }

    /// Subscribers of the topic's service right now, in every process (a read of its
    /// shared dynamic config).
    pub(crate) fn subscribers(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }
}

/// Receiving end.
#[derive(Debug)]
pub struct SubPort<M: Message> {
    subscriber: Subscriber<Svc, M, ()>,
    listener: Option<Listener<Svc>>,
    ignore: Vec<iceoryx2::identifiers::UniquePublisherId>,
    topic: &'static TopicInfo,
    /// Moving average of how long this port's waits lasted, ns (see [`SubPort::wait`]).
    waited_ns: AtomicU64,
}

impl<M: Message> SubPort<M> {
    pub(crate) fn try_recv(&self) -> Result<Option<M>, BusError> {
        loop {
            let sample = self.subscriber.receive().map_err(|e| BusError::Receive {
                topic: self.topic.name,
                reason: format!("{e:?}"),
            })?;
            match sample {
                Some(s) if self.ignore.contains(&s.origin()) => continue,
                Some(s) => return Ok(Some(*s.payload())),
                None => return Ok(None),
            }
        }
    }

    /// Blocks on the wake event (if the topic has one) for at most `timeout`, after yielding
    /// the core for a while. The spin adapts: it lasts twice the usual wait of this port
    /// (a moving average), at most [`SPIN_MAX`]; a port whose waits usually outlast that
    /// (its peer computes for long, or the core is taken) spins only [`SPIN_MIN`] and
    /// blocks, so that it does not take the core from the process it waits for.
    pub(crate) fn wait(&self, timeout: Duration) -> Result<(), BusError> {
        let start = std::time::Instant::now();
        let usual = Duration::from_nanos(self.waited_ns.load(Ordering::Relaxed));
        let spin = if usual < SPIN_MAX {
            (usual * 2).clamp(SPIN_MIN, SPIN_MAX)
        } else {
            SPIN_MIN
        }
        .min(timeout);
        loop {
            if self.subscriber.has_samples().unwrap_or(true) {
                self.note_wait(start.elapsed());
                return Ok(());
            }
            if start.elapsed() >= spin {
                break;
            }
            std::thread::yield_now();
        }
        let left = timeout.saturating_sub(start.elapsed());
        let waited = match &self.listener {
            // A socket receive timeout of zero means "wait forever": a wait whose time is
            // (nearly) up must not block at all.
            Some(l) if left < Duration::from_micros(50) => l.try_wait(|_| {}).map(|_| ()),
            Some(l) => l.timed_wait(|_| {}, left).map(|_| ()),
            None => {
                std::thread::yield_now();
                Ok(())
            }
        };
        waited.map_err(|e| BusError::Receive {
            topic: self.topic.name,
            reason: format!("wake event: {e:?}"),
        })?;
        self.note_wait(start.elapsed());
        Ok(())
    }

    /// Folds one wait's length into the moving average (weight 1/8).
    fn note_wait(&self, took: Duration) {
        let took = u64::try_from(took.as_nanos()).unwrap_or(u64::MAX);
        let old = self.waited_ns.load(Ordering::Relaxed);
        let new = old - old / 8 + took / 8;
        self.waited_ns.store(new, Ordering::Relaxed);
    }

    /// Drops samples sent by this publisher (the bridge's own).
    pub(crate) fn ignore(&mut self, id: iceoryx2::identifiers::UniquePublisherId) {
        self.ignore.push(id);
    }
}
