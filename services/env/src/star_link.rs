//! The link to the real STAr PC: its position datagrams, parsed into camera fixes.
//!
//! The STAr PC sends one UDP datagram per fix, UTF-8 text, comma separated:
//!
//! ```text
//! x_m,y_m[,quality[,frame_id[,camera]]]
//! 3.125,7.500,0.9,1042,3
//! ```
//!
//! `x_m`, `y_m` are pool coordinates in metres (the bench's frame, see docs), `quality` in
//! [0, 1] (default 1), `frame_id` the camera frame counter (default: counted by the link),
//! `camera` 0-5 (default 255, unknown). `sailbench star-link` publishes each datagram as
//! `star/fix`. A STAr PC that speaks zenoh can instead put the `CameraFix` envelope of
//! docs/wire-format.md on `sailbench/<rig>/star/fix` directly. [`relay`] is the link's I/O
//! loop: datagrams in, fixes on the bus.

/// One parsed datagram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StarDatagram {
    /// x, m.
    pub x_m: f64,
    /// y, m.
    pub y_m: f64,
    /// Quality, 0-1.
    pub quality: f64,
    /// Frame counter, if the STAr PC sent one.
    pub frame_id: Option<u32>,
    /// Camera, 0-5, or 255.
    pub camera: u8,
}

/// Why a datagram was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StarParseError {
    /// Not UTF-8 text.
    #[error("datagram is not UTF-8 text")]
    NotText,
    /// Fewer than two or more than five fields.
    #[error("datagram has {0} fields; expected x_m,y_m[,quality[,frame_id[,camera]]]")]
    Fields(usize),
    /// A field does not parse or is out of range.
    #[error("field '{field}' = {value:?}: expected {expected}")]
    Field {
        /// Field name.
        field: &'static str,
        /// Text received.
        value: String,
        /// What would be accepted.
        expected: &'static str,
    },
}

fn num(
    field: &'static str,
    text: &str,
    lo: f64,
    hi: f64,
    expected: &'static str,
) -> Result<f64, StarParseError> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && (lo..=hi).contains(&v) => Ok(v),
        _ => Err(StarParseError::Field {
            field,
            value: text.trim().to_string(),
            expected,
        }),
    }
}

/// Parses one datagram.
pub fn parse_star_datagram(bytes: &[u8]) -> Result<StarDatagram, StarParseError> {
    let text = std::str::from_utf8(bytes).map_err(|_| StarParseError::NotText)?;
    let fields: Vec<&str> = text.trim().split(',').collect();
    if !(2..=5).contains(&fields.len()) {
        return Err(StarParseError::Fields(fields.len()));
    }
    let x_m = num(
        "x_m",
        fields[0],
        -100.0,
        100.0,
        "a finite number of metres in [-100, 100]",
    )?;
    let y_m = num(
        "y_m",
        fields[1],
        -100.0,
        100.0,
        "a finite number of metres in [-100, 100]",
    )?;
    let quality = match fields.get(2) {
        Some(q) => num("quality", q, 0.0, 1.0, "a number in [0, 1]")?,
        None => 1.0,
    };
    let frame_id = match fields.get(3) {
        Some(f) => Some(f.trim().parse::<u32>().map_err(|_| StarParseError::Field {
            field: "frame_id",
            value: f.trim().to_string(),
            expected: "an unsigned 32-bit integer",
        })?),
        None => None,
    };
    let camera = match fields.get(4) {
        Some(c) => match c.trim().parse::<u8>() {
            Ok(v) if v <= 5 || v == 255 => v,
            _ => {
                return Err(StarParseError::Field {
                    field: "camera",
                    value: c.trim().to_string(),
                    expected: "0 to 5, or 255 for unknown",
                })
            }
        },
        None => 255,
    };
    Ok(StarDatagram {
        x_m,
        y_m,
        quality,
        frame_id,
        camera,
    })
}

/// What a relay did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RelayCounts {
    /// Fixes published on `star/fix`.
    pub published: u64,
    /// Datagrams that did not parse (counted on the bus's statistics too).
    pub dropped: u64,
}

/// Why the relay stopped short.
#[derive(Debug, thiserror::Error)]
pub enum RelayError {
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] sailbench_bus::BusError),
    /// The socket failed.
    #[error("receiving STAr datagrams: {0}")]
    Receive(#[from] std::io::Error),
}

/// Relays the STAr PC's datagrams from `socket` onto `bus` as `star/fix`, as the node
/// `star-link`, until `count` fixes are published or `stop` resolves (a time limit, a
/// signal). An I/O loop, so it is written with tokio: the UDP receive, the rig clock's ticks
/// and the stop are one `select!`.
///
/// Fixes are stamped in the rig's time: the newest clock tick's time plus the time `now`
/// tells since that tick arrived (0 before the clock starts). The subscribers take messages
/// stamped before their step, so a fix stamped by a clock of its own (one that started
/// earlier than the rig's) would wait for the rig to catch up, and the course would steer
/// on a stale position. A datagram that does not parse is counted, by its sender, and
/// dropped.
///
/// `now` is the monotonic clock the arrivals are timed by: the caller's, not read here
/// (`sailbench star-link` passes `Instant::now`); the stamping itself is [`rig_stamp`]'s.
pub async fn relay(
    bus: &sailbench_bus::Bus,
    socket: &tokio::net::UdpSocket,
    count: Option<u64>,
    stop: impl std::future::Future<Output = ()>,
    now: impl Fn() -> std::time::Instant,
) -> Result<RelayCounts, RelayError> {
    use sailbench_bus::{DropReason, Node};
    use sailbench_bus_schema::{CAMERA_FIX, STOP_STEP, TICK};
    use std::time::{Duration, Instant};

    let node = Node::new(bus, "star-link")?;
    let mut publisher = node.publisher(CAMERA_FIX)?;
    let mut ticks = node.subscriber(TICK)?;
    // (rig time of the newest tick, when it arrived); none before the clock starts.
    let mut rig_time: Option<(u64, Instant)> = None;
    let mut poll = tokio::time::interval(Duration::from_millis(2));
    poll.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    tokio::pin!(stop);
    let (mut published, mut frame) = (0u64, 0u32);
    let mut buf = [0u8; 512];
    while count.is_none_or(|c| published < c) {
        let (n, from) = tokio::select! {
            r = socket.recv_from(&mut buf) => r?,
            _ = poll.tick() => {
                while let Some(t) = ticks.try_recv()? {
                    if t.step != STOP_STEP {
                        rig_time = Some((t.header.time_ns, now()));
                    }
                }
                continue;
            }
            _ = &mut stop => break,
        };
        match parse_star_datagram(&buf[..n]) {
            Ok(d) => {
                frame = d.frame_id.unwrap_or(frame.wrapping_add(1));
                let at = rig_stamp(rig_time, now());
                let fix = crate::onboard::camera_fix(at, d.x_m, d.y_m, d.quality, frame, d.camera);
                publisher.publish(at, fix)?;
                published += 1;
            }
            Err(e) => bus.stats().record(
                DropReason::Undecodable,
                "star/fix",
                &format!("udp {from}"),
                &e.to_string(),
            ),
        }
    }
    let dropped = bus.stats().count(DropReason::Undecodable, "star/fix");
    Ok(RelayCounts { published, dropped })
}

/// The rig time of a datagram that arrived at `arrived`: the newest tick's rig time plus the
/// time since that tick arrived; 0 before the first tick.
pub fn rig_stamp(tick: Option<(u64, std::time::Instant)>, arrived: std::time::Instant) -> u64 {
    tick.map_or(0, |(t, at)| {
        let since = arrived.saturating_duration_since(at).as_nanos();
        t.saturating_add(u64::try_from(since).unwrap_or(u64::MAX))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    // An instant to count from can only come from the clock.
    #[allow(clippy::disallowed_methods)]
    #[test]
    fn a_fix_is_stamped_the_newest_tick_plus_the_time_since_it_came() {
        use std::time::{Duration, Instant};
        let at = Instant::now();
        let later = at + Duration::from_millis(37);
        assert_eq!(rig_stamp(None, later), 0);
        assert_eq!(rig_stamp(Some((2_000_000_000, at)), later), 2_037_000_000);
        // A datagram timed before the tick it is read after counts from the tick.
        assert_eq!(rig_stamp(Some((5, later)), at), 5);
    }

    #[test]
    fn full_and_short_forms_parse() {
        let d = parse_star_datagram(b"3.125,7.5,0.9,1042,3\n").unwrap();
        assert_eq!(
            (d.x_m, d.y_m, d.quality, d.frame_id, d.camera),
            (3.125, 7.5, 0.9, Some(1042), 3)
        );
        let d = parse_star_datagram(b" 1, 2 ").unwrap();
        assert_eq!((d.quality, d.frame_id, d.camera), (1.0, None, 255));
    }

    #[test]
    fn bad_datagrams_name_field_and_value() {
        let e = parse_star_datagram(b"1,nan").unwrap_err();
        assert!(
            e.to_string().contains("y_m") && e.to_string().contains("nan"),
            "{e}"
        );
        let e = parse_star_datagram(b"1,2,1.5").unwrap_err();
        assert!(
            e.to_string().contains("quality") && e.to_string().contains("1.5"),
            "{e}"
        );
        let e = parse_star_datagram(b"1,2,1,x").unwrap_err();
        assert!(e.to_string().contains("frame_id"), "{e}");
        let e = parse_star_datagram(b"1,2,1,3,9").unwrap_err();
        assert!(
            e.to_string().contains("camera") && e.to_string().contains('9'),
            "{e}"
        );
        assert_eq!(
            parse_star_datagram(b"1").unwrap_err(),
            StarParseError::Fields(1)
        );
        assert_eq!(
            parse_star_datagram(&[0xff, 0xfe]).unwrap_err(),
            StarParseError::NotText
        );
    }

    // The relay is given the wall clock, as `sailbench star-link` gives it.
    #[allow(clippy::disallowed_methods)]
    #[test]
    fn the_relay_publishes_good_datagrams_counts_bad_ones_and_stops_at_its_count() {
        use sailbench_bus::{Bus, Node};
        use sailbench_bus_schema::CAMERA_FIX;
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_io()
            .enable_time()
            .build()
            .unwrap();
        let bus = Bus::in_process();
        let watcher = Node::new(&bus, "course").unwrap();
        let mut fixes = watcher.subscriber(CAMERA_FIX).unwrap();
        let counts = rt.block_on(async {
            let socket = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
            let to = socket.local_addr().unwrap();
            let sender = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
            for d in [&b"1.0,2.0,0.9,7,3"[..], b"garbage", b"3.0,4.0"] {
                sender.send_to(d, to).await.unwrap();
            }
            // Stops at its count; the limit is only reached on failure.
            let limit = tokio::time::sleep(std::time::Duration::from_secs(10));
            relay(&bus, &socket, Some(2), limit, std::time::Instant::now)
                .await
                .unwrap()
        });
        assert_eq!(
            counts,
            RelayCounts {
                published: 2,
                dropped: 1
            }
        );
        let a = fixes.try_recv().unwrap().expect("first fix");
        let b = fixes.try_recv().unwrap().expect("second fix");
        assert_eq!((a.x_m, a.y_m, a.frame_id, a.camera), (1.0, 2.0, 7, 3));
        // No frame counter in the datagram: the link counts on from the last.
        assert_eq!((b.x_m, b.y_m, b.frame_id), (3.0, 4.0, 8));
        // Before the rig's clock ticks, a fix is stamped at the rig's time 0.
        assert_eq!(a.header.time_ns, 0);
    }
}
