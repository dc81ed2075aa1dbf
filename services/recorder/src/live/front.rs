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

use std::io::{self, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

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
/// How long a client (or the SDK) may take to send its whole head.
const HEAD_TIMEOUT: Duration = Duration::from_secs(10);

/// The listening front; stops listening when dropped (connections end with the SDK's server).
#[derive(Debug)]
pub struct Front {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Front {
    /// Listens on `host:port` and relays every connection to the SDK's server at `backend`.
    pub fn start(host: &str, port: u16, backend: SocketAddr) -> io::Result<Self> {
        let listener = TcpListener::bind((host, port))?;
        let addr = listener.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let stopping = stop.clone();
        let thread = std::thread::Builder::new()
            .name("live-front".into())
            .spawn(move || {
                for conn in listener.incoming() {
                    if stopping.load(Ordering::SeqCst) {
                        break;
                    }
                    let Ok(client) = conn else { continue };
                    // A connection that fails ends alone; the client sees it closed.
                    let _ =
                        std::thread::Builder::new()
                            .name("live-relay".into())
                            .spawn(move || {
                                let _ = relay(client, backend);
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

/// Reads an HTTP head (through the blank line) from `s`; returns it and the bytes read after
/// it.
fn read_head(s: &mut TcpStream) -> io::Result<(Vec<u8>, Vec<u8>)> {
    let mut buf = Vec::with_capacity(2048);
    let mut chunk = [0u8; 2048];
    loop {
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

/// One client: the handshake (renamed when needed), then bytes both ways until either side
/// closes.
fn relay(mut client: TcpStream, backend: SocketAddr) -> io::Result<()> {
    client.set_read_timeout(Some(HEAD_TIMEOUT))?;
    client.set_nodelay(true)?;
    let (head, rest) = read_head(&mut client)?;
    let (request, rename) = match request_for_sdk(&head) {
        Ok(r) => r,
        Err(e) => {
            let _ = client.write_all(
                b"HTTP/1.1 400 Bad Request\r\nConnection: close\r\nContent-Length: 0\r\n\r\n",
            );
            return Err(e);
        }
    };
    let mut sdk = TcpStream::connect(backend)?;
    sdk.set_nodelay(true)?;
    sdk.write_all(&request)?;
    sdk.write_all(&rest)?;
    if rename {
        sdk.set_read_timeout(Some(HEAD_TIMEOUT))?;
        let (head, rest) = read_head(&mut sdk)?;
        client.write_all(&answer_for_client(&head)?)?;
        client.write_all(&rest)?;
        sdk.set_read_timeout(None)?;
    }
    client.set_read_timeout(None)?;
    let (mut up_r, mut up_w) = (client.try_clone()?, sdk.try_clone()?);
    let upstream = std::thread::Builder::new()
        .name("live-relay-up".into())
        .spawn(move || {
            let _ = io::copy(&mut up_r, &mut up_w);
            let _ = up_w.shutdown(Shutdown::Both);
            let _ = up_r.shutdown(Shutdown::Both);
        })?;
    let _ = io::copy(&mut sdk, &mut client);
    let _ = client.shutdown(Shutdown::Both);
    let _ = sdk.shutdown(Shutdown::Both);
    let _ = upstream.join();
    Ok(())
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
}
