//! A link with faults between the PC and the Pi, in user space: a TCP or UDP proxy that
//! listens on one address, forwards to another, and per direction delays, throttles, drops,
//! reorders, stalls or cuts what it carries. It stands in for `netem` (which the kernel of
//! the bench machines does not have) on loopback, between network namespaces, or between a
//! real PC and Pi (`sailbench link-proxy`).
//!
//! The PC's router listens on the rig's endpoint; point the Pi side's endpoint at the
//! proxy's listen address and the proxy's target at the router. "Up" is what the listening
//! side's clients send (the Pi to the PC), "down" the answers.
//!
//! What each fault means on each protocol (the secured rigs use `quic/`, i.e. UDP; `tcp/`
//! and `tls/` endpoints are TCP):
//!
//! | fault | UDP (`quic/`) | TCP (`tcp/`, `tls/`) |
//! |---|---|---|
//! | delay + jitter | each datagram leaves `delay + U(0, jitter)` after it arrived, never before the one ahead of it (order kept) | each chunk read is written `delay + U(0, jitter)` later, in order |
//! | rate | the direction carries at most `rate` bytes/s; a datagram that would wait over [`UDP_QUEUE`] (0.1 s) in the queue is dropped (a router's tail drop) | the stream is paced to `rate` bytes/s; nothing is lost, the sender is held back |
//! | drop `p` | each datagram is lost with probability `p` | a stream cannot lose bytes and stay a stream: each chunk cuts its connection with probability `p`, a seeded moment |
//! | reorder `p` | a datagram is held [`Faults::reorder_hold`] longer with probability `p`; those behind it overtake it | not possible: TCP delivers in order, refused |
//! | stall | from `stall_at` for `stall_for` every datagram is lost (a black-out), then the link carries again | nothing is forwarded; the bytes wait in the proxy and flow after the stall (the peers see silence, then the backlog) |
//! | cut | from `cut_at` on every datagram is lost, for good (UDP has no close: the peers see silence) | every connection is closed on both sides and new ones are closed at once |
//!
//! Times (`stall_at`, `cut_at`) count from the proxy's start; [`FaultLink::stall`] and
//! [`FaultLink::cut`] act now. Random draws (jitter, drop, reorder) come from one seeded
//! generator per direction, so the same seed draws the same sequence (which datagram a draw
//! falls on still depends on the traffic).

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream, UdpSocket};
use tokio::sync::{mpsc, watch};

/// A datagram that would wait longer than this behind the rate limit is dropped (a
/// router's buffer). Short of zenoh's lease (1 s on the shipped rigs): QUIC's congestion
/// control fills whatever buffer there is, and a queue as long as the lease holds the
/// keep-alives back until the session is declared lost.
pub const UDP_QUEUE: Duration = Duration::from_millis(100);
/// At most this many UDP client addresses are served at once; datagrams of more are dropped.
pub const MAX_UDP_SESSIONS: usize = 256;
/// At most this many TCP connections at once; more are closed at once.
pub const MAX_TCP_CONNECTIONS: usize = 256;
/// Largest fault time or duration accepted (a day).
const MAX_TIME: Duration = Duration::from_secs(86_400);

/// What the link carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Protocol {
    /// TCP streams (`tcp/`, `tls/` endpoints).
    Tcp,
    /// UDP datagrams (`quic/`, `udp/` endpoints).
    Udp,
}

impl Protocol {
    /// "tcp" or "udp".
    pub fn name(self) -> &'static str {
        match self {
            Self::Tcp => "tcp",
            Self::Udp => "udp",
        }
    }
}

/// The faults of one direction.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Faults {
    /// Fixed delay.
    pub delay: Duration,
    /// Uniform extra delay in [0, jitter).
    pub jitter: Duration,
    /// Throughput limit, bytes per second.
    pub rate_bytes_s: Option<u64>,
    /// Probability of a drop (UDP: the datagram; TCP: the connection is cut), 0 to 1.
    pub drop: f64,
    /// Probability that a datagram is held back and overtaken (UDP only), 0 to 1.
    pub reorder: f64,
    /// How much longer a reordered datagram is held (default 5 ms when zero).
    pub reorder_hold: Duration,
    /// A stall: from this time after the start, for `stall_for`.
    pub stall_at: Option<Duration>,
    /// How long the stall lasts.
    pub stall_for: Duration,
    /// The link is cut at this time after the start.
    pub cut_at: Option<Duration>,
}

/// A proxy's configuration.
#[derive(Debug, Clone)]
pub struct LinkConfig {
    /// TCP or UDP.
    pub protocol: Protocol,
    /// Where the proxy listens (port 0: any free port, see [`FaultLink::local_addr`]).
    pub listen: SocketAddr,
    /// Where it forwards to.
    pub to: SocketAddr,
    /// Faults on what the listening side's clients send.
    pub up: Faults,
    /// Faults on the answers.
    pub down: Faults,
    /// Seed of the random draws.
    pub seed: u64,
}

/// Why a proxy cannot start.
#[derive(Debug, thiserror::Error)]
pub enum FaultLinkError {
    /// A fault value is out of range.
    #[error("link fault {key} = {value}: expected {expected}")]
    Config {
        /// The fault's name (with its direction).
        key: String,
        /// The value given.
        value: String,
        /// What would be accepted.
        expected: String,
    },
    /// An address does not parse.
    #[error("link address {value:?}: expected {expected}")]
    Address {
        /// The text given.
        value: String,
        /// What would be accepted.
        expected: &'static str,
    },
    /// The listen address cannot be bound, or the runtime not started.
    #[error("link proxy: {what}: {source}")]
    Io {
        /// What was attempted.
        what: String,
        /// The cause.
        source: std::io::Error,
    },
}

/// An address as `sailbench link-proxy` takes it: `IP:PORT`, or with a zenoh-style prefix
/// that names the protocol (`quic/` and `udp/` are UDP, `tcp/` and `tls/` TCP). Host names
/// are refused (no lookup).
pub fn parse_address(text: &str) -> Result<(Option<Protocol>, SocketAddr), FaultLinkError> {
    const EXPECTED: &str =
        "IP:PORT (e.g. 127.0.0.1:7448 or [::1]:7448), optionally after quic/, udp/, tcp/ or tls/";
    let bad = || FaultLinkError::Address {
        value: text.to_string(),
        expected: EXPECTED,
    };
    let (proto, addr) = match text.split_once('/') {
        Some(("quic" | "udp", a)) => (Some(Protocol::Udp), a),
        Some(("tcp" | "tls", a)) => (Some(Protocol::Tcp), a),
        Some(_) => return Err(bad()),
        None => (None, text),
    };
    let addr: SocketAddr = addr.parse().map_err(|_| bad())?;
    Ok((proto, addr))
}

impl LinkConfig {
    /// Checks every value; names the direction and the fault of a bad one.
    pub fn validate(&self) -> Result<(), FaultLinkError> {
        if self.to.port() == 0 {
            return Err(FaultLinkError::Address {
                value: self.to.to_string(),
                expected: "a target with a port other than 0",
            });
        }
        for (dir, f) in [("up", &self.up), ("down", &self.down)] {
            let bad = |key: &str, value: String, expected: &str| FaultLinkError::Config {
                key: format!("{dir}.{key}"),
                value,
                expected: expected.to_string(),
            };
            for (key, d) in [
                ("delay", f.delay),
                ("jitter", f.jitter),
                ("reorder_hold", f.reorder_hold),
                ("stall_for", f.stall_for),
            ] {
                if d > MAX_TIME {
                    return Err(bad(key, format!("{d:?}"), "at most a day"));
                }
            }
            for (key, t) in [("stall_at", f.stall_at), ("cut_at", f.cut_at)] {
                if t.is_some_and(|t| t > MAX_TIME) {
                    return Err(bad(key, format!("{t:?}"), "at most a day after the start"));
                }
            }
            for (key, p) in [("drop", f.drop), ("reorder", f.reorder)] {
                if !(0.0..=1.0).contains(&p) {
                    return Err(bad(key, p.to_string(), "a probability from 0 to 1"));
                }
            }
            if f.rate_bytes_s == Some(0) {
                return Err(bad("rate", "0".into(), "at least 1 byte/s"));
            }
            if f.stall_at.is_some() && f.stall_for.is_zero() {
                return Err(bad("stall_for", "0 s".into(), "a stall longer than 0 s"));
            }
            if self.protocol == Protocol::Tcp && f.reorder > 0.0 {
                return Err(bad(
                    "reorder",
                    f.reorder.to_string(),
                    "0 on a TCP link (a stream is delivered in order; reorder needs udp)",
                ));
            }
        }
        Ok(())
    }
}

/// What one direction did so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DirectionStats {
    /// Datagrams (UDP) or chunks (TCP) forwarded.
    pub forwarded: u64,
    /// Bytes forwarded.
    pub bytes: u64,
    /// Datagrams lost to `drop`.
    pub dropped: u64,
    /// Datagrams lost to the rate limit's queue, or to a full session.
    pub queue_dropped: u64,
    /// Datagrams lost in a stall or after a cut.
    pub blacked_out: u64,
    /// Datagrams held back by `reorder`.
    pub reordered: u64,
}

/// What the proxy did so far.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Listening side to target.
    pub up: DirectionStats,
    /// Target to listening side.
    pub down: DirectionStats,
    /// TCP connections accepted or UDP client addresses seen.
    pub peers: u64,
    /// TCP connections cut (by `cut` or `drop`).
    pub cut_connections: u64,
}

#[derive(Debug, Default)]
struct DirCounters {
    forwarded: AtomicU64,
    bytes: AtomicU64,
    dropped: AtomicU64,
    queue_dropped: AtomicU64,
    blacked_out: AtomicU64,
    reordered: AtomicU64,
}

impl DirCounters {
    fn snapshot(&self) -> DirectionStats {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        DirectionStats {
            forwarded: g(&self.forwarded),
            bytes: g(&self.bytes),
            dropped: g(&self.dropped),
            queue_dropped: g(&self.queue_dropped),
            blacked_out: g(&self.blacked_out),
            reordered: g(&self.reordered),
        }
    }
}

fn bump(a: &AtomicU64, n: u64) {
    a.fetch_add(n, Ordering::Relaxed);
}

/// Whether the link carries at a moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Gate {
    Open,
    /// Stalled until this time after the start.
    Stalled(Duration),
    Cut,
}

/// The stalls and the cut of one direction, times after the start.
#[derive(Debug, Default, Clone)]
struct Schedule {
    stalls: Vec<(Duration, Duration)>,
    cut_at: Option<Duration>,
}

impl Schedule {
    fn of(f: &Faults) -> Self {
        Self {
            stalls: f
                .stall_at
                .map(|s| (s, s.saturating_add(f.stall_for)))
                .into_iter()
                .collect(),
            cut_at: f.cut_at,
        }
    }

    fn gate(&self, t: Duration) -> Gate {
        if self.cut_at.is_some_and(|c| t >= c) {
            return Gate::Cut;
        }
        // The latest end among the stalls covering t (overlapping stalls join).
        let mut until = None;
        let mut t2 = t;
        loop {
            let end = self
                .stalls
                .iter()
                .filter(|(s, e)| *s <= t2 && t2 < *e)
                .map(|(_, e)| *e)
                .max();
            match end {
                Some(e) if Some(e) != until => {
                    until = Some(e);
                    t2 = e;
                }
                _ => break,
            }
        }
        until.map_or(Gate::Open, Gate::Stalled)
    }
}

/// What the shaper decided for one datagram or chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Verdict {
    /// Leave at this time after the start; `reordered` when it was held back.
    Send { at: Duration, reordered: bool },
    /// Lost to `drop` (TCP: cut the connection).
    Drop,
    /// Lost to the rate limit's queue.
    QueueFull,
}

/// The pure part of one direction: when each datagram or chunk leaves, from its arrival
/// time and length (times after the start, no clock read).
#[derive(Debug)]
struct Shaper {
    faults: Faults,
    protocol: Protocol,
    rng: u64,
    /// When the last in-order item leaves.
    last_out: Duration,
    /// When the rate-limited link is free again.
    free_at: Duration,
}

impl Shaper {
    fn new(faults: Faults, protocol: Protocol, seed: u64) -> Self {
        Self {
            faults,
            protocol,
            rng: seed,
            last_out: Duration::ZERO,
            free_at: Duration::ZERO,
        }
    }

    fn uniform(&mut self) -> f64 {
        crate::fault::splitmix_unit(&mut self.rng)
    }

    fn decide(&mut self, arrival: Duration, len: usize) -> Verdict {
        let f = self.faults;
        if f.drop > 0.0 && self.uniform() < f.drop {
            return Verdict::Drop;
        }
        let mut sent = arrival;
        if let Some(rate) = f.rate_bytes_s {
            let start = self.free_at.max(arrival);
            if self.protocol == Protocol::Udp && start - arrival > UDP_QUEUE {
                return Verdict::QueueFull;
            }
            let wire = Duration::from_secs_f64(len as f64 / rate as f64);
            self.free_at = start + wire;
            sent = self.free_at;
        }
        let jitter = if f.jitter.is_zero() {
            Duration::ZERO
        } else {
            f.jitter.mul_f64(self.uniform())
        };
        let at = sent + f.delay + jitter;
        if self.protocol == Protocol::Udp && f.reorder > 0.0 && self.uniform() < f.reorder {
            let hold = if f.reorder_hold.is_zero() {
                Duration::from_millis(5)
            } else {
                f.reorder_hold
            };
            return Verdict::Send {
                at: at.max(self.last_out) + hold,
                reordered: true,
            };
        }
        self.last_out = self.last_out.max(at);
        Verdict::Send {
            at: self.last_out,
            reordered: false,
        }
    }
}

/// One direction's shared state: its shaper, schedule and counters.
#[derive(Debug)]
struct Direction {
    shaper: Mutex<Shaper>,
    schedule: Mutex<Schedule>,
    stats: DirCounters,
}

impl Direction {
    fn new(f: Faults, protocol: Protocol, seed: u64) -> Self {
        Self {
            shaper: Mutex::new(Shaper::new(f, protocol, seed)),
            schedule: Mutex::new(Schedule::of(&f)),
            stats: DirCounters::default(),
        }
    }

    fn decide(&self, arrival: Duration, len: usize) -> Verdict {
        self.shaper
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .decide(arrival, len)
    }

    fn gate(&self, t: Duration) -> Gate {
        self.schedule
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .gate(t)
    }
}

#[derive(Debug)]
struct Shared {
    origin: Instant,
    up: Direction,
    down: Direction,
    peers: AtomicU64,
    cut_connections: AtomicU64,
    /// True once the link is cut (wakes the TCP connections).
    cut: watch::Sender<bool>,
    events: Mutex<Vec<String>>,
}

impl Shared {
    fn now(&self) -> Duration {
        self.origin.elapsed()
    }

    fn event(&self, at: Duration, what: String) {
        tracing::info!("link proxy: t = {:.3} s: {what}", at.as_secs_f64());
        let mut e = self.events.lock().unwrap_or_else(|e| e.into_inner());
        if e.len() < 10_000 {
            e.push(format!("t = {:.3} s: {what}", at.as_secs_f64()));
        }
    }

    fn dir(&self, up: bool) -> &Direction {
        if up {
            &self.up
        } else {
            &self.down
        }
    }
}

/// A running proxy; it stops when dropped.
#[derive(Debug)]
pub struct FaultLink {
    local: SocketAddr,
    shared: Arc<Shared>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl FaultLink {
    /// Checks `cfg`, binds the listen address and starts forwarding on a thread of its own.
    pub fn start(cfg: LinkConfig) -> Result<Self, FaultLinkError> {
        cfg.validate()?;
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|source| FaultLinkError::Io {
                what: "cannot start its runtime".into(),
                source,
            })?;
        let bind_err = |source| FaultLinkError::Io {
            what: format!("cannot listen on {} {}", cfg.protocol.name(), cfg.listen),
            source,
        };
        enum Bound {
            Tcp(TcpListener),
            Udp(UdpSocket),
        }
        let bound = rt.block_on(async {
            match cfg.protocol {
                Protocol::Tcp => TcpListener::bind(cfg.listen).await.map(Bound::Tcp),
                Protocol::Udp => UdpSocket::bind(cfg.listen).await.map(Bound::Udp),
            }
        });
        let bound = bound.map_err(bind_err)?;
        let local = match &bound {
            Bound::Tcp(l) => l.local_addr(),
            Bound::Udp(s) => s.local_addr(),
        }
        .map_err(bind_err)?;
        let (cut, _) = watch::channel(false);
        let shared = Arc::new(Shared {
            origin: Instant::now(),
            up: Direction::new(cfg.up, cfg.protocol, cfg.seed),
            down: Direction::new(cfg.down, cfg.protocol, cfg.seed ^ 0x5eed_d0e5_0000_0001),
            peers: AtomicU64::new(0),
            cut_connections: AtomicU64::new(0),
            cut,
            events: Mutex::new(Vec::new()),
        });
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let sh = Arc::clone(&shared);
        let to = cfg.to;
        let (up, down) = (cfg.up, cfg.down);
        let thread = std::thread::Builder::new()
            .name("link-proxy".into())
            .spawn(move || {
                rt.block_on(async move {
                    tokio::spawn(announce(Arc::clone(&sh), up, down));
                    let serve = async {
                        match bound {
                            Bound::Tcp(l) => serve_tcp(l, to, sh).await,
                            Bound::Udp(s) => serve_udp(s, to, sh).await,
                        }
                    };
                    tokio::select! {
                        _ = serve => {}
                        _ = stopped => {}
                    }
                });
            })
            .map_err(|source| FaultLinkError::Io {
                what: "cannot start its thread".into(),
                source,
            })?;
        Ok(Self {
            local,
            shared,
            stop: Some(stop),
            thread: Some(thread),
        })
    }

    /// The address the proxy listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// Time since the proxy started.
    pub fn elapsed(&self) -> Duration {
        self.shared.now()
    }

    /// Stalls both directions from now for `d`.
    pub fn stall(&self, d: Duration) {
        let now = self.shared.now();
        for dir in [&self.shared.up, &self.shared.down] {
            let mut s = dir.schedule.lock().unwrap_or_else(|e| e.into_inner());
            s.stalls.push((now, now.saturating_add(d)));
        }
        self.shared.event(
            now,
            format!("stall for {:.3} s (both directions)", d.as_secs_f64()),
        );
    }

    /// Cuts both directions now, for good.
    pub fn cut(&self) {
        let now = self.shared.now();
        for dir in [&self.shared.up, &self.shared.down] {
            let mut s = dir.schedule.lock().unwrap_or_else(|e| e.into_inner());
            s.cut_at = Some(s.cut_at.map_or(now, |c| c.min(now)));
        }
        self.shared.cut.send_replace(true);
        self.shared.event(now, "cut (both directions)".into());
    }

    /// What the proxy did so far.
    pub fn stats(&self) -> LinkStats {
        LinkStats {
            up: self.shared.up.stats.snapshot(),
            down: self.shared.down.stats.snapshot(),
            peers: self.shared.peers.load(Ordering::Relaxed),
            cut_connections: self.shared.cut_connections.load(Ordering::Relaxed),
        }
    }

    /// The stalls, cuts and peers seen since the last call, one line each with its time.
    pub fn take_events(&self) -> Vec<String> {
        std::mem::take(&mut *self.shared.events.lock().unwrap_or_else(|e| e.into_inner()))
    }
}

impl Drop for FaultLink {
    fn drop(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Reports the scheduled stalls and cuts as they begin (and wakes the TCP connections at a
/// scheduled cut).
async fn announce(sh: Arc<Shared>, up: Faults, down: Faults) {
    let mut marks: Vec<(Duration, String, bool)> = Vec::new();
    for (name, f) in [("up", up), ("down", down)] {
        if let Some(s) = f.stall_at {
            marks.push((
                s,
                format!("{name}: stall for {:.3} s", f.stall_for.as_secs_f64()),
                false,
            ));
            marks.push((s + f.stall_for, format!("{name}: stall ends"), false));
        }
        if let Some(c) = f.cut_at {
            marks.push((c, format!("{name}: cut"), true));
        }
    }
    marks.sort_by_key(|m| m.0);
    for (at, what, cut) in marks {
        tokio::time::sleep_until((sh.origin + at).into()).await;
        if cut {
            sh.cut.send_replace(true);
        }
        sh.event(at, what);
    }
}

async fn serve_tcp(listener: TcpListener, to: SocketAddr, sh: Arc<Shared>) {
    let open = Arc::new(AtomicU64::new(0));
    loop {
        let Ok((client, from)) = listener.accept().await else {
            // Out of file descriptors and the like: wait, then accept again.
            tokio::time::sleep(Duration::from_millis(50)).await;
            continue;
        };
        let now = sh.now();
        let cut = sh.up.gate(now) == Gate::Cut || sh.down.gate(now) == Gate::Cut;
        if cut || open.load(Ordering::Relaxed) >= MAX_TCP_CONNECTIONS as u64 {
            // Dropping the stream closes it.
            continue;
        }
        bump(&sh.peers, 1);
        sh.event(now, format!("tcp connection from {from}"));
        let sh = Arc::clone(&sh);
        let open = Arc::clone(&open);
        tokio::spawn(async move {
            open.fetch_add(1, Ordering::Relaxed);
            match TcpStream::connect(to).await {
                Ok(server) => {
                    let _ = client.set_nodelay(true);
                    let _ = server.set_nodelay(true);
                    tcp_connection(client, server, &sh).await;
                }
                Err(e) => sh.event(sh.now(), format!("cannot connect to {to}: {e}")),
            }
            open.fetch_sub(1, Ordering::Relaxed);
        });
    }
}

/// Forwards one connection both ways until either side closes, or the link or this
/// connection is cut (then both sockets are dropped: both sides see the close).
async fn tcp_connection(client: TcpStream, server: TcpStream, sh: &Arc<Shared>) {
    let (cr, cw) = client.into_split();
    let (sr, sw) = server.into_split();
    let (conn_cut, _) = watch::channel(false);
    let up = tcp_direction(cr, sw, true, sh, &conn_cut);
    let down = tcp_direction(sr, cw, false, sh, &conn_cut);
    let cut = async {
        tokio::select! {
            _ = until_true(sh.cut.subscribe()) => {}
            _ = until_true(conn_cut.subscribe()) => {}
        }
    };
    tokio::select! {
        _ = async { tokio::join!(up, down) } => {}
        _ = cut => {
            bump(&sh.cut_connections, 1);
        }
    }
}

/// Returns once `rx` holds true (never, when its sender is gone while false).
async fn until_true(mut rx: watch::Receiver<bool>) {
    loop {
        if *rx.borrow_and_update() {
            return;
        }
        if rx.changed().await.is_err() {
            std::future::pending::<()>().await;
        }
    }
}

async fn tcp_direction(
    mut from: tokio::net::tcp::OwnedReadHalf,
    mut to: tokio::net::tcp::OwnedWriteHalf,
    up: bool,
    sh: &Arc<Shared>,
    conn_cut: &watch::Sender<bool>,
) {
    let (tx, mut rx) = mpsc::channel::<(Duration, Vec<u8>)>(64);
    let reader = async {
        let mut buf = vec![0u8; 16 * 1024];
        loop {
            let n = match from.read(&mut buf).await {
                Ok(0) | Err(_) => break,
                Ok(n) => n,
            };
            match sh.dir(up).decide(sh.now(), n) {
                Verdict::Send { at, .. } => {
                    if tx.send((at, buf[..n].to_vec())).await.is_err() {
                        break;
                    }
                }
                Verdict::Drop | Verdict::QueueFull => {
                    bump(&sh.dir(up).stats.dropped, 1);
                    sh.event(
                        sh.now(),
                        format!("{}: drop cuts a tcp connection", dir_name(up)),
                    );
                    conn_cut.send_replace(true);
                    break;
                }
            }
        }
        drop(tx);
    };
    let writer = async {
        while let Some((at, bytes)) = rx.recv().await {
            let mut at = at;
            loop {
                tokio::time::sleep_until((sh.origin + at).into()).await;
                match sh.dir(up).gate(sh.now()) {
                    Gate::Open => break,
                    Gate::Stalled(until) => at = until,
                    // The connection's task closes both sides.
                    Gate::Cut => std::future::pending::<()>().await,
                }
            }
            if to.write_all(&bytes).await.is_err() {
                conn_cut.send_replace(true);
                return;
            }
            let d = &sh.dir(up).stats;
            bump(&d.forwarded, 1);
            bump(&d.bytes, bytes.len() as u64);
        }
        if *conn_cut.borrow() {
            // Cut, not closed: the connection's task drops both sides.
            std::future::pending::<()>().await;
        }
        // The sender closed its side: pass the close on.
        let _ = to.shutdown().await;
    };
    tokio::join!(reader, writer);
}

fn dir_name(up: bool) -> &'static str {
    if up {
        "up"
    } else {
        "down"
    }
}

/// Where one direction of a UDP session sends: its queue (in order), its socket and, for
/// the answers, the client's address.
#[derive(Clone)]
struct Route {
    queue: mpsc::Sender<(Duration, Vec<u8>)>,
    socket: Arc<UdpSocket>,
    dest: Option<SocketAddr>,
    up: bool,
}

/// One UDP client address; its tasks end when it is dropped.
struct Session {
    up: Route,
    /// Milliseconds after the start of its last datagram either way.
    last_ms: Arc<AtomicU64>,
    tasks: Vec<tokio::task::JoinHandle<()>>,
}

impl Drop for Session {
    fn drop(&mut self) {
        for t in &self.tasks {
            t.abort();
        }
    }
}

/// A UDP session with no datagram either way for this long is closed.
const UDP_IDLE: Duration = Duration::from_secs(60);

async fn serve_udp(listen: UdpSocket, to: SocketAddr, sh: Arc<Shared>) {
    let listen = Arc::new(listen);
    let mut sessions: HashMap<SocketAddr, Session> = HashMap::new();
    let mut buf = vec![0u8; 65_536];
    loop {
        let Ok((n, from)) = listen.recv_from(&mut buf).await else {
            // An ICMP error from an earlier send (Linux reports it on the next receive).
            continue;
        };
        let now = sh.now();
        let idle_ms = UDP_IDLE.as_millis() as u64;
        sessions.retain(|_, s| {
            (now.as_millis() as u64).saturating_sub(s.last_ms.load(Ordering::Relaxed)) < idle_ms
        });
        if !sessions.contains_key(&from) {
            if sessions.len() >= MAX_UDP_SESSIONS {
                bump(&sh.up.stats.queue_dropped, 1);
                continue;
            }
            match udp_session(&listen, from, to, &sh).await {
                Ok(s) => {
                    sessions.insert(from, s);
                }
                Err(e) => {
                    sh.event(sh.now(), format!("cannot open a socket toward {to}: {e}"));
                    continue;
                }
            }
        }
        let session = &sessions[&from];
        session
            .last_ms
            .store(now.as_millis() as u64, Ordering::Relaxed);
        udp_offer(&sh, &session.up, &buf[..n]);
    }
}

/// Shapes one datagram and queues it on its route (a reordered one waits on its own, so
/// those behind it overtake it).
fn udp_offer(sh: &Arc<Shared>, route: &Route, bytes: &[u8]) {
    let dir = sh.dir(route.up);
    match dir.decide(sh.now(), bytes.len()) {
        Verdict::Send { at, reordered } => {
            if reordered {
                bump(&dir.stats.reordered, 1);
                let (sh, route, bytes) = (Arc::clone(sh), route.clone(), bytes.to_vec());
                tokio::spawn(async move { send_at(&sh, &route, at, &bytes).await });
            } else if route.queue.try_send((at, bytes.to_vec())).is_err() {
                bump(&dir.stats.queue_dropped, 1);
            }
        }
        Verdict::Drop => bump(&dir.stats.dropped, 1),
        Verdict::QueueFull => bump(&dir.stats.queue_dropped, 1),
    }
}

/// Sends `bytes` on `route` at `at`, unless the link is stalled or cut then.
async fn send_at(sh: &Shared, route: &Route, at: Duration, bytes: &[u8]) {
    tokio::time::sleep_until((sh.origin + at).into()).await;
    let dir = sh.dir(route.up);
    if dir.gate(sh.now()) != Gate::Open {
        bump(&dir.stats.blacked_out, 1);
        return;
    }
    let sent = match route.dest {
        Some(d) => route.socket.send_to(bytes, d).await,
        None => route.socket.send(bytes).await,
    };
    if sent.is_ok() {
        bump(&dir.stats.forwarded, 1);
        bump(&dir.stats.bytes, bytes.len() as u64);
    }
}

async fn udp_session(
    listen: &Arc<UdpSocket>,
    client: SocketAddr,
    to: SocketAddr,
    sh: &Arc<Shared>,
) -> std::io::Result<Session> {
    let any: SocketAddr = if to.is_ipv4() {
        (std::net::Ipv4Addr::UNSPECIFIED, 0).into()
    } else {
        (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
    };
    let upstream = Arc::new(UdpSocket::bind(any).await?);
    upstream.connect(to).await?;
    bump(&sh.peers, 1);
    sh.event(sh.now(), format!("udp peer {client}"));
    let (up_tx, mut up_rx) = mpsc::channel::<(Duration, Vec<u8>)>(4096);
    let (down_tx, mut down_rx) = mpsc::channel::<(Duration, Vec<u8>)>(4096);
    // Up: to the target over the session's socket; down: back to the client over the
    // listen socket.
    let up = Route {
        queue: up_tx,
        socket: Arc::clone(&upstream),
        dest: None,
        up: true,
    };
    let down = Route {
        queue: down_tx,
        socket: Arc::clone(listen),
        dest: Some(client),
        up: false,
    };
    let last_ms = Arc::new(AtomicU64::new(sh.now().as_millis() as u64));
    let mut tasks = Vec::new();
    let (sh1, r1) = (Arc::clone(sh), up.clone());
    tasks.push(tokio::spawn(async move {
        while let Some((at, bytes)) = up_rx.recv().await {
            send_at(&sh1, &r1, at, &bytes).await;
        }
    }));
    let (sh2, r2) = (Arc::clone(sh), down.clone());
    tasks.push(tokio::spawn(async move {
        while let Some((at, bytes)) = down_rx.recv().await {
            send_at(&sh2, &r2, at, &bytes).await;
        }
    }));
    let (sh3, last) = (Arc::clone(sh), Arc::clone(&last_ms));
    tasks.push(tokio::spawn(async move {
        let mut buf = vec![0u8; 65_536];
        loop {
            match upstream.recv(&mut buf).await {
                Ok(n) => {
                    last.store(sh3.now().as_millis() as u64, Ordering::Relaxed);
                    udp_offer(&sh3, &down, &buf[..n]);
                }
                // The target's port is not open (yet): an ICMP error; keep listening.
                Err(_) => tokio::time::sleep(Duration::from_millis(10)).await,
            }
        }
    }));
    Ok(Session { up, last_ms, tasks })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{Read, Write};

    const MS: Duration = Duration::from_millis(1);

    fn shaper(f: Faults, p: Protocol) -> Shaper {
        Shaper::new(f, p, 7)
    }

    fn at(v: Verdict) -> Duration {
        match v {
            Verdict::Send { at, .. } => at,
            other => panic!("expected a send, got {other:?}"),
        }
    }

    #[test]
    fn delay_and_jitter_keep_the_order_and_stay_in_their_bounds() {
        let f = Faults {
            delay: 20 * MS,
            jitter: 10 * MS,
            ..Faults::default()
        };
        let mut s = shaper(f, Protocol::Udp);
        let mut last = Duration::ZERO;
        for i in 0..1000u32 {
            let arrival = i * MS / 4;
            let t = at(s.decide(arrival, 100));
            assert!(t >= arrival + 20 * MS, "left before the delay");
            assert!(t < arrival + 30 * MS + MS, "{t:?} for {arrival:?}");
            assert!(t >= last, "overtook the one ahead");
            last = t;
        }
        // The same seed draws the same times.
        let (mut a, mut b) = (shaper(f, Protocol::Udp), shaper(f, Protocol::Udp));
        assert!((0..100).all(|i| a.decide(i * MS, 10) == b.decide(i * MS, 10)));
    }

    #[test]
    fn the_rate_paces_and_a_full_udp_queue_drops() {
        let f = Faults {
            rate_bytes_s: Some(1000),
            ..Faults::default()
        };
        let mut tcp = shaper(f, Protocol::Tcp);
        // 10 chunks of 100 bytes at once: 0.1 s apart, the last at 1 s.
        let times: Vec<Duration> = (0..10)
            .map(|_| at(tcp.decide(Duration::ZERO, 100)))
            .collect();
        assert_eq!(times[0], 100 * MS);
        assert_eq!(times[9], 1000 * MS);
        // UDP: a datagram that would wait over UDP_QUEUE (0.1 s) behind the others is
        // dropped: the first two leave at 0.1 and 0.2 s, the rest find the queue full.
        let mut udp = shaper(f, Protocol::Udp);
        let verdicts: Vec<Verdict> = (0..20).map(|_| udp.decide(Duration::ZERO, 100)).collect();
        let sent = verdicts
            .iter()
            .filter(|v| matches!(v, Verdict::Send { .. }))
            .count();
        assert_eq!(sent, 2, "{verdicts:?}");
        assert!(verdicts[2..].iter().all(|v| *v == Verdict::QueueFull));
    }

    #[test]
    fn drop_and_reorder_draw_about_their_probability() {
        let f = Faults {
            drop: 0.2,
            reorder: 0.1,
            ..Faults::default()
        };
        let mut s = shaper(f, Protocol::Udp);
        let v: Vec<Verdict> = (0..10_000).map(|i| s.decide(i * MS, 10)).collect();
        let dropped = v.iter().filter(|v| **v == Verdict::Drop).count();
        let reordered = v
            .iter()
            .filter(|v| {
                matches!(
                    v,
                    Verdict::Send {
                        reordered: true,
                        ..
                    }
                )
            })
            .count();
        assert!((1800..2200).contains(&dropped), "dropped {dropped}");
        assert!((600..1000).contains(&reordered), "reordered {reordered}");
    }

    #[test]
    fn stalls_join_and_a_cut_is_for_good() {
        let s = Schedule {
            stalls: vec![(10 * MS, 20 * MS), (15 * MS, 40 * MS), (40 * MS, 50 * MS)],
            cut_at: Some(100 * MS),
        };
        assert_eq!(s.gate(5 * MS), Gate::Open);
        assert_eq!(s.gate(12 * MS), Gate::Stalled(50 * MS));
        assert_eq!(s.gate(60 * MS), Gate::Open);
        assert_eq!(s.gate(100 * MS), Gate::Cut);
        assert_eq!(s.gate(10_000 * MS), Gate::Cut);
    }

    #[test]
    fn bad_values_are_named() {
        let cfg = |protocol, up: Faults| LinkConfig {
            protocol,
            listen: "127.0.0.1:0".parse().unwrap(),
            to: "127.0.0.1:9".parse().unwrap(),
            up,
            down: Faults::default(),
            seed: 1,
        };
        // The message a link of `protocol` whose upstream has `up` is refused with.
        let refusal = |protocol, up| cfg(protocol, up).validate().unwrap_err().to_string();
        let reorder = Faults {
            reorder: 0.1,
            ..Faults::default()
        };
        let e = refusal(Protocol::Tcp, reorder);
        assert!(
            e.contains("up.reorder = 0.1") && e.contains("needs udp"),
            "{e}"
        );
        assert!(cfg(Protocol::Udp, reorder).validate().is_ok());
        let nan_drop = Faults {
            drop: f64::NAN,
            ..Faults::default()
        };
        let e = refusal(Protocol::Udp, nan_drop);
        assert!(
            e.contains("up.drop = NaN") && e.contains("probability"),
            "{e}"
        );
        let no_rate = Faults {
            rate_bytes_s: Some(0),
            ..Faults::default()
        };
        let e = refusal(Protocol::Udp, no_rate);
        assert!(e.contains("up.rate = 0"), "{e}");
    }

    #[test]
    fn addresses_name_their_protocol_and_host_names_are_refused() {
        let a = parse_address("quic/127.0.0.1:7447").unwrap();
        assert_eq!(a, (Some(Protocol::Udp), "127.0.0.1:7447".parse().unwrap()));
        assert_eq!(parse_address("tls/[::1]:1").unwrap().0, Some(Protocol::Tcp));
        assert_eq!(parse_address("127.0.0.1:5").unwrap().0, None);
        for bad in [
            "lab-pc:7447",
            "quic/lab-pc:7447",
            "sctp/127.0.0.1:1",
            "",
            "127.0.0.1",
        ] {
            let e = parse_address(bad).unwrap_err().to_string();
            assert!(
                e.contains(&format!("{bad:?}")) && e.contains("IP:PORT"),
                "{e}"
            );
        }
    }

    /// A link of `protocol` listening on a free loopback port, forwarding to `to`.
    fn loopback_link(
        protocol: Protocol,
        to: std::net::SocketAddr,
        up: Faults,
        down: Faults,
        seed: u64,
    ) -> FaultLink {
        FaultLink::start(LinkConfig {
            protocol,
            listen: "127.0.0.1:0".parse().unwrap(),
            to,
            up,
            down,
            seed,
        })
        .unwrap()
    }

    fn tcp_link(up: Faults, down: Faults) -> (FaultLink, std::net::TcpListener) {
        let server = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let link = loopback_link(Protocol::Tcp, server.local_addr().unwrap(), up, down, 3);
        (link, server)
    }

    fn pair(
        link: &FaultLink,
        server: &std::net::TcpListener,
    ) -> (std::net::TcpStream, std::net::TcpStream) {
        let c = std::net::TcpStream::connect(link.local_addr()).unwrap();
        let (s, _) = server.accept().unwrap();
        for x in [&c, &s] {
            x.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        }
        (c, s)
    }

    #[test]
    fn tcp_carries_every_byte_in_order_under_delay_and_rate() {
        let f = Faults {
            delay: 5 * MS,
            jitter: 5 * MS,
            rate_bytes_s: Some(2_000_000),
            ..Faults::default()
        };
        let (link, server) = tcp_link(f, f);
        let (mut c, mut s) = pair(&link, &server);
        let data: Vec<u8> = (0..200_000u32).map(|i| (i * 7 % 251) as u8).collect();
        let d2 = data.clone();
        let w = std::thread::spawn(move || {
            c.write_all(&d2).unwrap();
            c
        });
        let mut got = vec![0u8; data.len()];
        s.read_exact(&mut got).unwrap();
        assert!(got == data, "bytes changed on the way");
        // And back.
        s.write_all(b"pong").unwrap();
        let mut c = w.join().unwrap();
        let mut back = [0u8; 4];
        c.read_exact(&mut back).unwrap();
        assert_eq!(&back, b"pong");
        // The writer counts a chunk after its write returns: the reader may be faster.
        let start = Instant::now();
        while link.stats().down.bytes < 4 && start.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(MS);
        }
        let st = link.stats();
        assert_eq!(st.up.bytes, 200_000);
        assert_eq!(st.down.bytes, 4);
        assert_eq!(st.peers, 1);
    }

    #[test]
    fn a_tcp_stall_holds_the_bytes_and_a_cut_closes_both_sides() {
        let (link, server) = tcp_link(Faults::default(), Faults::default());
        let (mut c, mut s) = pair(&link, &server);
        link.stall(Duration::from_millis(300));
        c.write_all(b"held").unwrap();
        s.set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        let mut buf = [0u8; 4];
        assert!(s.read_exact(&mut buf).is_err(), "a byte crossed a stall");
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        s.read_exact(&mut buf).unwrap();
        assert_eq!(&buf, b"held", "the bytes did not flow after the stall");

        link.cut();
        // Both sides see the close (end of stream or a reset), nothing else.
        let mut rest = Vec::new();
        let a = c.read_to_end(&mut rest);
        assert!(a.is_err() || rest.is_empty(), "{a:?} {rest:?}");
        let b = s.read_to_end(&mut rest);
        assert!(b.is_err() || rest.is_empty(), "{b:?} {rest:?}");
        // A new connection after the cut is closed at once.
        let mut c2 = std::net::TcpStream::connect(link.local_addr()).unwrap();
        c2.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let r = c2.read(&mut buf);
        assert!(matches!(r, Ok(0) | Err(_)), "{r:?}");
        assert_eq!(link.stats().cut_connections, 1);
    }

    #[test]
    fn tcp_drop_cuts_the_connection() {
        let f = Faults {
            drop: 1.0,
            ..Faults::default()
        };
        let (link, server) = tcp_link(f, Faults::default());
        let (mut c, mut s) = pair(&link, &server);
        c.write_all(b"x").unwrap();
        let mut buf = Vec::new();
        let r = s.read_to_end(&mut buf);
        assert!(
            buf.is_empty(),
            "a dropped chunk was delivered: {buf:?} ({r:?})"
        );
        assert_eq!(link.stats().up.dropped, 1);
        // Counted by the connection's task as it drops the sockets.
        let start = Instant::now();
        while link.stats().cut_connections == 0 && start.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(MS);
        }
        assert_eq!(link.stats().cut_connections, 1);
    }

    fn udp_link(up: Faults) -> (FaultLink, std::net::UdpSocket, std::net::UdpSocket) {
        let server = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let link = loopback_link(
            Protocol::Udp,
            server.local_addr().unwrap(),
            up,
            Faults::default(),
            5,
        );
        let client = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        client.connect(link.local_addr()).unwrap();
        for x in [&client, &server] {
            x.set_read_timeout(Some(Duration::from_millis(500)))
                .unwrap();
        }
        (link, client, server)
    }

    /// Datagrams the server got, in arrival order (until 500 ms of silence).
    fn received(server: &std::net::UdpSocket) -> Vec<u32> {
        let mut got = Vec::new();
        let mut buf = [0u8; 64];
        while let Ok((n, _)) = server.recv_from(&mut buf) {
            if n == 4 {
                got.push(u32::from_le_bytes(buf[..4].try_into().unwrap()));
            }
        }
        got
    }

    #[test]
    fn udp_reorder_overtakes_drop_loses_and_answers_come_back() {
        let (link, client, server) = udp_link(Faults {
            drop: 0.2,
            reorder: 0.2,
            reorder_hold: 20 * MS,
            ..Faults::default()
        });
        for i in 0..300u32 {
            client.send(&i.to_le_bytes()).unwrap();
            std::thread::sleep(Duration::from_micros(500));
        }
        let got = received(&server);
        let st = link.stats();
        assert_eq!(got.len() as u64, 300 - st.up.dropped, "{st:?}");
        assert!(st.up.dropped > 20 && st.up.reordered > 20, "{st:?}");
        assert!(got.windows(2).any(|w| w[0] > w[1]), "nothing overtaken");
        // The answer goes back to the client's address (the probe may be dropped: again).
        let proxy_side = (0..100)
            .find_map(|_| {
                client.send(&7u32.to_le_bytes()).unwrap();
                let mut b = [0u8; 4];
                let (_, from) = server.recv_from(&mut b).ok()?;
                (u32::from_le_bytes(b) == 7).then_some(from)
            })
            .expect("a probe came through");
        server.send_to(b"back", proxy_side).unwrap();
        let mut b = [0u8; 8];
        let n = client.recv(&mut b).unwrap();
        assert_eq!(&b[..n], b"back");
    }

    #[test]
    fn a_udp_stall_blacks_out_and_a_cut_is_for_good() {
        let (link, client, server) = udp_link(Faults::default());
        client.send(&1u32.to_le_bytes()).unwrap();
        assert_eq!(received(&server), vec![1]);
        link.stall(Duration::from_millis(300));
        client.send(&2u32.to_le_bytes()).unwrap();
        std::thread::sleep(Duration::from_millis(400));
        client.send(&3u32.to_le_bytes()).unwrap();
        assert_eq!(
            received(&server),
            vec![3],
            "the stall let 2 through or held 3"
        );
        link.cut();
        client.send(&4u32.to_le_bytes()).unwrap();
        assert!(received(&server).is_empty());
        let st = link.stats();
        assert_eq!(st.up.blacked_out, 2, "{st:?}");
        assert!(link.take_events().iter().any(|e| e.contains("cut")));
    }

    #[test]
    fn a_scheduled_cut_comes_at_its_time() {
        let (link, client, server) = udp_link(Faults {
            cut_at: Some(Duration::from_millis(300)),
            ..Faults::default()
        });
        client.send(&1u32.to_le_bytes()).unwrap();
        assert_eq!(received(&server), vec![1]);
        // received() waited 500 ms of silence: past the cut.
        client.send(&2u32.to_le_bytes()).unwrap();
        assert!(received(&server).is_empty());
        assert!(link.elapsed() >= Duration::from_millis(300));
    }
}
