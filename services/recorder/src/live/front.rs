//! The live view's front door: the listener Foxglove clients connect to, answering both names
//! of the Foxglove WebSocket protocol v1.
//!
//! The Foxglove SDK's server accepts only `foxglove.sdk.v1` and `foxglove.sdk.v1.1`; the
//! ws-protocol clients (`@foxglove/ws-protocol`, Lichtblick and the older Foxglove apps) offer
//! `foxglove.websocket.v1`, and the SDK refuses them with a 400. The two v1 names are one
//! protocol under two names: the SDK's `protocol::v1` messages (serverInfo, advertise,
//! subscribe, unsubscribe, status, the binary message data 0x01 and time 0x02) are those of the
//! ws-protocol v1 specification field for field and byte for byte; the SDK only adds optional
//! fields a v1 client ignores (a channel's `metadata`). The subprotocol name is not part of
//! the frames, and `Sec-WebSocket-Accept` depends on the client's key only.
//!
//! So this listener reads the client's HTTP upgrade request; when it offers
//! `foxglove.websocket.v1` and none of the SDK's names, it offers the SDK `foxglove.sdk.v1`
//! instead, and names the chosen protocol `foxglove.websocket.v1` again in the SDK's 101
//! answer. Everything else (any other offer, every byte after the handshake) passes through
//! unchanged to the SDK's server on loopback, which does all of the protocol.
//!
//! Chosen over the alternatives because it is the least fragile: the foxglove crate has no
//! hook for the subprotocol names; no foxglove crate version serves both names (0.8 already
//! speaks only `foxglove.sdk.v1`, the versions before it only the old name, with another API);
//! and a relay that ends the WebSocket on both sides (tungstenite) would have to re-frame,
//! answer pings and carry close codes itself. Here only the two header lines are touched,
//! parsed with `httparse` (the parser tungstenite uses).
//!
//! A thread per direction of each connection: a live view has a handful of viewers, and the
//! SDK's tokio runtime is private to it.
//!
//! The front is also where a hostile client meets the view, so it bounds what one can cost:
//! the upgrade must be complete within [`HANDSHAKE_TIMEOUT`] (socket read timeouts up to one
//! deadline: a slowloris client trickling its head is dropped, said once with its address);
//! at most [`MAX_CLIENTS`] connections at once (beyond, a `503` naming the cap); and after
//! the upgrade the relay reads the WebSocket frames (RFC 6455), passing each on unchanged but
//! for the client's subscribe and unsubscribe messages, which may name at most
//! [`MAX_ENTRIES`] entries and only channels the SDK advertised to that client: a bad one is
//! logged in one line, not one per entry as the SDK would, and a client's messages are
//! bounded by [`MAX_CLIENT_MESSAGE`] bytes and [`MAX_BAD_MESSAGES`].

use std::collections::HashSet;
use std::io::{self, BufReader, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde_json::Value;

/// The name ws-protocol clients offer.
pub const WEBSOCKET_V1: &str = "foxglove.websocket.v1";
/// The SDK's name of the same protocol.
pub const SDK_V1: &str = "foxglove.sdk.v1";
/// Every name the SDK itself negotiates.
const SDK_NAMES: [&str; 2] = [SDK_V1, "foxglove.sdk.v1.1"];
/// The header naming the subprotocol, in the request (offers) and the answer (the choice).
const PROTOCOL_HEADER: &str = "sec-websocket-protocol";
/// An HTTP head longer than this is refused (a browser's upgrade request is under 2 KiB).
const MAX_HEAD: usize = 16 * 1024;
/// Headers in a head at most.
const MAX_HEADERS: usize = 64;
/// How long a client may take for its whole upgrade, its head and the SDK's answer: a
/// browser sends its head in one packet at once, so a few seconds leave room for a slow link;
/// a client that trickles its head (slowloris) is dropped when they are over, however often
/// it sends a byte.
pub const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(5);
/// Clients connected at once at most, counted from the accept to the end of the relay: each
/// holds two threads and its buffers (about 200 KB), and a live view has a handful of
/// viewers, so 16 leaves room for a whole team and keeps a flood of connections from
/// exhausting threads and memory. Beyond it a client is answered `503` naming the cap.
pub const MAX_CLIENTS: usize = 16;
/// Entries of one subscribe or unsubscribe at most: the view has 13 channels (its 10 bus
/// topics, `/tf`, `/trajectory`, `/pool`) and a client subscribes each at most once; larger
/// messages are ignored and said so in one line.
pub const MAX_ENTRIES: usize = 64;
/// Bytes of one client message at most: a subscribe of every channel is under 1 KiB and the
/// view takes no other message of size (no client publishing); a client that sends more is
/// disconnected.
pub const MAX_CLIENT_MESSAGE: usize = 64 * 1024;
/// A frame of the SDK's larger than this ends the connection (never trust a length; the
/// largest the view sends, the trajectory, is far below).
const MAX_SERVER_FRAME: u64 = 256 * 1024 * 1024;
/// Bad messages (each logged in one line) one client may send; the next one disconnects it,
/// so a client cannot fill the log.
pub const MAX_BAD_MESSAGES: usize = 8;

/// The listening front; stops listening when dropped (connections end with the SDK's server).
#[derive(Debug)]
pub struct Front {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

/// Clients connected now, and the connections refused since the view was last not full.
#[derive(Debug, Default)]
struct Count {
    active: AtomicUsize,
    refused: AtomicUsize,
}

/// One client's place under [`MAX_CLIENTS`], given back when its relay ends.
struct Slot(Arc<Count>);

impl Drop for Slot {
    fn drop(&mut self) {
        self.0.active.fetch_sub(1, Ordering::SeqCst);
        let refused = self.0.refused.swap(0, Ordering::SeqCst);
        if refused > 1 {
            tracing::warn!(
                "live view: refused {} more connections while {MAX_CLIENTS} clients were \
                 connected (the cap)",
                refused - 1
            );
        }
    }
}

impl Front {
    /// Listens on `host:port` and relays every connection to the SDK's server at `backend`.
    pub fn start(host: &str, port: u16, backend: SocketAddr) -> io::Result<Self> {
        let listener = TcpListener::bind((host, port))?;
        let addr = listener.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let stopping = stop.clone();
        let count = Arc::new(Count::default());
        let thread = std::thread::Builder::new()
            .name("live-front".into())
            .spawn(move || {
                for conn in listener.incoming() {
                    if stopping.load(Ordering::SeqCst) {
                        break;
                    }
                    let Ok(client) = conn else { continue };
                    let Ok(peer) = client.peer_addr() else {
                        continue;
                    };
                    // Only this thread adds, so the cap holds.
                    if count.active.load(Ordering::SeqCst) >= MAX_CLIENTS {
                        refuse(client, peer, &count);
                        continue;
                    }
                    count.active.fetch_add(1, Ordering::SeqCst);
                    let slot = Slot(count.clone());
                    // A connection that fails ends alone; the client sees it closed.
                    let _ =
                        std::thread::Builder::new()
                            .name("live-relay".into())
                            .spawn(move || {
                                let _slot = slot;
                                serve(client, peer, backend);
                            });
                }
            })?;
        Ok(Self {
            addr,
            stop,
            thread: Some(thread),
        })
    }

    /// The port clients connect to.
    pub fn port(&self) -> u16 {
        self.addr.port()
    }
}

impl Drop for Front {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wake the accept loop with a connection of our own; on an unspecified address
        // (0.0.0.0, ::) through loopback.
        let mut wake = self.addr;
        if wake.ip().is_unspecified() {
            wake.set_ip(match wake {
                SocketAddr::V4(_) => std::net::Ipv4Addr::LOCALHOST.into(),
                SocketAddr::V6(_) => std::net::Ipv6Addr::LOCALHOST.into(),
            });
        }
        if TcpStream::connect_timeout(&wake, Duration::from_secs(2)).is_ok() {
            if let Some(t) = self.thread.take() {
                let _ = t.join();
            }
        }
    }
}

/// The answer to a client beyond [`MAX_CLIENTS`].
fn refusal() -> Vec<u8> {
    let body = format!(
        "live view full: {MAX_CLIENTS} clients are connected, the most it serves at once\n"
    );
    format!(
        "HTTP/1.1 503 Service Unavailable\r\nConnection: close\r\n\
         Content-Type: text/plain\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .into_bytes()
}

/// Answers a client beyond the cap without a thread: what it sent already is read (so the
/// answer is not lost to a reset), the refusal written, the connection closed. The first
/// refusal of a full spell is logged; the others are counted and summed up when a place
/// frees.
fn refuse(mut client: TcpStream, peer: SocketAddr, count: &Count) {
    if count.refused.fetch_add(1, Ordering::SeqCst) == 0 {
        tracing::warn!(
            "live view: refused {peer}: {MAX_CLIENTS} clients are connected, the cap \
             (each holds two threads and its buffers)"
        );
    }
    if client.set_nonblocking(true).is_ok() {
        let mut sink = [0u8; 4096];
        let _ = client.read(&mut sink);
    }
    let _ = client.write_all(&refusal());
    let _ = client.shutdown(Shutdown::Write);
}

/// One client from the accept to the end: the upgrade within [`HANDSHAKE_TIMEOUT`], then the
/// relay. How the upgrade failed is said once, with the client's address.
fn serve(mut client: TcpStream, peer: SocketAddr, backend: SocketAddr) {
    match handshake(&mut client, backend) {
        Ok(Some(up)) => return relay(client, up, peer),
        Ok(None) => {}
        Err(e)
            if matches!(
                e.kind(),
                io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
            ) =>
        {
            tracing::warn!(
                "live view: {peer} did not complete its WebSocket upgrade within {} s; dropped",
                HANDSHAKE_TIMEOUT.as_secs()
            );
        }
        Err(e) if e.kind() == io::ErrorKind::InvalidData => {
            tracing::warn!("live view: {peer}: {e}; refused");
        }
        Err(e) => tracing::debug!("live view: {peer}: {e}"),
    }
    let _ = client.shutdown(Shutdown::Both);
}

/// Reads an HTTP head (through the blank line) from `s` by `deadline`; returns it and the
/// bytes read after it. Each read waits at most until the deadline (a socket read timeout),
/// so a peer that sends a byte now and then cannot stretch it.
// The deadline is wall time on a socket (a guard against a client that holds a connection
// open), not the run's time, which this front never sees: the crate's rule that time is
// passed in (clippy.toml) is about the run's time, so it is lifted for this function only.
#[allow(clippy::disallowed_methods)]
fn read_head(s: &mut TcpStream, deadline: Instant) -> io::Result<(Vec<u8>, Vec<u8>)> {
    let mut buf = Vec::with_capacity(2048);
    let mut chunk = [0u8; 2048];
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(io::ErrorKind::TimedOut.into());
        }
        s.set_read_timeout(Some(left))?;
        let n = s.read(&mut chunk)?;
        if n == 0 {
            return Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "connection closed inside the HTTP head",
            ));
        }
        let from = buf.len().saturating_sub(3);
        buf.extend_from_slice(&chunk[..n]);
        if let Some(i) = buf[from..].windows(4).position(|w| w == b"\r\n\r\n") {
            let end = from + i + 4;
            let rest = buf.split_off(end);
            return Ok((buf, rest));
        }
        if buf.len() > MAX_HEAD {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!("HTTP head longer than {MAX_HEAD} bytes"),
            ));
        }
    }
}

fn invalid(what: impl std::fmt::Display) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, what.to_string())
}

/// The subprotocols a request offers, in order.
pub fn offered(headers: &[httparse::Header<'_>]) -> Vec<String> {
    headers
        .iter()
        .filter(|h| h.name.eq_ignore_ascii_case(PROTOCOL_HEADER))
        .flat_map(|h| {
            let v = String::from_utf8_lossy(h.value);
            v.split(',')
                .map(|t| t.trim().to_string())
                .filter(|t| !t.is_empty())
                .collect::<Vec<_>>()
        })
        .collect()
}

/// True when the SDK must be offered its own name for this offer: `foxglove.websocket.v1` is
/// offered and none of the SDK's names is.
pub fn needs_rename(offered: &[String]) -> bool {
    offered.iter().any(|t| t == WEBSOCKET_V1)
        && !offered.iter().any(|t| SDK_NAMES.contains(&t.as_str()))
}

/// Writes a head: the first line, then the headers, `protocol` in place of every
/// `Sec-WebSocket-Protocol` header when given.
fn write_head(first: &str, headers: &[httparse::Header<'_>], protocol: Option<&str>) -> Vec<u8> {
    let mut out = Vec::with_capacity(1024);
    out.extend_from_slice(first.as_bytes());
    out.extend_from_slice(b"\r\n");
    let mut put = |name: &[u8], value: &[u8]| {
        out.extend_from_slice(name);
        out.extend_from_slice(b": ");
        out.extend_from_slice(value);
        out.extend_from_slice(b"\r\n");
    };
    let mut replaced = false;
    for h in headers {
        match protocol {
            Some(p) if h.name.eq_ignore_ascii_case(PROTOCOL_HEADER) => {
                if !replaced {
                    replaced = true;
                    put(b"Sec-WebSocket-Protocol", p.as_bytes());
                }
            }
            _ => put(h.name.as_bytes(), h.value),
        }
    }
    out.extend_from_slice(b"\r\n");
    out
}

/// Ok when `parsed` read a whole HTTP head (`what`: request or answer).
fn whole(parsed: httparse::Result<usize>, what: &str) -> io::Result<()> {
    match parsed {
        Ok(httparse::Status::Complete(_)) => Ok(()),
        Ok(httparse::Status::Partial) => Err(invalid(format!("incomplete HTTP {what} head"))),
        Err(e) => Err(invalid(format!("bad HTTP {what} head: {e}"))),
    }
}

/// The client's upgrade request as it goes to the SDK, and whether the answer must be renamed.
pub fn request_for_sdk(head: &[u8]) -> io::Result<(Vec<u8>, bool)> {
    let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
    let mut req = httparse::Request::new(&mut headers);
    whole(req.parse(head), "request")?;
    let rename = needs_rename(&offered(req.headers));
    if !rename {
        return Ok((head.to_vec(), false));
    }
    let first = format!(
        "{} {} HTTP/1.{}",
        req.method.unwrap_or("GET"),
        req.path.unwrap_or("/"),
        req.version.unwrap_or(1)
    );
    Ok((write_head(&first, req.headers, Some(SDK_V1)), true))
}

/// The SDK's answer as it goes to a client that offered `foxglove.websocket.v1`: the chosen
/// `foxglove.sdk.v1` named `foxglove.websocket.v1`; any other answer (a refusal) unchanged.
pub fn answer_for_client(head: &[u8]) -> io::Result<Vec<u8>> {
    let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
    let mut res = httparse::Response::new(&mut headers);
    whole(res.parse(head), "answer")?;
    let chose_v1 = res.headers.iter().any(|h| {
        h.name.eq_ignore_ascii_case(PROTOCOL_HEADER) && h.value.trim_ascii() == SDK_V1.as_bytes()
    });
    if res.code != Some(101) || !chose_v1 {
        return Ok(head.to_vec());
    }
    let first = format!(
        "HTTP/1.{} 101 {}",
        res.version.unwrap_or(1),
        res.reason.unwrap_or("Switching Protocols")
    );
    Ok(write_head(&first, res.headers, Some(WEBSOCKET_V1)))
}

/// The status code of an HTTP answer head.
fn status(head: &[u8]) -> Option<u16> {
    let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
    let mut res = httparse::Response::new(&mut headers);
    res.parse(head).ok()?;
    res.code
}

/// A finished upgrade: the SDK's socket and the bytes each side sent after its head (frames
/// already, which go through the relay's checks like every other).
struct Upgraded {
    sdk: TcpStream,
    from_client: Vec<u8>,
    from_sdk: Vec<u8>,
}

/// The upgrade: the client's head within [`HANDSHAKE_TIMEOUT`] (renamed for the SDK when
/// needed), the SDK's answer (renamed back). `None` when the SDK refused; its answer went to
/// the client.
// The handshake's deadline: wall time on the sockets, as in `read_head`.
#[allow(clippy::disallowed_methods)]
fn handshake(client: &mut TcpStream, backend: SocketAddr) -> io::Result<Option<Upgraded>> {
    let deadline = Instant::now() + HANDSHAKE_TIMEOUT;
    client.set_nodelay(true)?;
    let (head, from_client) = read_head(client, deadline)?;
    let (request, rename) = match request_for_sdk(&head) {
        Ok(r) => r,
        Err(e) => {
            let _ = client.write_all(
                b"HTTP/1.1 400 Bad Request\r\nConnection: close\r\nContent-Length: 0\r\n\r\n",
            );
            return Err(e);
        }
    };
    let sdk_err = |e: io::Error| io::Error::other(format!("the SDK's server: {e}"));
    let mut sdk = TcpStream::connect_timeout(&backend, HANDSHAKE_TIMEOUT).map_err(sdk_err)?;
    sdk.set_nodelay(true)?;
    sdk.write_all(&request)?;
    let (answer, from_sdk) =
        read_head(&mut sdk, Instant::now() + HANDSHAKE_TIMEOUT).map_err(sdk_err)?;
    let upgraded = status(&answer) == Some(101);
    let answer = if rename {
        answer_for_client(&answer)?
    } else {
        answer
    };
    client.write_all(&answer)?;
    if !upgraded {
        // A refusal: its body, then the end.
        client.write_all(&from_sdk)?;
        sdk.set_read_timeout(Some(HANDSHAKE_TIMEOUT))?;
        let _ = io::copy(&mut Read::take(&sdk, MAX_HEAD as u64), client);
        return Ok(None);
    }
    client.set_read_timeout(None)?;
    sdk.set_read_timeout(None)?;
    Ok(Some(Upgraded {
        sdk,
        from_client,
        from_sdk,
    }))
}

/// Frames both ways until either side closes: the client's through [`client_frames`], the
/// SDK's through [`server_frames`], which learns the channels the client may subscribe.
fn relay(client: TcpStream, up: Upgraded, peer: SocketAddr) {
    let channels = Arc::new(Mutex::new(HashSet::new()));
    let (Ok(client_r), Ok(mut sdk_w)) = (client.try_clone(), up.sdk.try_clone()) else {
        return;
    };
    let known = channels.clone();
    let early = up.from_client;
    let upstream = std::thread::Builder::new()
        .name("live-relay-up".into())
        .spawn(move || {
            let from = io::Cursor::new(early).chain(&client_r);
            let _ = client_frames(from, &mut sdk_w, peer, &known);
            let _ = sdk_w.shutdown(Shutdown::Both);
            let _ = client_r.shutdown(Shutdown::Both);
        });
    let Ok(upstream) = upstream else {
        return;
    };
    let mut client_w = client;
    let from = io::Cursor::new(up.from_sdk).chain(&up.sdk);
    let _ = server_frames(from, &mut client_w, &channels);
    let _ = client_w.shutdown(Shutdown::Both);
    let _ = up.sdk.shutdown(Shutdown::Both);
    let _ = upstream.join();
}

/// The opcode of a frame that continues a message.
const OP_CONTINUATION: u8 = 0x0;
/// The opcode of a text message's first frame.
const OP_TEXT: u8 = 0x1;

/// A WebSocket frame's head (RFC 6455, section 5.2).
#[derive(Debug)]
struct FrameHead {
    fin: bool,
    opcode: u8,
    mask: Option<[u8; 4]>,
    len: u64,
    /// The head's bytes as they came.
    raw: Vec<u8>,
}

/// The next frame's head; `None` when the stream ends between two frames.
fn read_frame_head(r: &mut impl Read) -> io::Result<Option<FrameHead>> {
    let mut b = [0u8; 2];
    loop {
        match r.read(&mut b[..1]) {
            Ok(0) => return Ok(None),
            Ok(_) => break,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    r.read_exact(&mut b[1..])?;
    let mut raw = b.to_vec();
    let len = match b[1] & 0x7f {
        126 => {
            let mut x = [0u8; 2];
            r.read_exact(&mut x)?;
            raw.extend_from_slice(&x);
            u64::from(u16::from_be_bytes(x))
        }
        127 => {
            let mut x = [0u8; 8];
            r.read_exact(&mut x)?;
            raw.extend_from_slice(&x);
            u64::from_be_bytes(x)
        }
        n => u64::from(n),
    };
    let mask = if b[1] & 0x80 != 0 {
        let mut m = [0u8; 4];
        r.read_exact(&mut m)?;
        raw.extend_from_slice(&m);
        Some(m)
    } else {
        None
    };
    Ok(Some(FrameHead {
        fin: b[0] & 0x80 != 0,
        opcode: b[0] & 0x0f,
        mask,
        len,
        raw,
    }))
}

/// Applies (or removes: the same) a frame's mask.
fn unmask(payload: &mut [u8], mask: Option<[u8; 4]>) {
    if let Some(m) = mask {
        for (b, k) in payload.iter_mut().zip(m.iter().cycle()) {
            *b ^= k;
        }
    }
}

/// One final text frame of `payload`, masked with `mask` as a client's must be.
fn text_frame(payload: &[u8], mask: [u8; 4]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 14);
    out.push(0x80 | OP_TEXT);
    let n = payload.len();
    if n < 126 {
        out.push(0x80 | n as u8);
    } else if let Ok(mid) = u16::try_from(n) {
        out.push(0x80 | 126);
        out.extend_from_slice(&mid.to_be_bytes());
    } else {
        out.push(0x80 | 127);
        out.extend_from_slice(&(n as u64).to_be_bytes());
    }
    out.extend_from_slice(&mask);
    let start = out.len();
    out.extend_from_slice(payload);
    unmask(&mut out[start..], Some(mask));
    out
}

/// Writes a frame as it came, in one write.
fn write_frame(w: &mut impl Write, head: &[u8], payload: &[u8]) -> io::Result<()> {
    let mut out = Vec::with_capacity(head.len() + payload.len());
    out.extend_from_slice(head);
    out.extend_from_slice(payload);
    w.write_all(&out)
}

/// A client's text message being put together from its frames.
struct Pending {
    /// Its frames as they came.
    raw: Vec<u8>,
    /// Its text, unmasked.
    text: Vec<u8>,
    /// The mask of its first frame, for a message written anew.
    mask: [u8; 4],
}

/// The client's frames to the SDK: control frames and binary messages as they come, each
/// text message whole after [`check_client_text`]. A message over [`MAX_CLIENT_MESSAGE`] bytes
/// or bad messages beyond [`MAX_BAD_MESSAGES`] end the connection; each bad message is logged
/// in one line.
fn client_frames(
    from: impl Read,
    sdk: &mut impl Write,
    peer: SocketAddr,
    channels: &Mutex<HashSet<u64>>,
) -> io::Result<()> {
    let mut from = BufReader::with_capacity(16 * 1024, from);
    let mut pending: Option<Pending> = None;
    let mut bad = 0usize;
    while let Some(head) = read_frame_head(&mut from)? {
        let so_far = pending.as_ref().map_or(0, |p| p.text.len() as u64);
        let size = head.len.saturating_add(so_far);
        if size > MAX_CLIENT_MESSAGE as u64 {
            tracing::warn!(
                "live view: client {peer} sent a message of at least {size} bytes, more than \
                 the {MAX_CLIENT_MESSAGE} a client's message may have; disconnected"
            );
            return Ok(());
        }
        let mut payload = vec![0u8; usize::try_from(head.len).unwrap_or(MAX_CLIENT_MESSAGE)];
        from.read_exact(&mut payload)?;
        let continues_text = head.opcode == OP_CONTINUATION && pending.is_some();
        if head.opcode != OP_TEXT && !continues_text {
            // Control frames (also between a message's frames) and binary messages.
            write_frame(sdk, &head.raw, &payload)?;
            continue;
        }
        if head.opcode == OP_TEXT {
            // A text message inside another is the client's error: the SDK says so.
            if let Some(p) = pending.take() {
                sdk.write_all(&p.raw)?;
            }
        }
        let p = pending.get_or_insert_with(|| Pending {
            raw: Vec::new(),
            text: Vec::new(),
            mask: head.mask.unwrap_or_default(),
        });
        p.raw.extend_from_slice(&head.raw);
        p.raw.extend_from_slice(&payload);
        unmask(&mut payload, head.mask);
        p.text.extend_from_slice(&payload);
        if !head.fin {
            continue;
        }
        let Some(p) = pending.take() else { continue };
        let (verdict, note) = {
            let known = channels.lock().unwrap_or_else(|e| e.into_inner());
            check_client_text(&p.text, &known)
        };
        match verdict {
            Verdict::Pass => sdk.write_all(&p.raw)?,
            Verdict::Rewrite(text) => sdk.write_all(&text_frame(&text, p.mask))?,
            Verdict::Ignore => {}
        }
        if let Some(note) = note {
            bad += 1;
            if bad > MAX_BAD_MESSAGES {
                tracing::warn!(
                    "live view: client {peer}: {bad} bad messages, more than the \
                     {MAX_BAD_MESSAGES} a client may send; disconnected"
                );
                return Ok(());
            }
            tracing::warn!("live view: client {peer}: {note}");
        }
    }
    Ok(())
}

/// The SDK's frames to the client, each as it came; the channels its advertise and
/// unadvertise messages name are learnt before the client reads them.
fn server_frames(
    from: impl Read,
    client: &mut impl Write,
    channels: &Mutex<HashSet<u64>>,
) -> io::Result<()> {
    let mut from = BufReader::with_capacity(64 * 1024, from);
    let mut frame = Vec::new();
    let mut text: Option<Vec<u8>> = None;
    while let Some(head) = read_frame_head(&mut from)? {
        let len = usize::try_from(head.len)
            .ok()
            .filter(|_| head.len <= MAX_SERVER_FRAME)
            .ok_or_else(|| invalid(format!("a frame of {} bytes from the SDK", head.len)))?;
        frame.clear();
        frame.extend_from_slice(&head.raw);
        let at = frame.len();
        frame.resize(at + len, 0);
        from.read_exact(&mut frame[at..])?;
        // The server's frames are not masked.
        let payload = &frame[at..];
        match head.opcode {
            OP_TEXT => text = Some(payload.to_vec()),
            OP_CONTINUATION => {
                if let Some(t) = &mut text {
                    t.extend_from_slice(payload);
                    if t.len() as u64 > MAX_SERVER_FRAME {
                        text = None;
                    }
                }
            }
            _ => {}
        }
        if head.fin && head.opcode & 0x8 == 0 {
            if let Some(t) = text.take() {
                learn_channels(&t, &mut channels.lock().unwrap_or_else(|e| e.into_inner()));
            }
        }
        client.write_all(&frame)?;
    }
    Ok(())
}

/// Adds the channels an advertise message names to `known`, and removes those an unadvertise
/// names; other messages leave it.
pub fn learn_channels(text: &[u8], known: &mut HashSet<u64>) {
    let Ok(v) = serde_json::from_slice::<Value>(text) else {
        return;
    };
    let ids = |list: Option<&Value>, key: Option<&str>| -> Vec<u64> {
        list.and_then(Value::as_array)
            .into_iter()
            .flatten()
            .filter_map(|c| key.map_or(Some(c), |k| c.get(k)))
            .filter_map(Value::as_u64)
            .collect()
    };
    match v.get("op").and_then(Value::as_str) {
        Some("advertise") => known.extend(ids(v.get("channels"), Some("id"))),
        Some("unadvertise") => {
            for id in ids(v.get("channelIds"), None) {
                known.remove(&id);
            }
        }
        _ => {}
    }
}

/// What becomes of a client's text message.
#[derive(Debug, PartialEq)]
pub enum Verdict {
    /// It goes to the SDK as it came.
    Pass,
    /// This message goes in its place.
    Rewrite(Vec<u8>),
    /// Nothing goes.
    Ignore,
}

/// Checks a client's text message before the SDK reads it: a subscribe or unsubscribe of
/// more than [`MAX_ENTRIES`] entries is ignored; a subscribe's entries for channels the view
/// did not advertise to this client (`known`) are taken out (the SDK would log each one). The
/// note, when there is one, says what was wrong in one line. Every other message passes: the
/// SDK answers it.
pub fn check_client_text(text: &[u8], known: &HashSet<u64>) -> (Verdict, Option<String>) {
    let Ok(Value::Object(mut msg)) = serde_json::from_slice::<Value>(text) else {
        return (Verdict::Pass, None);
    };
    let entries_over = |op: &str, n: usize| {
        format!(
            "{op} of {n} entries, more than the {MAX_ENTRIES} one message may hold (the view \
             advertised {} channels to it); ignored",
            known.len()
        )
    };
    match msg.get("op").and_then(Value::as_str) {
        Some("subscribe") => {
            let Some(Value::Array(subs)) = msg.get_mut("subscriptions") else {
                return (Verdict::Pass, None);
            };
            if subs.len() > MAX_ENTRIES {
                return (
                    Verdict::Ignore,
                    Some(entries_over("a subscribe", subs.len())),
                );
            }
            let channel = |s: &Value| s.get("channelId").and_then(Value::as_u64);
            if subs.iter().any(|s| channel(s).is_none()) {
                // Malformed: the SDK refuses the message as a whole, in one line.
                return (Verdict::Pass, None);
            }
            let unknown: Vec<u64> = subs
                .iter()
                .filter_map(channel)
                .filter(|c| !known.contains(c))
                .collect();
            if unknown.is_empty() {
                return (Verdict::Pass, None);
            }
            subs.retain(|s| channel(s).is_some_and(|c| known.contains(&c)));
            let shown: Vec<String> = unknown.iter().take(5).map(u64::to_string).collect();
            let more = match unknown.len().saturating_sub(shown.len()) {
                0 => String::new(),
                n => format!(" and {n} more"),
            };
            let note = format!(
                "a subscribe of {} entries, {} of them naming channels the view did not \
                 advertise to it ({}{more}); those ignored",
                unknown.len() + subs.len(),
                unknown.len(),
                shown.join(", ")
            );
            if subs.is_empty() {
                (Verdict::Ignore, Some(note))
            } else {
                match serde_json::to_vec(&msg) {
                    Ok(text) => (Verdict::Rewrite(text), Some(note)),
                    Err(_) => (Verdict::Ignore, Some(note)),
                }
            }
        }
        Some("unsubscribe") => {
            let n = msg
                .get("subscriptionIds")
                .and_then(Value::as_array)
                .map_or(0, Vec::len);
            if n > MAX_ENTRIES {
                (Verdict::Ignore, Some(entries_over("an unsubscribe", n)))
            } else {
                (Verdict::Pass, None)
            }
        }
        _ => (Verdict::Pass, None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KEY: &str = "dGhlIHNhbXBsZSBub25jZQ==";

    fn request(protocols: &[&str]) -> Vec<u8> {
        let mut r = format!(
            "GET /path HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nUpgrade: websocket\r\n\
             Connection: Upgrade\r\nSec-WebSocket-Key: {KEY}\r\nSec-WebSocket-Version: 13\r\n"
        );
        for p in protocols {
            r.push_str(&format!("Sec-WebSocket-Protocol: {p}\r\n"));
        }
        r.push_str("\r\n");
        r.into_bytes()
    }

    #[test]
    fn the_old_name_alone_is_offered_to_the_sdk_under_its_name() {
        let (out, rename) = request_for_sdk(&request(&[WEBSOCKET_V1])).unwrap();
        assert!(rename);
        let text = String::from_utf8(out).unwrap();
        assert!(text.starts_with("GET /path HTTP/1.1\r\n"), "{text}");
        assert!(
            text.contains("Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n"),
            "{text}"
        );
        assert!(!text.contains(WEBSOCKET_V1), "{text}");
        assert!(
            text.contains(&format!("Sec-WebSocket-Key: {KEY}\r\n")),
            "{text}"
        );
        assert!(text.ends_with("\r\n\r\n"));
        // Offers spread over several headers, with spaces and other names, count too.
        let (_, rename) =
            request_for_sdk(&request(&["x.other", &format!(" {WEBSOCKET_V1} , y")])).unwrap();
        assert!(rename);
    }

    #[test]
    fn an_offer_the_sdk_understands_passes_unchanged() {
        for offer in [
            vec![SDK_V1],
            vec!["foxglove.sdk.v1.1"],
            vec![WEBSOCKET_V1, SDK_V1],
            vec!["nonsense"],
            vec![],
        ] {
            let head = request(&offer);
            let (out, rename) = request_for_sdk(&head).unwrap();
            assert!(!rename, "{offer:?}");
            assert_eq!(out, head, "{offer:?}");
        }
    }

    #[test]
    fn the_answer_names_the_old_protocol_and_keeps_the_accept_key() {
        let head = b"HTTP/1.1 101 Switching Protocols\r\nconnection: Upgrade\r\nupgrade: websocket\r\n\
                     sec-websocket-accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\nsec-websocket-protocol: foxglove.sdk.v1\r\n\r\n";
        let text = String::from_utf8(answer_for_client(head).unwrap()).unwrap();
        assert!(
            text.starts_with("HTTP/1.1 101 Switching Protocols\r\n"),
            "{text}"
        );
        assert!(
            text.contains("Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n"),
            "{text}"
        );
        assert!(text.contains("sec-websocket-accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\n"));
        assert!(!text.contains("foxglove.sdk"), "{text}");
        // A refusal passes as it is.
        let refused = b"HTTP/1.1 400 Bad Request\r\ncontent-length: 0\r\n\r\n";
        assert_eq!(answer_for_client(refused).unwrap(), refused.to_vec());
    }

    #[test]
    fn a_broken_head_is_an_error_not_a_panic() {
        for bad in [
            &b"\x00\x01garbage\r\n\r\n"[..],
            b"GET / HTTP/1.1\r\nNo colon\r\n\r\n",
        ] {
            assert!(request_for_sdk(bad).is_err());
            assert!(answer_for_client(bad).is_err());
        }
        let many: String = (0..100).map(|i| format!("X-{i}: v\r\n")).collect();
        let head = format!("GET / HTTP/1.1\r\n{many}\r\n");
        assert!(request_for_sdk(head.as_bytes()).is_err());
    }

    fn subscribe(entries: &[(u64, u64)]) -> Vec<u8> {
        let subs: Vec<Value> = entries
            .iter()
            .map(|(id, c)| serde_json::json!({"id": id, "channelId": c}))
            .collect();
        serde_json::to_vec(&serde_json::json!({"op": "subscribe", "subscriptions": subs})).unwrap()
    }

    #[test]
    fn a_subscribe_of_too_many_entries_is_ignored_in_one_note() {
        let known: HashSet<u64> = (1..=13).collect();
        let many: Vec<(u64, u64)> = (0..100_000).map(|i| (i, 1 + i % 13)).collect();
        let (v, note) = check_client_text(&subscribe(&many), &known);
        assert_eq!(v, Verdict::Ignore);
        let note = note.unwrap();
        assert!(
            note.contains("100000 entries") && note.contains(&MAX_ENTRIES.to_string()),
            "{note}"
        );
        let ids: Vec<u64> = (0..=MAX_ENTRIES as u64).collect();
        let unsub = serde_json::json!({"op": "unsubscribe", "subscriptionIds": ids});
        let (v, note) = check_client_text(&serde_json::to_vec(&unsub).unwrap(), &known);
        assert_eq!(v, Verdict::Ignore);
        assert!(note.unwrap().contains("an unsubscribe of 65 entries"));
        // At the cap, a subscribe of known channels passes as it is.
        let full: Vec<(u64, u64)> = (0..MAX_ENTRIES as u64).map(|i| (i, 1 + i % 13)).collect();
        assert_eq!(
            check_client_text(&subscribe(&full), &known),
            (Verdict::Pass, None)
        );
    }

    #[test]
    fn entries_for_channels_not_advertised_are_taken_out_in_one_note() {
        let known: HashSet<u64> = [3, 4].into();
        let (v, note) = check_client_text(&subscribe(&[(1, 3), (2, 99), (5, 4), (6, 7)]), &known);
        let Verdict::Rewrite(text) = v else {
            panic!("{v:?}")
        };
        let m: Value = serde_json::from_slice(&text).unwrap();
        assert_eq!(m["op"], "subscribe");
        let kept: Vec<u64> = m["subscriptions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["channelId"].as_u64().unwrap())
            .collect();
        assert_eq!(kept, [3, 4]);
        let note = note.unwrap();
        assert!(note.contains("99, 7"), "{note}");
        // Nothing known: nothing goes; many unknown: a few named, the rest counted.
        let unknown: Vec<(u64, u64)> = (0..20).map(|i| (i, 100 + i)).collect();
        let (v, note) = check_client_text(&subscribe(&unknown), &known);
        assert_eq!(v, Verdict::Ignore);
        assert!(note.unwrap().contains("and 15 more"));
        // Other messages, broken JSON and malformed subscribes are the SDK's to answer.
        for other in [
            &b"{\"op\":\"getParameters\",\"parameterNames\":[]}"[..],
            b"not json",
            b"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":1}]}",
        ] {
            assert_eq!(check_client_text(other, &known), (Verdict::Pass, None));
        }
    }

    #[test]
    fn advertised_channels_are_learnt_and_forgotten() {
        let mut known = HashSet::new();
        learn_channels(
            br#"{"op":"advertise","channels":[{"id":4,"topic":"a"},{"id":9,"topic":"b"}]}"#,
            &mut known,
        );
        assert_eq!(known, [4, 9].into());
        learn_channels(br#"{"op":"unadvertise","channelIds":[4]}"#, &mut known);
        learn_channels(br#"{"op":"serverInfo","name":"x"}"#, &mut known);
        learn_channels(b"\x01binary", &mut known);
        assert_eq!(known, [9].into());
    }

    #[test]
    fn frames_of_every_length_class_read_back() {
        for n in [0, 5, 125, 126, 300, 65_535, 70_000] {
            let payload: Vec<u8> = (0..n).map(|i| (i % 251) as u8).collect();
            let frame = text_frame(&payload, [1, 2, 3, 4]);
            let mut r = &frame[..];
            let head = read_frame_head(&mut r).unwrap().unwrap();
            assert!(head.fin);
            assert_eq!(head.opcode, OP_TEXT);
            assert_eq!(head.len, n as u64);
            assert_eq!(head.raw.len() + n, frame.len());
            let mut body = r.to_vec();
            unmask(&mut body, head.mask);
            assert_eq!(body, payload);
        }
        assert!(read_frame_head(&mut &b""[..]).unwrap().is_none());
        assert!(read_frame_head(&mut &[0x81u8][..]).is_err());
    }

    /// A client's frame, `fin` and `opcode` as given, masked.
    fn client_frame(fin: bool, opcode: u8, payload: &[u8]) -> Vec<u8> {
        let mut f = text_frame(payload, [9, 8, 7, 6]);
        f[0] = if fin { 0x80 } else { 0 } | opcode;
        f
    }

    fn relayed(input: &[u8], known: &[u64]) -> Vec<u8> {
        let channels = Mutex::new(known.iter().copied().collect());
        let mut out = Vec::new();
        let peer: SocketAddr = "127.0.0.1:9".parse().unwrap();
        client_frames(input, &mut out, peer, &channels).unwrap();
        out
    }

    #[test]
    fn the_relay_checks_a_fragmented_subscribe_and_passes_the_rest() {
        let good = subscribe(&[(1, 3)]);
        let ping = client_frame(true, 0x9, b"hi");
        let binary = client_frame(true, 0x2, b"\x01\x02");
        // Passed unchanged: a good subscribe, a ping, a binary message.
        let mut input = client_frame(true, OP_TEXT, &good);
        input.extend(&ping);
        input.extend(&binary);
        assert_eq!(relayed(&input, &[3]), input);
        // A subscribe of too many entries in two frames with a ping between: only the ping.
        let many: Vec<(u64, u64)> = (0..1000).map(|i| (i, 3)).collect();
        let text = subscribe(&many);
        let (a, b) = text.split_at(text.len() / 2);
        let mut input = client_frame(false, OP_TEXT, a);
        input.extend(&ping);
        input.extend(client_frame(true, OP_CONTINUATION, b));
        input.extend(client_frame(true, OP_TEXT, &good));
        let mut want = ping.clone();
        want.extend(client_frame(true, OP_TEXT, &good));
        assert_eq!(relayed(&input, &[3]), want);
        // A message over the size cap ends the relay before anything of it goes on.
        let huge = vec![b' '; MAX_CLIENT_MESSAGE + 1];
        let mut input = client_frame(true, OP_TEXT, &good);
        input.extend(client_frame(true, OP_TEXT, &huge));
        input.extend(&ping);
        assert_eq!(relayed(&input, &[3]), client_frame(true, OP_TEXT, &good));
        // Bad messages beyond the allowance end it too.
        let bad = client_frame(true, OP_TEXT, &subscribe(&[(1, 77)]));
        let mut input = Vec::new();
        for _ in 0..=MAX_BAD_MESSAGES {
            input.extend(&bad);
            input.extend(&ping);
        }
        input.extend(&binary);
        assert_eq!(relayed(&input, &[3]), ping.repeat(MAX_BAD_MESSAGES));
    }
}
