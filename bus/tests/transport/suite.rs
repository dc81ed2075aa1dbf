//! The tests every transport passes, stamped out per transport by
//! [`instantiate_transport_conformance!`]. Every wait is bounded by [`LIMIT`] (reached only
//! on failure); nothing here times the transport.

use std::time::{Duration, Instant};

use sailbench_bus::{Bus, Node, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::{CompassHeading, Header, COMPASS};

/// The longest any condition is waited for.
pub const LIMIT: Duration = Duration::from_secs(10);

pub fn compass(heading_deg: f32) -> CompassHeading {
    CompassHeading {
        header: Header::default(),
        heading_deg,
    }
}

/// Waits until what `publish` sends reaches `sub` (zenoh declares a subscriber to its peer
/// asynchronously; the other transports are connected at once), then empties `sub` of the
/// probes. Probes are stamped 0, before anything a test sends.
pub fn connect(publish: &mut dyn FnMut(), sub: &mut Subscriber<CompassHeading>) {
    let start = Instant::now();
    loop {
        publish();
        if sub
            .recv_timeout(Duration::from_millis(20))
            .expect("receive")
            .is_some()
        {
            break;
        }
        assert!(start.elapsed() < LIMIT, "the transport never connected");
    }
    // Probes still on their way arrive within this; the tests send theirs after it.
    std::thread::sleep(Duration::from_millis(100));
    while sub.try_recv().expect("receive").is_some() {}
}

/// A compass publisher on `pc` ("compass") and a subscriber on `boat` ("report"), connected.
pub fn compass_pair(
    pc: &Bus,
    boat: &Bus,
) -> (
    Node,
    sailbench_bus::Publisher<CompassHeading>,
    Node,
    Subscriber<CompassHeading>,
) {
    let from = Node::new(pc, "compass").expect("node");
    let to = Node::new(boat, "report").expect("node");
    let mut publisher = from.publisher(COMPASS).expect("publisher");
    let mut sub = to.subscriber(COMPASS).expect("subscriber");
    connect(
        &mut || publisher.publish(0, compass(0.0)).expect("publish"),
        &mut sub,
    );
    (from, publisher, to, sub)
}

pub fn recv(sub: &mut Subscriber<CompassHeading>) -> CompassHeading {
    sub.recv_timeout(LIMIT)
        .expect("receive")
        .expect("a message within the limit")
}

/// Drains `sub` at `now_ns` until `n` messages came out (each drain hands out only what has
/// arrived), and returns their stamps.
pub fn drain_n(sub: &mut Subscriber<CompassHeading>, now_ns: u64, n: usize) -> Vec<u64> {
    let start = Instant::now();
    let mut got = Vec::new();
    while got.len() < n {
        got.extend(
            sub.drain(now_ns)
                .expect("drain")
                .iter()
                .map(|m| m.header.time_ns),
        );
        assert!(start.elapsed() < LIMIT, "only {got:?} of {n} arrived");
        if got.len() < n {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    got
}

/// A participant that publishes one compass message per step, stamped with the step's time.
pub struct Talker {
    pub publisher: sailbench_bus::Publisher<CompassHeading>,
}

impl Service for Talker {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        self.publisher
            .publish(ctx.now_ns, compass(ctx.step as f32))?;
        Ok(())
    }
}

/// A participant that notes, per step, the headings it drained (those of earlier steps).
pub struct Listener {
    pub sub: Subscriber<CompassHeading>,
    pub seen: Vec<Vec<f32>>,
}

impl Service for Listener {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let got = self
            .sub
            .drain(ctx.now_ns)?
            .iter()
            .map(|m| m.heading_deg)
            .collect();
        self.seen.push(got);
        Ok(())
    }
}

pub fn is_refused_naming_the_backend<T: std::fmt::Debug>(
    r: Result<T, sailbench_bus::BusError>,
    backend: &str,
) {
    let e = r.expect_err("a transport without it refuses").to_string();
    assert!(e.contains(backend), "{e}");
    assert!(
        e.contains("zenoh"),
        "the refusal says what would do it: {e}"
    );
}

/// Stamps every conformance test out for one transport (a `Transport` impl), as a module
/// named `$name`.
#[macro_export]
macro_rules! instantiate_transport_conformance {
    ($name:ident, $transport:ty) => {
        mod $name {
            use std::time::Duration;

            use sailbench_bus::lockstep::{run_participant, Clock, RunSpec};
            use sailbench_bus::transport::Transport;
            use sailbench_bus::{node_id, DropReason, Node};
            use sailbench_bus_schema::{wire, COMPASS};

            use $crate::harness::open;
            use $crate::suite::*;

            type T = $transport;

            #[test]
            fn a_message_crosses_whole_with_its_stamp_and_source() {
                let (_h, pc, boat) = open::<T>("whole");
                assert_eq!(pc.kind(), T::KIND);
                let (_a, mut publisher, _b, mut sub) = compass_pair(&pc, &boat);
                publisher.publish(1_000, compass(42.5)).expect("publish");
                let m = recv(&mut sub);
                assert_eq!(m.heading_deg, 42.5);
                assert_eq!(m.header.time_ns, 1_000);
                assert_eq!(m.header.source, node_id("compass"));
                assert!(sub.try_recv().expect("receive").is_none(), "one message, once");
            }

            #[test]
            fn messages_keep_their_order_and_none_is_lost() {
                let (_h, pc, boat) = open::<T>("order");
                let (_a, mut publisher, _b, mut sub) = compass_pair(&pc, &boat);
                // Headings a compass may read ((-180, 180]), each a distinct value.
                let heading = |i: u64| i as f32 * 0.5 - 50.0;
                for i in 0..200u64 {
                    publisher
                        .publish(1_000 + i, compass(heading(i)))
                        .expect("publish");
                }
                let got: Vec<(u64, f32)> = (0..200)
                    .map(|_| {
                        let m = recv(&mut sub);
                        (m.header.time_ns, m.heading_deg)
                    })
                    .collect();
                let want: Vec<(u64, f32)> = (0..200u64).map(|i| (1_000 + i, heading(i))).collect();
                assert_eq!(got, want);
                assert_eq!(boat.stats().snapshot(), vec![], "nothing dropped");
            }

            #[test]
            fn drain_hands_out_only_what_was_stamped_before_now() {
                let (_h, pc, boat) = open::<T>("drain");
                let (_a, mut publisher, _b, mut sub) = compass_pair(&pc, &boat);
                for t in [1_000, 2_000, 3_000] {
                    publisher.publish(t, compass(1.0)).expect("publish");
                }
                assert_eq!(drain_n(&mut sub, 2_500, 2), vec![1_000, 2_000]);
                // The one stamped later waited for a later drain; nothing came twice.
                assert_eq!(drain_n(&mut sub, 3_001, 1), vec![3_000]);
                assert!(sub.drain(u64::MAX).expect("drain").is_empty());
            }

            #[test]
            fn a_clock_in_one_process_steps_the_participants_of_another() {
                let (_h, pc, boat) = open::<T>("lockstep");
                let mut clock = Clock::new(&pc, 2, LIMIT)
                    .expect("clock")
                    .with_names(["physics", "pid"]);
                let talker_bus = boat.clone();
                let talker = std::thread::spawn(move || {
                    let mut node = Node::new(&talker_bus, "physics").expect("node");
                    let mut svc = Talker {
                        publisher: node.publisher(COMPASS).expect("publisher"),
                    };
                    run_participant(&mut node, &mut svc, LIMIT).map(|r| r.steps)
                });
                let listener_bus = boat.clone();
                let listener = std::thread::spawn(move || {
                    let mut node = Node::new(&listener_bus, "pid").expect("node");
                    let mut svc = Listener {
                        sub: node.subscriber(COMPASS).expect("subscriber"),
                        seen: Vec::new(),
                    };
                    run_participant(&mut node, &mut svc, LIMIT).map(|r| (r.steps, svc.seen))
                });
                let report = clock
                    .run_lockstep(&RunSpec::new(20_000_000, 30))
                    .expect("run");
                assert_eq!(report.steps, 30);
                assert_eq!(talker.join().expect("thread").expect("talker"), 30);
                let (n, seen) = listener.join().expect("thread").expect("listener");
                assert_eq!(n, 30);
                // Step k sees exactly the message of step k - 1, on every transport.
                let want: Vec<Vec<f32>> = (0..30)
                    .map(|k| if k == 0 { vec![] } else { vec![(k - 1) as f32] })
                    .collect();
                assert_eq!(seen, want);
            }

            #[test]
            fn bytes_from_another_schema_or_garbage_are_dropped_and_counted_by_name() {
                let (_h, pc, boat) = open::<T>("bytes");
                let (_a, mut publisher, _b, mut sub) = compass_pair(&pc, &boat);
                let topic = COMPASS.name();
                if !T::CARRIES_BYTES {
                    let r = pc.put_raw(topic, vec![1, 2, 3]);
                    is_refused_naming_the_backend(r, pc.kind().name());
                    return;
                }
                let mut foreign = wire::encode(&compass(7.0));
                foreign[..wire::PREFIX_LEN].copy_from_slice(&0x5eed_u64.to_le_bytes());
                pc.put_raw(topic, foreign).expect("put");
                pc.put_raw(topic, vec![0xff; 3]).expect("put");
                let mut cut = wire::encode(&compass(8.0));
                cut.truncate(wire::PREFIX_LEN + 1);
                pc.put_raw(topic, cut).expect("put");
                // Decodes, but no compass reads NaN.
                publisher.publish(1_500, compass(f32::NAN)).expect("publish");
                publisher.publish(2_000, compass(9.0)).expect("publish");
                let m = recv(&mut sub);
                assert_eq!((m.header.time_ns, m.heading_deg), (2_000, 9.0));
                assert!(sub.try_recv().expect("receive").is_none());
                let stats = boat.stats();
                assert_eq!(stats.count(DropReason::SchemaMismatch, topic), 1);
                assert_eq!(stats.count(DropReason::Undecodable, topic), 2);
                assert_eq!(stats.count(DropReason::Implausible, topic), 1);
            }

            #[test]
            fn a_peer_that_ends_is_seen_to_go_or_liveliness_is_refused_by_name() {
                let (_h, pc, boat) = open::<T>("live");
                if !T::CARRIES_BYTES {
                    is_refused_naming_the_backend(boat.link_watch(), boat.kind().name());
                    return;
                }
                let watch = boat.link_watch_of(&["pc"]).expect("watch");
                let start = std::time::Instant::now();
                let mut up = false;
                while !up {
                    up = matches!(watch.try_next(), Some(sailbench_bus::link::LinkEvent::Up { process, .. }) if process == "pc");
                    assert!(start.elapsed() < LIMIT, "pc never seen up");
                    std::thread::sleep(Duration::from_millis(10));
                }
                drop(pc);
                let mut down = false;
                while !down {
                    down = matches!(watch.try_next(), Some(sailbench_bus::link::LinkEvent::Down { process, .. }) if process == "pc");
                    assert!(start.elapsed() < 2 * LIMIT, "pc never seen down");
                    std::thread::sleep(Duration::from_millis(10));
                }
            }

            #[test]
            fn when_the_publishing_process_ends_its_subscribers_wait_and_do_not_fail() {
                let (_h, pc, boat) = open::<T>("end");
                let (a, mut publisher, _b, mut sub) = compass_pair(&pc, &boat);
                publisher.publish(1_000, compass(3.0)).expect("publish");
                assert_eq!(recv(&mut sub).heading_deg, 3.0);
                drop(publisher);
                drop(a);
                drop(pc);
                for _ in 0..3 {
                    let r = sub.recv_timeout(Duration::from_millis(100)).expect("no error");
                    assert!(r.is_none(), "{r:?}");
                }
                assert!(sub.drain(u64::MAX).expect("drain").is_empty());
            }
        }
    };
}
