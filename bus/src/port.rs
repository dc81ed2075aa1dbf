//! Typed publishers and subscribers: what service code is written against.

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::{Duration, Instant};

use sailbench_bus_schema::{Message, Topic, HEARTBEAT, STEP_DONE, TICK};

use crate::fault::LossState;
use crate::node::NodeShared;
use crate::stats::BusStats;
use crate::transport::{AnyPub, AnySub};
use crate::{inproc, BusError};

/// A publisher's ends: its transport's port and, for a topic kept in its process
/// (`Bus::open_keeping_local`), the in-process queues of the process's own subscribers;
/// the transport's port then carries it to other processes', while one listens.
pub(crate) struct PubInner<M: Message> {
    port: AnyPub<M>,
    kept: Option<inproc::PubPort<M>>,
}

impl<M: Message> PubInner<M> {
    pub(crate) fn new(port: AnyPub<M>, kept: Option<inproc::PubPort<M>>) -> Self {
        Self { port, kept }
    }

    /// Calls `routed` with whether a message sent now reaches every subscriber (see
    /// [`crate::transport::PubPort::watch_routes`]). A kept topic counts as routed at
    /// once: no participant elsewhere waits for it.
    pub(crate) fn watch_routes(
        &mut self,
        routed: impl Fn(bool) + Send + Sync + 'static,
    ) -> Result<(), BusError> {
        match self.kept {
            Some(_) => {
                routed(true);
                Ok(())
            }
            None => self.port.watch_routes(routed),
        }
    }

    #[inline]
    fn send(&mut self, msg: &M, wake: bool) -> Result<(), BusError> {
        match &mut self.kept {
            None => self.port.send(msg, wake),
            Some(queues) => {
                queues.send(msg);
                if self.port.listened() {
                    self.port.send(msg, false)?;
                }
                Ok(())
            }
        }
    }
}

/// How a port shows in `{:?}`: what it is, its topic and one count.
pub(crate) fn fmt_port(
    f: &mut std::fmt::Formatter<'_>,
    what: &str,
    topic: &dyn std::fmt::Debug,
    count: (&str, u64),
) -> std::fmt::Result {
    f.debug_struct(what)
        .field("topic", topic)
        .field(count.0, &count.1)
        .finish()
}

/// Publishes messages of type `M` on one topic.
///
/// [`Publisher::publish`] stamps the header: the time the caller gives (the step's sim time),
/// the next sequence number and the node id.
pub struct Publisher<M: Message> {
    topic: Topic<M>,
    inner: PubInner<M>,
    seq: u64,
    source: u32,
    node: Arc<NodeShared>,
}

impl<M: Message> std::fmt::Debug for Publisher<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        fmt_port(f, "Publisher", &self.topic.name(), ("seq", self.seq))
    }
}

impl<M: Message> Publisher<M> {
    pub(crate) fn new(
        topic: Topic<M>,
        inner: PubInner<M>,
        source: u32,
        node: Arc<NodeShared>,
    ) -> Self {
        Self {
            topic,
            inner,
            seq: 0,
            source,
            node,
        }
    }

    /// The topic.
    pub fn topic(&self) -> Topic<M> {
        self.topic
    }

    /// Messages published so far.
    pub fn published(&self) -> u64 {
        self.seq
    }

    /// Stamps `msg` with `time_ns`, the sequence number and the node id, and sends it.
    pub fn publish(&mut self, time_ns: u64, msg: M) -> Result<(), BusError> {
        self.stamp_and_send(time_ns, msg, true)
    }

    /// Sends `msg` with its header untouched (the bridge forwards what others stamped).
    pub fn forward(&mut self, msg: &M) -> Result<(), BusError> {
        self.send(msg)
    }

    /// Sends `msg` with its header untouched and counts it as this node's publication, so
    /// lockstep peers wait for it like for any message of the step (a replayer putting a
    /// recording back on the bus with the original times, sources and sequence numbers).
    pub fn republish(&mut self, msg: &M) -> Result<(), BusError> {
        self.send(msg)?;
        self.node.count_published(self.topic.index);
        Ok(())
    }

    /// As [`Publisher::publish`], but blocked subscribers are not woken (iceoryx2's wake
    /// event is not notified): the caller sends several messages, then [`Publisher::wake`]
    /// once. The lockstep participants of one process answer a tick this way.
    pub(crate) fn publish_quiet(&mut self, time_ns: u64, msg: M) -> Result<(), BusError> {
        self.stamp_and_send(time_ns, msg, false)
    }

    fn stamp_and_send(&mut self, time_ns: u64, mut msg: M, wake: bool) -> Result<(), BusError> {
        let h = msg.header_mut();
        h.time_ns = time_ns;
        h.seq = self.seq;
        h.source = self.source;
        self.send_as(&msg, wake)?;
        self.seq += 1;
        self.node.count_published(self.topic.index);
        Ok(())
    }

    /// Wakes the subscribers blocked on this topic (a no-op but on iceoryx2's wake topics).
    pub(crate) fn wake(&self) -> Result<(), BusError> {
        self.inner.port.wake()
    }

    fn send(&mut self, msg: &M) -> Result<(), BusError> {
        self.send_as(msg, true)
    }

    fn send_as(&mut self, msg: &M, wake: bool) -> Result<(), BusError> {
        self.inner.send(msg, wake)
    }
}

/// Receives messages of type `M` from one topic.
///
/// Two ways to read:
/// - [`Subscriber::try_recv`] / [`Subscriber::recv_timeout`]: the next message as it arrives;
/// - [`Subscriber::drain`]: what a lockstep step may see, every message stamped before the
///   step's time, in a deterministic order, after all messages of earlier steps have arrived.
pub struct Subscriber<M: Message> {
    topic: Topic<M>,
    inner: AnySub<M>,
    stats: Arc<BusStats>,
    node: Arc<NodeShared>,
    /// Messages taken from the backend so far.
    received: u64,
    /// Handed out by `drain` or `try_recv`.
    delivered: u64,
    /// Received, not yet handed out.
    pending: VecDeque<M>,
    out: Vec<M>,
    /// Injected loss, for fault scenarios.
    loss: Option<LossState>,
}

impl<M: Message> std::fmt::Debug for Subscriber<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        fmt_port(
            f,
            "Subscriber",
            &self.topic.name(),
            ("received", self.received),
        )
    }
}

impl<M: Message> Subscriber<M> {
    pub(crate) fn new(
        topic: Topic<M>,
        inner: AnySub<M>,
        stats: Arc<BusStats>,
        node: Arc<NodeShared>,
    ) -> Self {
        Self {
            topic,
            inner,
            stats,
            node,
            received: 0,
            delivered: 0,
            pending: VecDeque::new(),
            out: Vec::new(),
            loss: None,
        }
    }

    /// The topic.
    pub fn topic(&self) -> Topic<M> {
        self.topic
    }

    pub(crate) fn set_loss(&mut self, loss: Option<LossState>) {
        self.loss = loss;
    }

    /// Messages lost to injected loss (see [`crate::Bus::inject_loss`]).
    pub fn lost(&self) -> u64 {
        self.loss.as_ref().map_or(0, |l| l.lost)
    }

    /// Messages received from the backend so far.
    pub fn received(&self) -> u64 {
        self.received
    }

    fn poll(&mut self) -> Result<Option<M>, BusError> {
        let m = self.inner.try_recv(&self.stats)?;
        if m.is_some() {
            self.received += 1;
        }
        Ok(m)
    }

    /// Moves everything the backend holds into `pending`.
    fn poll_all(&mut self) -> Result<(), BusError> {
        let pending = &mut self.pending;
        self.received += self
            .inner
            .take_with(|m| pending.push_back(m), &self.stats)? as u64;
        Ok(())
    }

    fn wait_backend(&mut self, timeout: Duration) -> Result<Option<M>, BusError> {
        if let Some(m) = self.poll()? {
            return Ok(Some(m));
        }
        let m = self.inner.wait(timeout, &self.stats)?;
        self.received += u64::from(m.is_some());
        Ok(m)
    }

    fn early(&self, now_ns: u64) -> u64 {
        self.pending
            .iter()
            .filter(|m| m.header().time_ns < now_ns)
            .count() as u64
    }

    /// The next message, if one is there.
    pub fn try_recv(&mut self) -> Result<Option<M>, BusError> {
        let m = match self.pending.pop_front() {
            Some(m) => Some(m),
            None => self.poll()?,
        };
        self.delivered += u64::from(m.is_some());
        Ok(m)
    }

    /// The next message, waiting at most `timeout`.
    pub fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<M>, BusError> {
        if let Some(m) = self.pending.pop_front() {
            self.delivered += 1;
            return Ok(Some(m));
        }
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if let Some(m) = self.wait_backend(left.min(Duration::from_millis(50)))? {
                self.delivered += 1;
                return Ok(Some(m));
            }
            if left.is_zero() {
                return Ok(None);
            }
        }
    }

    /// Every message stamped before `now_ns`, ordered by (time, source, seq).
    ///
    /// Under the lockstep clock this first waits until as many messages have arrived on this
    /// topic as all participants had published up to the previous step (the tick's
    /// watermark), so a step sees the same inputs whether its peers share the process, sit
    /// in other processes, or on the far side of a zenoh link. Messages stamped `now_ns` or
    /// later (published during this step by faster peers) wait for the next step.
    pub fn drain(&mut self, now_ns: u64) -> Result<&[M], BusError> {
        let want = match self.topic.index {
            i if i == TICK.index || i == STEP_DONE.index || i == HEARTBEAT.index => 0,
            i => self.node.watermark(i),
        };
        // Under the lockstep clock the watermark says how many messages of earlier steps
        // there are: when they are all here already (most topics, most steps), the port is
        // not read at all, since each receive walks the topic's publisher slots. Messages
        // faster peers sent during this step then wait in the port for the next drain,
        // which hands them out in the same order. Always read: without the clock, in one
        // process (taking everything is one swap), topics without watermarks (the
        // clock's own, and any no participant has published on yet: what only a
        // non-participant sends must not pile up in a zenoh queue), and a last drain of
        // everything (`u64::MAX`, a recorder closing).
        let queued = self.inner.queued();
        // In one process without watermarks most drains find nothing: a port that surely
        // holds nothing, with nothing kept from before, has no messages of earlier steps.
        if want == 0 && queued && self.pending.is_empty() && !self.inner.may_hold() {
            self.out.clear();
            return Ok(&self.out);
        }
        let settled = want > 0
            && now_ns != u64::MAX
            && !queued
            && self.delivered + self.early(now_ns) >= want;
        // In process without watermarks the rings are read straight into the step's
        // messages and the kept ones, after what was received before (one copy each).
        let direct = want == 0 && queued;
        if !settled && !direct {
            self.poll_all()?;
        }
        if want > self.delivered {
            let mut have = self.delivered + self.early(now_ns);
            let timeout = self.node.lockstep_timeout();
            let start = Instant::now();
            while have < want {
                let left = timeout.saturating_sub(start.elapsed());
                if left.is_zero() {
                    return Err(BusError::Timeout {
                        what: format!(
                            "topic '{}': {} of {} messages of earlier steps",
                            self.topic.name(),
                            have,
                            want
                        ),
                        waited_ms: timeout.as_millis() as u64,
                    });
                }
                if let Some(m) = self.wait_backend(left.min(Duration::from_millis(5)))? {
                    self.pending.push_back(m);
                }
                self.poll_all()?;
                have = self.delivered + self.early(now_ns);
            }
        }
        self.out.clear();
        // One pass: messages of earlier steps out, later ones kept in their order (rotated
        // to the back of `pending`).
        for _ in 0..self.pending.len() {
            let Some(m) = self.pending.pop_front() else {
                break;
            };
            if m.header().time_ns < now_ns {
                self.out.push(m);
            } else {
                self.pending.push_back(m);
            }
        }
        if direct {
            let (out, pending) = (&mut self.out, &mut self.pending);
            self.received += self.inner.take_with(
                |m| {
                    if m.header().time_ns < now_ns {
                        out.push(m);
                    } else {
                        pending.push_back(m);
                    }
                },
                &self.stats,
            )? as u64;
        }
        self.delivered += self.out.len() as u64;
        if self.out.len() > 1 {
            self.out
                .sort_by_key(|m| (m.header().time_ns, m.header().source, m.header().seq));
        }
        if let Some(loss) = &mut self.loss {
            self.out.retain(|m| loss.passes(m.header().time_ns));
        }
        Ok(&self.out)
    }

    /// The newest message of [`Subscriber::drain`], if any.
    pub fn latest(&mut self, now_ns: u64) -> Result<Option<M>, BusError> {
        Ok(self.drain(now_ns)?.last().copied())
    }

    /// Ignore what this publisher (of the same process) sends; the bridge uses it against
    /// echo loops on iceoryx2.
    pub(crate) fn ignore_publisher(&mut self, publisher: &Publisher<M>) {
        if publisher.inner.kept.is_none() {
            self.inner.ignore_own(&publisher.inner.port);
        }
    }
}
