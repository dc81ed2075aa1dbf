//! Link state across machines (zenoh): every process on zenoh holds a liveliness token
//! `sailbench/<rig>/_link/<process>/<zid>` and answers a ping queryable
//! `sailbench/<rig>/_ping/<process>/<zid>` with a small JSON report (process, pid, host,
//! deadline misses). A lost link shows as the token's removal, which zenoh signals once the
//! transport's lease expires; the ping's round trip is the link latency `sailbench nodes`
//! shows (wall clock of the asking process, so no shared clock is needed).

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use zenoh::handlers::{FifoChannel, FifoChannelHandler};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::query::Queryable;
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Session, Wait};

use crate::BusError;

/// Deadline misses of the real-time clock in this process (shown by `sailbench nodes`).
pub static DEADLINE_MISSES: AtomicU64 = AtomicU64::new(0);

/// What a process answers to a ping.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PingReply {
    /// Process name given to `Bus::open`.
    pub process: String,
    /// OS process id.
    pub pid: u32,
    /// Host name.
    pub host: String,
    /// zenoh session id.
    pub zid: String,
    /// Real-time deadline misses counted in that process.
    pub missed: u64,
}

/// Keeps this process's token and ping queryable declared.
pub(crate) struct Presence {
    _token: LivelinessToken,
    _ping: Queryable<()>,
}

impl std::fmt::Debug for Presence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Presence").finish_non_exhaustive()
    }
}

fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "?".into())
}

/// A process name as one key chunk: '/', '*', '$', '#', '?', '@' would change the key's
/// meaning (the chunk of `_link/<process>/<zid>` and `_ping/<process>/<zid>`).
pub fn chunk(name: &str) -> String {
    name.chars()
        .map(|c| if "/*$#?@ ".contains(c) { '_' } else { c })
        .collect()
}

impl Presence {
    pub(crate) fn declare(session: &Session, rig: &str, process: &str) -> Result<Self, BusError> {
        let zid = session.zid().to_string();
        let p = chunk(process);
        let err = |e: zenoh::Error| BusError::backend("zenoh", e);
        let token = session
            .liveliness()
            .declare_token(format!("sailbench/{rig}/_link/{p}/{zid}"))
            .wait()
            .map_err(err)?;
        let base = PingReply {
            process: process.to_string(),
            pid: std::process::id(),
            host: host_name(),
            zid: zid.clone(),
            missed: 0,
        };
        let ping = session
            .declare_queryable(format!("sailbench/{rig}/_ping/{p}/{zid}"))
            .callback(move |q| {
                let mut r = base.clone();
                r.missed = DEADLINE_MISSES.load(Ordering::Relaxed);
                let body = serde_json::to_vec(&r).unwrap_or_default();
                if let Err(e) = q.reply(q.key_expr().clone(), body).wait() {
                    tracing::debug!("ping reply failed: {e}");
                }
            })
            .wait()
            .map_err(err)?;
        Ok(Self {
            _token: token,
            _ping: ping,
        })
    }
}

/// A process appeared or vanished.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkEvent {
    /// Its token is live (at start: already live).
    Up {
        /// Process name.
        process: String,
        /// zenoh session id.
        zid: String,
    },
    /// Its token went away: the process ended or the link to it was lost.
    Down {
        /// Process name.
        process: String,
        /// zenoh session id.
        zid: String,
    },
}

/// Watches the liveliness tokens of a rig's processes.
pub struct LinkWatch {
    subs: Vec<Subscriber<FifoChannelHandler<Sample>>>,
    prefix: String,
}

impl std::fmt::Debug for LinkWatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LinkWatch")
            .field("prefix", &self.prefix)
            .finish()
    }
}

impl LinkWatch {
    /// Every process of the rig (`processes` empty), or only those named: one liveliness
    /// subscriber on `sailbench/<rig>/_link/<process>/*` each, so a process watching its
    /// peers asks for no more than their tokens.
    pub(crate) fn new(session: &Session, rig: &str, processes: &[&str]) -> Result<Self, BusError> {
        let prefix = format!("sailbench/{rig}/_link/");
        let keys: Vec<String> = if processes.is_empty() {
            vec![format!("{prefix}**")]
        } else {
            processes
                .iter()
                .map(|p| format!("{prefix}{}/*", chunk(p)))
                .collect()
        };
        let mut subs = Vec::with_capacity(keys.len());
        for key in keys {
            subs.push(
                session
                    .liveliness()
                    .declare_subscriber(key)
                    .history(true)
                    .with(FifoChannel::new(256))
                    .wait()
                    .map_err(|e| BusError::backend("zenoh", e))?,
            );
        }
        Ok(Self { subs, prefix })
    }

    /// The next event, if one is pending.
    pub fn try_next(&self) -> Option<LinkEvent> {
        loop {
            let sample = self.subs.iter().find_map(|s| s.try_recv().ok().flatten())?;
            let key = sample.key_expr().as_str();
            let Some((process, zid)) = key
                .strip_prefix(&self.prefix)
                .and_then(|rest| rest.rsplit_once('/'))
            else {
                continue;
            };
            let (process, zid) = (process.to_string(), zid.to_string());
            return Some(match sample.kind() {
                SampleKind::Put => LinkEvent::Up { process, zid },
                SampleKind::Delete => LinkEvent::Down { process, zid },
            });
        }
    }
}

/// Pings every process of the rig; returns each reply with its round trip. The processes
/// are found by their liveliness tokens, then each is asked on its own exact ping key
/// `_ping/<process>/<zid>` (a query on a wildcard key would need every process to accept
/// wildcard queries).
pub(crate) fn ping_all(
    session: &Session,
    rig: &str,
    timeout: Duration,
) -> Result<Vec<(PingReply, Duration)>, BusError> {
    let err = |e: zenoh::Error| BusError::backend("zenoh", e);
    let prefix = format!("sailbench/{rig}/_link/");
    let tokens = session
        .liveliness()
        .get(format!("{prefix}**"))
        .timeout(timeout)
        .wait()
        .map_err(err)?;
    let mut keys = Vec::new();
    while let Ok(reply) = tokens.recv() {
        if let Ok(sample) = reply.result() {
            if let Some(rest) = sample.key_expr().as_str().strip_prefix(&prefix) {
                keys.push(format!("sailbench/{rig}/_ping/{rest}"));
            }
        }
    }
    let start = Instant::now();
    let mut asked = Vec::with_capacity(keys.len());
    for key in keys {
        asked.push(
            session
                .get(key)
                .consolidation(zenoh::query::ConsolidationMode::None)
                .timeout(timeout)
                .wait()
                .map_err(err)?,
        );
    }
    let mut out = Vec::new();
    for replies in asked {
        while let Ok(reply) = replies.recv() {
            let rtt = start.elapsed();
            if let Ok(sample) = reply.result() {
                let bytes = sample.payload().to_bytes();
                if let Ok(r) = serde_json::from_slice::<PingReply>(&bytes) {
                    out.push((r, rtt));
                }
            }
        }
    }
    Ok(out)
}

/// The most bytes a fetched offer may have: a run file is a few hundred kB.
pub const OFFER_MAX_BYTES: usize = 64 << 20;

/// A document this process offers to the rig's other processes while it is held: the
/// PC's runner offers each run's setup, and the Pi's `rig up` fetches it (the Pi builds
/// its services from the run the PC sails, not from its own command line).
pub struct Offer {
    _queryable: Queryable<()>,
}

impl std::fmt::Debug for Offer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Offer").finish_non_exhaustive()
    }
}

pub(crate) fn offer(
    session: &Session,
    rig: &str,
    name: &str,
    bytes: Vec<u8>,
) -> Result<Offer, BusError> {
    let q = session
        .declare_queryable(format!("sailbench/{rig}/_offer/{}", chunk(name)))
        .callback(move |q| {
            if let Err(e) = q.reply(q.key_expr().clone(), bytes.clone()).wait() {
                tracing::debug!("offer reply failed: {e}");
            }
        })
        .wait()
        .map_err(|e| BusError::backend("zenoh", e))?;
    Ok(Offer { _queryable: q })
}

/// The document offered under `name`, if a process offers it within `timeout`; a reply
/// larger than [`OFFER_MAX_BYTES`] is an error.
pub(crate) fn fetch(
    session: &Session,
    rig: &str,
    name: &str,
    timeout: Duration,
) -> Result<Option<Vec<u8>>, BusError> {
    let replies = session
        .get(format!("sailbench/{rig}/_offer/{}", chunk(name)))
        .timeout(timeout)
        .wait()
        .map_err(|e| BusError::backend("zenoh", e))?;
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result() {
            let n = sample.payload().len();
            if n > OFFER_MAX_BYTES {
                return Err(BusError::Config {
                    key: format!("offer {name}"),
                    value: format!("{n} bytes"),
                    expected: format!("at most {OFFER_MAX_BYTES} bytes"),
                });
            }
            return Ok(Some(sample.payload().to_bytes().into_owned()));
        }
    }
    Ok(None)
}
