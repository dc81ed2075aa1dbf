//! What a transport gives the bus, and the list of transports a bus can be opened on.
//!
//! A transport carries the schema's typed messages by topic: within one process
//! ([`InProcess`]), between the processes of one machine ([`Iceoryx2`]) or between machines
//! ([`Zenoh`]). [`Transport`] is all the bus asks of one: ports for a topic (whose sends
//! and receives the bus stamps, orders and counts the same way on every transport), the
//! lockstep clock's wake, and what it can say about its peers (link watch, pings, offers).
//! Shutting a transport down is dropping it; what it leaves behind (iceoryx2's segments, a
//! zenoh session's token) its `Drop` cleans up. What a transport cannot do it refuses by
//! name ([`refuse`]).
//!
//! Service code never names a transport: a [`BusConfig`] picks one by its
//! [`BackendKind`] at start-up. Dispatch is static: a bus handle holds one of the
//! transports of the list at the end of this file (an enum stamped out from it, one arm
//! each) and each port holds its transport's own port, so a message's send and receive are
//! direct calls into the transport's code (in one process, a push on a ring).
//!
//! Adding a transport: implement [`Transport`] in a module of its own, name it in
//! [`BackendKind`] and in the list below, and stamp the conformance suite out for it with
//! one `instantiate_transport_conformance!` line (`bus/tests/transport/main.rs`).

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use sailbench_bus_schema::{Message, TopicInfo};

use crate::bus::AnySubscriber;
use crate::config::{BackendKind, BusConfig};
use crate::link::{LinkWatch, Offer, PingReply};
use crate::stats::BusStats;
use crate::BusError;

pub use crate::inproc::InProcess;
pub use crate::iox::Iceoryx2;
pub use crate::zenoh_backend::Zenoh;

/// A transport the bus can be opened on: one per bus handle, opened from its settings.
///
/// The lockstep clock's topics (`sys/tick`, `sys/step-done`) travel on a transport's ports
/// like every other topic; a transport whose waiting subscribers would spin gives them a
/// wake ([`PubPort::wake`], [`SubPort::wait`]: iceoryx2's event service).
pub trait Transport: Sized + 'static {
    /// Which transport it is, as configs and flags name it.
    const KIND: BackendKind;
    /// Its name in configs and flags (`backend = "..."`).
    const NAME: &'static str;
    /// Other names a flag may give it.
    const ALIASES: &'static [&'static str];
    /// Whether it stays in one process: then every topic goes through its ports (a
    /// process keeps no topic beside it, [`crate::Bus::open_keeping_local`]), and two
    /// handles of one rig are clones of one bus.
    const ONE_PROCESS: bool;
    /// Whether it carries bytes between processes, and so decodes and checks what it
    /// receives (the schema fingerprint, the message's plausibility, its source's order):
    /// raw puts and liveliness travel only on such a transport.
    const CARRIES_BYTES: bool;

    /// Its publishing end on one topic.
    type Pub<M: Message>: PubPort<M>;
    /// Its receiving end on one topic.
    type Sub<M: Message>: SubPort<M>;

    /// Opens it for the process `process` as `config` says.
    fn open(config: &BusConfig, process: &str) -> Result<Self, BusError>;

    /// The settings of two processes of rig `rig` on this machine that share nothing with
    /// any other rig: the first's (which listens, where the transport listens) and the
    /// second's (which reaches it). `scratch` is a directory of the caller's own for the
    /// transport's files. Tests and benchmarks open their pairs with it.
    fn local_pair(rig: &str, scratch: &Path) -> (BusConfig, BusConfig);

    /// A publisher on `topic`. `kept`: the topic is kept in this process (its own
    /// subscribers read it from in-process queues), so this port reaches only other
    /// processes' subscribers, and [`PubPort::listened`] must say when one listens.
    fn publisher<M: Message>(
        &self,
        topic: &'static TopicInfo,
        kept: bool,
    ) -> Result<Self::Pub<M>, BusError>;

    /// A subscriber on `topic`.
    fn subscriber<M: Message>(&self, topic: &'static TopicInfo) -> Result<Self::Sub<M>, BusError>;

    /// A subscriber on `topic` that does not receive what this process publishes (the
    /// bridge, against echo loops), where the transport can tell; by default, as
    /// [`Transport::subscriber`].
    fn remote_subscriber<M: Message>(
        &self,
        topic: &'static TopicInfo,
    ) -> Result<Self::Sub<M>, BusError> {
        self.subscriber(topic)
    }

    /// Makes `sub` ignore what `publisher` (of the same handle) sends, where the transport
    /// would hand it back (the bridge's own messages on iceoryx2).
    fn ignore_own<M: Message>(_sub: &mut Self::Sub<M>, _publisher: &Self::Pub<M>) {}

    /// Another handle on the same connection, if the transport has one to share (zenoh's
    /// session), for [`crate::Bus::sharing_session`].
    fn share(&self) -> Option<Self> {
        None
    }

    /// The connection's id, for reports (zenoh's session id).
    fn session_id(&self) -> Option<String> {
        None
    }

    /// Publishers and subscribers on `topic` right now, where the transport can tell.
    fn port_counts<M: Message>(&self, _topic: &'static TopicInfo) -> Option<(usize, usize)> {
        None
    }

    /// Watches the liveliness of the rig's processes named (all when none is).
    fn link_watch(&self, _processes: &[&str]) -> Result<LinkWatch, BusError> {
        Err(refuse(
            Self::KIND,
            "zenoh (link state travels with zenoh's liveliness tokens)",
        ))
    }

    /// Pings every process of the rig; each reply with its round trip.
    fn ping_all(&self, _timeout: Duration) -> Result<Vec<(PingReply, Duration)>, BusError> {
        Err(refuse(Self::KIND, "zenoh (pings are zenoh queries)"))
    }

    /// Offers a document to the rig's other processes while the offer is held.
    fn offer(&self, _name: &str, _bytes: Vec<u8>) -> Result<Offer, BusError> {
        Err(refuse(Self::KIND, "zenoh (offers are zenoh queryables)"))
    }

    /// The document another process offers under `name`, if any within `timeout`.
    fn fetch(&self, _name: &str, _timeout: Duration) -> Result<Option<Vec<u8>>, BusError> {
        Err(refuse(Self::KIND, "zenoh (offers are zenoh queryables)"))
    }

    /// Puts raw bytes where `topic_name`'s messages travel (tools playing a foreign peer).
    fn put_raw(&self, _topic_name: &str, _bytes: Vec<u8>) -> Result<(), BusError> {
        Err(refuse(
            Self::KIND,
            "zenoh (raw bytes only travel on byte transports)",
        ))
    }

    /// A subscriber on every topic of the rig, dropping into `stats` what names none.
    fn any_subscriber(&self, _stats: Arc<BusStats>) -> Result<AnySubscriber, BusError> {
        Err(refuse(
            Self::KIND,
            "zenoh (wildcard subscriptions need key expressions)",
        ))
    }
}

/// A transport's publishing end on one topic.
pub trait PubPort<M: Message> {
    /// Sends `msg`; with `wake`, wakes the subscribers blocked on the topic too.
    fn send(&mut self, msg: &M, wake: bool) -> Result<(), BusError>;

    /// Wakes the subscribers blocked on the topic, after sends without a wake.
    fn wake(&self) -> Result<(), BusError> {
        Ok(())
    }

    /// Calls `routed` with whether a message sent now reaches every subscriber there is,
    /// at once and on every change (a zenoh publisher routes only to the subscribers its
    /// tables hold; the lockstep clock starts once every publisher has seen them). By
    /// default a transport reaches every subscriber that exists when it sends.
    fn watch_routes(
        &mut self,
        routed: impl Fn(bool) + Send + Sync + 'static,
    ) -> Result<(), BusError> {
        routed(true);
        Ok(())
    }

    /// For a kept topic's port ([`Transport::publisher`]): whether another process listens
    /// now, so that sending is worth it.
    fn listened(&self) -> bool {
        true
    }
}

/// A transport's receiving end on one topic.
pub trait SubPort<M: Message> {
    /// Whether everything sent is in the port's queues at once (one process): then a
    /// lockstep drain reads it without waiting on the tick's watermarks.
    const QUEUED: bool = false;

    /// The next message, if one is there. Bad input is dropped and counted in `stats`.
    fn try_recv(&mut self, stats: &BusStats) -> Result<Option<M>, BusError>;

    /// False only when the port surely holds nothing to read now (a queued port can tell
    /// without reading); a drain then skips its bookkeeping. By default, maybe.
    fn may_hold(&self) -> bool {
        true
    }

    /// The next message, waiting at most `timeout` where the transport can wait.
    fn wait(&mut self, timeout: Duration, stats: &BusStats) -> Result<Option<M>, BusError>;

    /// Hands every message there is to `f`, each publisher's in the order sent; returns how
    /// many.
    fn take_with(&mut self, mut f: impl FnMut(M), stats: &BusStats) -> Result<usize, BusError> {
        let mut n = 0;
        while let Some(m) = self.try_recv(stats)? {
            f(m);
            n += 1;
        }
        Ok(n)
    }
}

/// What a transport that cannot do something answers: which transport it is and what
/// would do it.
pub fn refuse(kind: BackendKind, expected: &str) -> BusError {
    BusError::Config {
        key: "backend".into(),
        value: kind.name().into(),
        expected: expected.into(),
    }
}

/// Stamps out, from the list of transports, the enums that hold one of them (a bus
/// handle's transport, a port) and their dispatch, and the names of [`BackendKind`].
macro_rules! transports {
    ($($variant:ident => $ty:ty),+ $(,)?) => {
        /// The transport a bus handle was opened on.
        #[derive(Debug)]
        pub(crate) enum Backend {
            $(
                #[allow(missing_docs)]
                $variant($ty),
            )+
        }

        /// A publishing end of the handle's transport.
        // Ports are few and live long; boxing the large iceoryx2 port would add an
        // indirection to every send for no gain.
        #[allow(clippy::large_enum_variant)]
        pub(crate) enum AnyPub<M: Message> {
            $($variant(<$ty as Transport>::Pub<M>),)+
        }

        /// A receiving end of the handle's transport (or of its in-process queues).
        #[allow(clippy::large_enum_variant)]
        pub(crate) enum AnySub<M: Message> {
            $($variant(<$ty as Transport>::Sub<M>),)+
        }

        impl Backend {
            pub(crate) fn open(config: &BusConfig, process: &str) -> Result<Self, BusError> {
                match config.backend {
                    $(BackendKind::$variant => Ok(Self::$variant(<$ty as Transport>::open(config, process)?)),)+
                }
            }

            pub(crate) fn kind(&self) -> BackendKind {
                match self {
                    $(Self::$variant(_) => BackendKind::$variant,)+
                }
            }

            pub(crate) fn one_process(&self) -> bool {
                match self {
                    $(Self::$variant(_) => <$ty as Transport>::ONE_PROCESS,)+
                }
            }

            pub(crate) fn publisher<M: Message>(
                &self,
                topic: &'static TopicInfo,
                kept: bool,
            ) -> Result<AnyPub<M>, BusError> {
                match self {
                    $(Self::$variant(t) => <$ty as Transport>::publisher::<M>(t, topic, kept).map(AnyPub::$variant),)+
                }
            }

            pub(crate) fn subscriber<M: Message>(
                &self,
                topic: &'static TopicInfo,
                remote_only: bool,
            ) -> Result<AnySub<M>, BusError> {
                match self {
                    $(Self::$variant(t) if remote_only => <$ty as Transport>::remote_subscriber::<M>(t, topic).map(AnySub::$variant),
                    Self::$variant(t) => <$ty as Transport>::subscriber::<M>(t, topic).map(AnySub::$variant),)+
                }
            }

            pub(crate) fn share(&self) -> Option<Self> {
                match self {
                    $(Self::$variant(t) => Transport::share(t).map(Self::$variant),)+
                }
            }

            pub(crate) fn session_id(&self) -> Option<String> {
                match self {
                    $(Self::$variant(t) => Transport::session_id(t),)+
                }
            }

            pub(crate) fn port_counts<M: Message>(
                &self,
                topic: &'static TopicInfo,
            ) -> Option<(usize, usize)> {
                match self {
                    $(Self::$variant(t) => <$ty as Transport>::port_counts::<M>(t, topic),)+
                }
            }

            pub(crate) fn link_watch(&self, processes: &[&str]) -> Result<LinkWatch, BusError> {
                match self {
                    $(Self::$variant(t) => Transport::link_watch(t, processes),)+
                }
            }

            pub(crate) fn ping_all(
                &self,
                timeout: Duration,
            ) -> Result<Vec<(PingReply, Duration)>, BusError> {
                match self {
                    $(Self::$variant(t) => Transport::ping_all(t, timeout),)+
                }
            }

            pub(crate) fn offer(&self, name: &str, bytes: Vec<u8>) -> Result<Offer, BusError> {
                match self {
                    $(Self::$variant(t) => Transport::offer(t, name, bytes),)+
                }
            }

            pub(crate) fn fetch(
                &self,
                name: &str,
                timeout: Duration,
            ) -> Result<Option<Vec<u8>>, BusError> {
                match self {
                    $(Self::$variant(t) => Transport::fetch(t, name, timeout),)+
                }
            }

            pub(crate) fn put_raw(&self, topic_name: &str, bytes: Vec<u8>) -> Result<(), BusError> {
                match self {
                    $(Self::$variant(t) => Transport::put_raw(t, topic_name, bytes),)+
                }
            }

            pub(crate) fn any_subscriber(
                &self,
                stats: Arc<BusStats>,
            ) -> Result<AnySubscriber, BusError> {
                match self {
                    $(Self::$variant(t) => Transport::any_subscriber(t, stats),)+
                }
            }
        }

        impl<M: Message> AnyPub<M> {
            #[inline]
            pub(crate) fn send(&mut self, msg: &M, wake: bool) -> Result<(), BusError> {
                match self {
                    $(Self::$variant(p) => <_ as PubPort<M>>::send(p, msg, wake),)+
                }
            }

            pub(crate) fn wake(&self) -> Result<(), BusError> {
                match self {
                    $(Self::$variant(p) => <_ as PubPort<M>>::wake(p),)+
                }
            }

            pub(crate) fn watch_routes(
                &mut self,
                routed: impl Fn(bool) + Send + Sync + 'static,
            ) -> Result<(), BusError> {
                match self {
                    $(Self::$variant(p) => <_ as PubPort<M>>::watch_routes(p, routed),)+
                }
            }

            #[inline]
            pub(crate) fn listened(&self) -> bool {
                match self {
                    $(Self::$variant(p) => <_ as PubPort<M>>::listened(p),)+
                }
            }
        }

        impl<M: Message> AnySub<M> {
            #[inline]
            pub(crate) fn queued(&self) -> bool {
                match self {
                    $(Self::$variant(_) => <<$ty as Transport>::Sub<M> as SubPort<M>>::QUEUED,)+
                }
            }

            #[inline]
            pub(crate) fn may_hold(&self) -> bool {
                match self {
                    $(Self::$variant(s) => <_ as SubPort<M>>::may_hold(s),)+
                }
            }

            #[inline]
            pub(crate) fn try_recv(&mut self, stats: &BusStats) -> Result<Option<M>, BusError> {
                match self {
                    $(Self::$variant(s) => <_ as SubPort<M>>::try_recv(s, stats),)+
                }
            }

            pub(crate) fn wait(
                &mut self,
                timeout: Duration,
                stats: &BusStats,
            ) -> Result<Option<M>, BusError> {
                match self {
                    $(Self::$variant(s) => <_ as SubPort<M>>::wait(s, timeout, stats),)+
                }
            }

            #[inline]
            pub(crate) fn take_with(
                &mut self,
                f: impl FnMut(M),
                stats: &BusStats,
            ) -> Result<usize, BusError> {
                match self {
                    $(Self::$variant(s) => <_ as SubPort<M>>::take_with(s, f, stats),)+
                }
            }

            /// Ignores what `publisher` sends (see [`Transport::ignore_own`]).
            pub(crate) fn ignore_own(&mut self, publisher: &AnyPub<M>) {
                match (self, publisher) {
                    $((Self::$variant(s), AnyPub::$variant(p)) => <$ty as Transport>::ignore_own::<M>(s, p),)+
                    #[allow(unreachable_patterns)]
                    _ => {}
                }
            }
        }

        impl BackendKind {
            /// Name as written in config files and flags.
            pub fn name(self) -> &'static str {
                match self {
                    $(Self::$variant => <$ty as Transport>::NAME,)+
                }
            }

            /// Every transport, in the order of the list.
            pub const ALL: &'static [BackendKind] = &[$(Self::$variant),+];
        }

        impl std::str::FromStr for BackendKind {
            type Err = BusError;
            fn from_str(s: &str) -> Result<Self, BusError> {
                $(
                    if s == <$ty as Transport>::NAME || <$ty as Transport>::ALIASES.contains(&s) {
                        return Ok(Self::$variant);
                    }
                )+
                Err(BusError::Config {
                    key: "backend".into(),
                    value: s.into(),
                    expected: format!(
                        "one of {}",
                        [$(<$ty as Transport>::NAME),+].join(", ")
                    ),
                })
            }
        }
    };
}

transports! {
    InProcess => InProcess,
    Iceoryx2 => Iceoryx2,
    Zenoh => Zenoh,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_transport_is_named_and_parsed_back_by_its_names() {
        assert_eq!(
            BackendKind::ALL,
            [
                BackendKind::InProcess,
                BackendKind::Iceoryx2,
                BackendKind::Zenoh
            ]
        );
        let names = [
            "in-process",
            "inprocess",
            "local",
            "iceoryx2",
            "iox2",
            "zenoh",
        ];
        let kinds: Vec<BackendKind> = names.iter().map(|n| n.parse().expect(n)).collect();
        use BackendKind::{Iceoryx2 as Iox, InProcess as One, Zenoh as Z};
        assert_eq!(kinds, [One, One, One, Iox, Iox, Z]);
        for kind in BackendKind::ALL {
            assert_eq!(kind.name().parse::<BackendKind>().ok(), Some(*kind));
        }
        let unknown = "dds".parse::<BackendKind>().map_err(|e| e.to_string());
        assert_eq!(
            unknown,
            Err(
                "bus config: key 'backend' = \"dds\": expected one of in-process, iceoryx2, zenoh"
                    .into()
            )
        );
    }

    #[test]
    fn what_a_transport_cannot_do_it_refuses_naming_itself_and_what_would() {
        let bus = crate::Bus::in_process();
        let e = bus.link_watch().expect_err("no liveliness").to_string();
        assert!(e.contains("in-process") && e.contains("zenoh"), "{e}");
        let e = bus
            .offer("doc", Vec::new())
            .expect_err("no offers")
            .to_string();
        assert!(e.contains("in-process") && e.contains("queryables"), "{e}");
        assert_eq!(bus.zenoh_id(), None);
        assert_eq!(bus.port_counts(sailbench_bus_schema::COMPASS), None);
    }
}
