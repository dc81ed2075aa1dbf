//! In-process backend: per-subscriber queues in one process, no shared memory, deterministic.
//!
//! Each (publisher, subscriber) pair has its own single-producer single-consumer ring
//! (`rtrb`): a send is one push per subscriber and a receive one pop per message, with
//! acquire/release loads and stores only. An in-process run sends and receives about fifty
//! times per step, and the locked instructions a mutex per queue took for each of them were
//! most of what the bus cost a run (BENCHMARKS.md, "In one process: the bus").
//!
//! A publisher keeps its links and refreshes them only when the topic's generation moves (a
//! subscriber joined or left). A ring starts small and, when full, the publisher hands its
//! subscriber a bigger one and abandons the old: the subscriber reads the old one to its end
//! first, so each publisher's messages arrive in the order sent. Messages of different
//! publishers arrive grouped by publisher; `Subscriber::drain` orders them by (time, source,
//! seq) as on every backend.

use std::any::Any;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use rtrb::{Consumer, Producer, PushError, RingBuffer};
use sailbench_bus_schema::{Message, TopicInfo, TOPIC_SLOTS};

use crate::config::{BackendKind, BusConfig};
use crate::stats::BusStats;
use crate::transport::{self, Transport};
use crate::BusError;

/// A ring grows up to this many messages. A subscriber that does not read that many falls
/// behind by up to twice this: then its oldest ring is dropped, oldest messages first.
const QUEUE_LIMIT: usize = 1 << 16;

/// The first ring of a link; most hold one or two messages at a time.
const FIRST_RING: usize = 64;

/// Publisher ids, for telling one publisher's rings from another's.
static NEXT_PUBLISHER: AtomicU64 = AtomicU64::new(0);

/// A ring a publisher made for a subscriber, not yet taken by it.
struct Incoming<M> {
    publisher: u64,
    /// The publisher's older rings to this subscriber are to be dropped (it fell behind by
    /// more than [`QUEUE_LIMIT`]).
    reset: bool,
    ring: Consumer<M>,
}

/// One subscriber's mailbox for new rings; `open` is cleared when the subscriber is dropped.
struct Mailbox<M> {
    open: AtomicBool,
    incoming: Mutex<Vec<Incoming<M>>>,
    /// Rings put into `incoming` so far (changed under its lock).
    arrivals: AtomicU64,
}

impl<M> Mailbox<M> {
    fn lock(&self) -> MutexGuard<'_, Vec<Incoming<M>>> {
        self.incoming.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn deliver(&self, ring: Incoming<M>) {
        let mut incoming = self.lock();
        incoming.push(ring);
        self.arrivals.fetch_add(1, Ordering::Release);
    }
}

/// One topic's subscribers (each an `Arc<Mailbox<M>>` of the topic's type) and a generation
/// bumped on every join and leave.
#[derive(Default)]
struct TopicSubs {
    generation: AtomicU64,
    mailboxes: Mutex<Vec<Box<dyn Any + Send + Sync>>>,
}

impl TopicSubs {
    fn lock(&self) -> MutexGuard<'_, Vec<Box<dyn Any + Send + Sync>>> {
        self.mailboxes.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// The in-process switchboard: for each topic, the mailboxes of its subscribers.
pub(crate) struct Hub {
    topics: Vec<TopicSubs>,
}

impl std::fmt::Debug for Hub {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Hub")
    }
}

impl Hub {
    pub(crate) fn new() -> Self {
        Self {
            topics: (0..TOPIC_SLOTS).map(|_| TopicSubs::default()).collect(),
        }
    }
}

/// The in-process transport: every port of one bus handle (and of its clones) meets in one
/// hub. Also the queues through which a process's own subscribers read the topics it keeps
/// (`Bus::open_keeping_local`) on the other transports.
#[derive(Debug, Clone)]
pub struct InProcess {
    hub: Arc<Hub>,
}

impl InProcess {
    pub(crate) fn new() -> Self {
        Self {
            hub: Arc::new(Hub::new()),
        }
    }
}

impl Transport for InProcess {
    const KIND: BackendKind = BackendKind::InProcess;
    const NAME: &'static str = "in-process";
    const ALIASES: &'static [&'static str] = &["inprocess", "local"];
    const ONE_PROCESS: bool = true;
    const CARRIES_BYTES: bool = false;
    type Pub<M: Message> = PubPort<M>;
    type Sub<M: Message> = SubPort<M>;

    fn open(_: &BusConfig, _: &str) -> Result<Self, BusError> {
        Ok(Self::new())
    }

    fn local_pair(rig: &str, _: &std::path::Path) -> (BusConfig, BusConfig) {
        let c = BusConfig::of(BackendKind::InProcess, rig);
        (c.clone(), c)
    }

    /// In one process there is no other process to hear from: a remote subscriber hears
    /// what every subscriber hears.
    fn subscriber<M: Message>(&self, topic: &'static TopicInfo) -> Result<SubPort<M>, BusError> {
        Ok(SubPort::new(&self.hub, topic.index))
    }

    fn publisher<M: Message>(
        &self,
        topic: &'static TopicInfo,
        _: bool,
    ) -> Result<PubPort<M>, BusError> {
        Ok(PubPort::new(&self.hub, topic.index))
    }
}

impl<M: Message> transport::PubPort<M> for PubPort<M> {
    #[inline]
    fn send(&mut self, msg: &M, _: bool) -> Result<(), BusError> {
        self.send(msg);
        Ok(())
    }
}

impl<M: Message> transport::SubPort<M> for SubPort<M> {
    const QUEUED: bool = true;

    #[inline]
    fn try_recv(&mut self, _: &BusStats) -> Result<Option<M>, BusError> {
        Ok(self.try_recv())
    }

    #[inline]
    fn may_hold(&self) -> bool {
        self.may_hold()
    }

    /// Returns at once: an in-process publisher's send is a plain push with nothing to
    /// block on, and the caller polls again.
    fn wait(&mut self, _: std::time::Duration, _: &BusStats) -> Result<Option<M>, BusError> {
        Ok(None)
    }

    #[inline]
    fn take_with(&mut self, f: impl FnMut(M), _: &BusStats) -> Result<usize, BusError> {
        Ok(self.take_with(f))
    }
}

/// A publisher's ring to one subscriber.
struct Link<M> {
    mailbox: Arc<Mailbox<M>>,
    ring: Producer<M>,
}

/// Publishing end on one topic.
pub struct PubPort<M> {
    hub: Arc<Hub>,
    topic: usize,
    id: u64,
    /// Links to the topic's open subscribers as of `generation`.
    links: Vec<Link<M>>,
    generation: u64,
}

impl<M> std::fmt::Debug for PubPort<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        crate::port::fmt_port(
            f,
            "PubPort",
            &self.topic,
            ("subscribers", self.links.len() as u64),
        )
    }
}

impl<M: Message> PubPort<M> {
    pub(crate) fn new(hub: &Arc<Hub>, topic: usize) -> Self {
        let mut port = Self {
            hub: Arc::clone(hub),
            topic,
            id: NEXT_PUBLISHER.fetch_add(1, Ordering::Relaxed),
            links: Vec::new(),
            generation: u64::MAX,
        };
        port.refresh();
        port
    }

    /// Links to subscribers that joined since the last look; lets go of those that left.
    fn refresh(&mut self) {
        let subs = &self.hub.topics[self.topic];
        let list = subs.lock();
        // Read under the lock: a join or leave bumps it under the same lock.
        self.generation = subs.generation.load(Ordering::Acquire);
        let mut links = Vec::with_capacity(list.len());
        for mailbox in list
            .iter()
            .filter_map(|m| m.downcast_ref::<Arc<Mailbox<M>>>())
        {
            if !mailbox.open.load(Ordering::Acquire) {
                continue;
            }
            match self
                .links
                .iter()
                .position(|l| Arc::ptr_eq(&l.mailbox, mailbox))
            {
                Some(i) => links.push(self.links.swap_remove(i)),
                None => {
                    let (ring, consumer) = RingBuffer::new(FIRST_RING);
                    mailbox.deliver(Incoming {
                        publisher: self.id,
                        reset: false,
                        ring: consumer,
                    });
                    links.push(Link {
                        mailbox: Arc::clone(mailbox),
                        ring,
                    });
                }
            }
        }
        self.links = links;
    }

    pub(crate) fn send(&mut self, msg: &M) {
        if self.hub.topics[self.topic]
            .generation
            .load(Ordering::Acquire)
            != self.generation
        {
            self.refresh();
        }
        for link in &mut self.links {
            if let Err(PushError::Full(m)) = link.ring.push(*msg) {
                let cap = link.ring.buffer().capacity();
                let reset = cap >= QUEUE_LIMIT;
                let (mut ring, consumer) = RingBuffer::new((cap * 4).min(QUEUE_LIMIT));
                // A fresh ring has room for one.
                let _ = ring.push(m);
                link.mailbox.deliver(Incoming {
                    publisher: self.id,
                    reset,
                    ring: consumer,
                });
                // The old producer is dropped here: its ring is abandoned, read to its end.
                link.ring = ring;
            }
        }
    }
}

/// Receiving end on one topic.
pub struct SubPort<M: Message> {
    hub: Arc<Hub>,
    topic: usize,
    mailbox: Arc<Mailbox<M>>,
    /// (publisher, ring), oldest first.
    rings: Vec<(u64, Consumer<M>)>,
    arrivals: u64,
}

impl<M: Message> std::fmt::Debug for SubPort<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        crate::port::fmt_port(
            f,
            "SubPort",
            &self.topic,
            ("rings", self.rings.len() as u64),
        )
    }
}

impl<M: Message> SubPort<M> {
    pub(crate) fn new(hub: &Arc<Hub>, topic: usize) -> Self {
        let mailbox = Arc::new(Mailbox {
            open: AtomicBool::new(true),
            incoming: Mutex::new(Vec::new()),
            arrivals: AtomicU64::new(0),
        });
        let subs = &hub.topics[topic];
        let mut list = subs.lock();
        list.push(Box::new(Arc::clone(&mailbox)));
        subs.generation.fetch_add(1, Ordering::AcqRel);
        drop(list);
        Self {
            hub: Arc::clone(hub),
            topic,
            mailbox,
            rings: Vec::new(),
            arrivals: 0,
        }
    }

    /// Takes the rings publishers made since the last look, after the ones it holds.
    fn take_new_rings(&mut self) {
        if self.mailbox.arrivals.load(Ordering::Acquire) == self.arrivals {
            return;
        }
        let mut incoming = self.mailbox.lock();
        self.arrivals = self.mailbox.arrivals.load(Ordering::Acquire);
        for new in incoming.drain(..) {
            if new.reset {
                self.rings.retain(|(p, _)| *p != new.publisher);
            }
            self.rings.push((new.publisher, new.ring));
        }
    }

    /// Whether a read now could find a message: a new ring, or one with something in it. An
    /// abandoned ring read to its end is let go by the next read that runs.
    #[inline]
    pub(crate) fn may_hold(&self) -> bool {
        self.mailbox.arrivals.load(Ordering::Acquire) != self.arrivals
            || self.rings.iter().any(|(_, ring)| !ring.is_empty())
    }

    /// Moves every queued message to the end of `into`.
    #[cfg(test)]
    pub(crate) fn take_all(&mut self, into: &mut std::collections::VecDeque<M>) -> usize {
        self.take_with(|m| into.push_back(m))
    }

    /// Hands every queued message to `f`, each publisher's in the order sent; returns how
    /// many.
    pub(crate) fn take_with(&mut self, mut f: impl FnMut(M)) -> usize {
        self.take_new_rings();
        // A hand loop rather than `Vec::retain_mut`: a ring is dropped only once read to its
        // end after its publisher moved on (rare), and retain's bookkeeping on every call
        // cost more than the reading itself in the in-thread campaign (callgrind; BENCHMARKS.md
        // "In-process drain").
        let mut n = 0;
        let mut i = 0;
        while let Some((_, ring)) = self.rings.get_mut(i) {
            match next(ring) {
                Next::Message(m) => {
                    f(m);
                    n += 1;
                }
                Next::Empty => i += 1,
                Next::Done => {
                    self.rings.remove(i);
                }
            }
        }
        n
    }

    pub(crate) fn try_recv(&mut self) -> Option<M> {
        self.take_new_rings();
        let mut i = 0;
        while let Some((_, ring)) = self.rings.get_mut(i) {
            match next(ring) {
                Next::Message(m) => return Some(m),
                Next::Empty => i += 1,
                Next::Done => {
                    self.rings.remove(i);
                }
            }
        }
        None
    }
}

/// What a subscriber's ring has next.
enum Next<M> {
    Message(M),
    /// Nothing now; its publisher may push more.
    Empty,
    /// Read to its end and abandoned: it can be dropped.
    Done,
}

/// The next message of `ring`. An abandoned ring (its publisher moved on to a bigger one, or
/// is gone) is read to its end before it counts as done.
fn next<M: Message>(ring: &mut Consumer<M>) -> Next<M> {
    if let Ok(m) = ring.pop() {
        return Next::Message(m);
    }
    if !ring.is_abandoned() {
        return Next::Empty;
    }
    // Everything the publisher pushed before abandoning the ring is visible now.
    std::sync::atomic::fence(Ordering::Acquire);
    match ring.pop() {
        Ok(m) => Next::Message(m),
        Err(_) => Next::Done,
    }
}

impl<M: Message> Drop for SubPort<M> {
    fn drop(&mut self) {
        self.mailbox.open.store(false, Ordering::Release);
        let subs = &self.hub.topics[self.topic];
        let mut list = subs.lock();
        list.retain(|m| {
            m.downcast_ref::<Arc<Mailbox<M>>>()
                .is_none_or(|m| !Arc::ptr_eq(m, &self.mailbox))
        });
        subs.generation.fetch_add(1, Ordering::AcqRel);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_bus_schema::{Header, TrueWind, WIND};
    use std::collections::VecDeque;

    fn wind(t: u64) -> TrueWind {
        TrueWind {
            header: Header::at(t),
            speed_m_s: 1.3,
            from_deg: 0.0,
        }
    }

    fn times(s: &mut SubPort<TrueWind>) -> Vec<u64> {
        let mut got = VecDeque::new();
        s.take_all(&mut got);
        got.iter().map(|m| m.header.time_ns).collect()
    }

    #[test]
    fn subscribers_joining_and_leaving_are_seen_by_an_existing_publisher() {
        let hub = Arc::new(Hub::new());
        let mut p = PubPort::<TrueWind>::new(&hub, WIND.index);
        p.send(&wind(0)); // no subscriber yet: goes nowhere
        let mut a = SubPort::<TrueWind>::new(&hub, WIND.index);
        p.send(&wind(1));
        let mut b = SubPort::<TrueWind>::new(&hub, WIND.index);
        p.send(&wind(2));
        assert_eq!(times(&mut a), [1, 2]);
        assert_eq!(b.try_recv().map(|m| m.header.time_ns), Some(2));
        assert_eq!(b.try_recv(), None);
        drop(a);
        p.send(&wind(3));
        assert_eq!(p.links.len(), 1, "the dropped subscriber's ring is let go");
        assert_eq!(times(&mut b), [3]);
        assert_eq!(hub.topics[WIND.index].lock().len(), 1);
    }

    #[test]
    fn a_port_says_it_may_hold_messages_exactly_while_some_wait() {
        let hub = Arc::new(Hub::new());
        let mut s = SubPort::<TrueWind>::new(&hub, WIND.index);
        assert!(!s.may_hold());
        // A publisher that joins brings a ring: worth one read, which finds nothing.
        let mut p = PubPort::<TrueWind>::new(&hub, WIND.index);
        assert!(s.may_hold());
        assert!(times(&mut s).is_empty());
        assert!(!s.may_hold());
        p.send(&wind(1));
        assert!(s.may_hold());
        assert_eq!(times(&mut s), [1]);
        assert!(!s.may_hold());
        // What a publisher sent before it went is still there to read.
        p.send(&wind(2));
        drop(p);
        assert!(s.may_hold());
        assert_eq!(times(&mut s), [2]);
        assert!(!s.may_hold() && s.rings.is_empty());
    }

    #[test]
    fn a_backlog_grows_the_ring_and_keeps_its_order() {
        let hub = Arc::new(Hub::new());
        let mut s = SubPort::<TrueWind>::new(&hub, WIND.index);
        let mut p = PubPort::<TrueWind>::new(&hub, WIND.index);
        for t in 0..1000 {
            p.send(&wind(t));
        }
        // try_recv reads across the abandoned small rings in order too.
        assert_eq!(s.try_recv().map(|m| m.header.time_ns), Some(0));
        assert_eq!(times(&mut s), (1..1000).collect::<Vec<_>>());
        assert_eq!(s.rings.len(), 1, "the outgrown rings are let go");
        p.send(&wind(1000));
        assert_eq!(times(&mut s), [1000]);
    }

    #[test]
    fn each_publishers_messages_arrive_in_order_and_a_gone_publishers_rest_is_read() {
        let hub = Arc::new(Hub::new());
        let mut s = SubPort::<TrueWind>::new(&hub, WIND.index);
        let mut p = PubPort::<TrueWind>::new(&hub, WIND.index);
        let mut q = PubPort::<TrueWind>::new(&hub, WIND.index);
        for t in 0..100 {
            p.send(&wind(t));
            q.send(&wind(1000 + t));
        }
        drop(q);
        let got = times(&mut s);
        assert_eq!(got.len(), 200);
        let from_p: Vec<u64> = got.iter().copied().filter(|t| *t < 1000).collect();
        let from_q: Vec<u64> = got.iter().copied().filter(|t| *t >= 1000).collect();
        assert_eq!(from_p, (0..100).collect::<Vec<_>>());
        assert_eq!(from_q, (1000..1100).collect::<Vec<_>>());
        assert_eq!(s.rings.len(), 1, "the dropped publisher's ring is let go");
    }

    #[test]
    fn a_subscriber_far_behind_loses_its_oldest_messages() {
        let hub = Arc::new(Hub::new());
        let mut s = SubPort::<TrueWind>::new(&hub, WIND.index);
        let mut p = PubPort::<TrueWind>::new(&hub, WIND.index);
        let n = 2 * QUEUE_LIMIT as u64 + 10;
        for t in 0..n {
            p.send(&wind(t));
        }
        let got = times(&mut s);
        assert!(
            !got.is_empty() && got.len() <= 2 * QUEUE_LIMIT,
            "{}",
            got.len()
        );
        assert_eq!(*got.last().unwrap(), n - 1, "the newest is kept");
        assert!(
            got.windows(2).all(|w| w[1] == w[0] + 1),
            "what is kept is contiguous"
        );
    }

    #[test]
    fn subscribers_on_other_threads_get_everything_in_order() {
        let hub = Arc::new(Hub::new());
        let mut s = SubPort::<TrueWind>::new(&hub, WIND.index);
        let mut p = PubPort::<TrueWind>::new(&hub, WIND.index);
        let n = 20_000u64;
        let sender = std::thread::spawn(move || {
            for t in 0..n {
                p.send(&wind(t));
            }
        });
        let mut got = Vec::new();
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
        while (got.len() as u64) < n && std::time::Instant::now() < deadline {
            got.extend(times(&mut s));
            std::thread::yield_now();
        }
        sender.join().unwrap();
        got.extend(times(&mut s));
        assert_eq!(got, (0..n).collect::<Vec<_>>());
    }
}
