//! A Pi that lies: well-formed but forged messages on every topic the Pi's certificate may
//! publish, sent to a PC's subscribers over zenoh on loopback (the "Pi" bus puts raw
//! envelopes with any header it likes, as a Pi with its own certificate can: the router
//! checks the key, not the content). Each forgery is refused at the PC's receiving end
//! (the zenoh subscriber: the message's `Plausible` check and its source's order) and
//! reported by topic, field, value and expectation, and the subscriber keeps taking the
//! good messages after it. docs/lying-pi.md has the table per topic, with what a lie inside
//! the checks can still do.

use crate::common;

use std::time::Duration;

use common::*;
use sailbench_bus::{node_id, Bus, DropReason, Node};
use sailbench_bus_schema::{
    wire, CompassHeading, EventKind, Header, Heartbeat, Message, MotorFeedback, PowerSample,
    RudderFeedback, RunEvent, SailFeedback, StepDone, Topic, BOAT_EVENTS, COMPASS, EVENTS,
    HEARTBEAT, MOTOR_STATE, POWER, RUDDER_STATE, SAIL_STATE, STEP_DONE,
};

/// The "Pi": a zenoh peer that puts raw envelopes; the "PC": a peer listening.
fn buses(tag: &str) -> (Bus, Bus) {
    let rig = format!("liar{tag}");
    let (pc, port) = open_listening(|p| zenoh_config(&rig, Some(p), None), "pc");
    let pi = Bus::open(&zenoh_config(&rig, None, Some(port)), "pi").expect("pi bus");
    (pc, pi)
}

/// The Pi's device service's source id, which a liar stamps on its forgeries.
fn devices() -> u32 {
    node_id("devices")
}

fn stamp<M: Message>(mut m: M, seq: u64, time_ns: u64) -> M {
    *m.header_mut() = Header {
        time_ns,
        seq,
        source: devices(),
    };
    m
}

/// Puts each of `forged` on `topic`, between good messages: none of the forged reaches
/// the PC's subscriber, each is counted under `reason`, and the good one after them
/// arrives. `forged` carry their own headers; `good(k)` is a good message stamped later
/// than all of them.
fn refused<M: Message + PartialEq>(
    topic: Topic<M>,
    reason: DropReason,
    forged: &[M],
    good: impl Fn(u64) -> M,
) {
    let (pc, pi) = buses(topic.name().replace('/', "-").as_str());
    let node = Node::new(&pc, "pc-probe").expect("node");
    let mut sub = node.subscriber(topic).expect("subscriber");
    let put = |m: &M| pi.put_raw(topic.name(), wire::encode(m)).expect("put");
    // The PC's own node sends heartbeats too: only what the "Pi" stamped counts.
    let mut from_pi = || loop {
        match sub.try_recv().expect("recv") {
            Some(m) if m.header().source != devices() => continue,
            other => return other,
        }
    };
    // Until the link carries: good messages, later and later.
    let mut k = 0u64;
    let first = wait_for(Duration::from_secs(20), || {
        k += 1;
        put(&good(k));
        std::thread::sleep(Duration::from_millis(30));
        from_pi()
    });
    assert!(first.is_some(), "{}: the link never carried", topic.name());
    while from_pi().is_some() {}
    let before = pc.stats().count(reason, topic.name());
    for m in forged {
        put(m);
    }
    let last = good(1_000_000);
    put(&last);
    let got = wait_for(Duration::from_secs(10), &mut from_pi);
    assert_eq!(
        got.as_ref(),
        Some(&last),
        "{}: a forged message reached the PC's subscriber",
        topic.name()
    );
    assert!(from_pi().is_none());
    assert_eq!(
        pc.stats().count(reason, topic.name()) - before,
        forged.len() as u64,
        "{}: not every forgery was counted as {}",
        topic.name(),
        reason.name()
    );
}

fn compass(deg: f32) -> CompassHeading {
    CompassHeading {
        header: Header::default(),
        heading_deg: deg,
    }
}

#[test]
fn an_implausible_compass_heading_and_a_replayed_one_are_refused() {
    let good = |k: u64| stamp(compass(10.0), k, k * 1_000_000);
    refused(
        COMPASS,
        DropReason::Implausible,
        &[
            stamp(compass(f32::NAN), 500, 500_000_000),
            stamp(compass(f32::INFINITY), 501, 501_000_000),
            stamp(compass(400.0), 502, 502_000_000),
        ],
        good,
    );
    // A replay: stamped before what the source already sent (good(k) are at k ms, the
    // replay at 0.5 ms with a later seq).
    refused(
        COMPASS,
        DropReason::OutOfOrder,
        &[stamp(compass(10.0), 900, 500_000)],
        |k| stamp(compass(10.0), k, 1_000_000 + k * 1_000_000),
    );
}

#[test]
fn servo_echoes_out_of_their_range_are_refused() {
    let rudder = |l: f32, r: f32| RudderFeedback {
        header: Header::default(),
        left_deg: l,
        right_deg: r,
    };
    refused(
        RUDDER_STATE,
        DropReason::Implausible,
        &[
            stamp(rudder(90.0, 0.0), 500, 500_000_000),
            stamp(rudder(0.0, f32::NAN), 501, 501_000_000),
        ],
        |k| stamp(rudder(5.0, 5.0), k, k * 1_000_000),
    );
    let sail = |a: f32| SailFeedback {
        header: Header::default(),
        angle_deg: a,
    };
    refused(
        SAIL_STATE,
        DropReason::Implausible,
        &[
            stamp(sail(-1000.0), 500, 500_000_000),
            stamp(sail(f32::NEG_INFINITY), 501, 501_000_000),
        ],
        |k| stamp(sail(30.0), k, k * 1_000_000),
    );
    let motor = |l: f32, armed: bool| MotorFeedback {
        header: Header::default(),
        left_duty: l,
        right_duty: 0.0,
        armed,
    };
    refused(
        MOTOR_STATE,
        DropReason::Implausible,
        &[
            stamp(motor(5.0, true), 500, 500_000_000),
            stamp(motor(-3.0, true), 501, 501_000_000),
            // Motors running while the failsafe holds them off.
            stamp(motor(0.5, false), 502, 502_000_000),
        ],
        |k| stamp(motor(0.2, true), k, k * 1_000_000),
    );
}

#[test]
fn power_samples_that_no_battery_gives_are_refused() {
    let p = |v: f32, a: f32, w: f32| PowerSample {
        header: Header::default(),
        bus_voltage_v: v,
        current_a: a,
        power_w: w,
    };
    refused(
        POWER,
        DropReason::Implausible,
        &[
            stamp(p(12.0, f32::NAN, 1.0), 500, 500_000_000),
            stamp(p(-3.0, 1.0, 1.0), 501, 501_000_000),
            stamp(p(12.0, 1e9, 1.0), 502, 502_000_000),
            stamp(p(12.0, 1.0, f32::INFINITY), 503, 503_000_000),
        ],
        |k| stamp(p(12.0, 1.5, 18.0), k, k * 1_000_000),
    );
}

#[test]
fn run_events_with_unknown_kinds_or_trip_codes_are_refused() {
    let ev = |kind: u8, value: f32| RunEvent {
        header: Header::default(),
        kind,
        loop_index: 0,
        tack_index: 0,
        value,
    };
    let failsafe = EventKind::Failsafe.code();
    // The boat's own events (what the Pi may put), and the run's (what it may not: the
    // router refuses it, and the PC's subscribers check them all the same).
    for topic in [BOAT_EVENTS, EVENTS] {
        refused(
            topic,
            DropReason::Implausible,
            &[
                stamp(ev(99, 0.0), 500, 500_000_000),
                stamp(ev(failsafe, 7.0), 501, 501_000_000),
                stamp(ev(failsafe, f32::NAN), 502, 502_000_000),
            ],
            |k| stamp(ev(failsafe, 1.0), k, k * 1_000_000),
        );
    }
}

#[test]
fn step_dones_and_heartbeats_that_claim_what_no_node_does_are_refused() {
    let done = |published: [(usize, u64); 1], publishes: u32| {
        let mut d = StepDone {
            header: Header::default(),
            step: 7,
            node: devices(),
            publishes,
            ..StepDone::default()
        };
        for (i, n) in published {
            d.published[i] = n;
        }
        d
    };
    let compass_bit = 1u32 << COMPASS.index;
    refused(
        STEP_DONE,
        DropReason::Implausible,
        &[
            // A count on a topic it does not publish would raise every subscriber's
            // watermark of that topic: they would wait for messages that never come.
            stamp(
                done([(POWER.index, u64::MAX)], compass_bit),
                500,
                500_000_000,
            ),
            stamp(done([(31, 1)], compass_bit), 501, 501_000_000),
            stamp(
                done([(COMPASS.index, 1)], compass_bit | 1 << 31),
                502,
                502_000_000,
            ),
        ],
        |k| stamp(done([(COMPASS.index, k)], compass_bit), k, k * 1_000_000),
    );
    let hb = |name: &[u8], state: u8| {
        let mut h = Heartbeat {
            header: Header::default(),
            node_name: [0; 32],
            pid: 1,
            publishes: 0,
            subscribes: 0,
            state,
            lockstep: true,
        };
        h.node_name[..name.len()].copy_from_slice(name);
        h
    };
    refused(
        HEARTBEAT,
        DropReason::Implausible,
        &[
            stamp(hb(&[0xff, 0xfe, b'x'], 1), 500, 500_000_000),
            stamp(hb(b"devices", 9), 501, 501_000_000),
        ],
        |k| stamp(hb(b"devices", 1), k, k * 1_000_000),
    );
}

/// Every topic the Pi's certificate may put (the access rules of the shipped secured rig)
/// has its probe above: a topic added to the Pi's services fails here until it has one.
#[test]
fn every_topic_the_pi_may_publish_is_probed() {
    use sailbench_rigs::rig::Rig;
    let rig = Rig::resolve("pi-emulated").expect("pi-emulated");
    let acl = rig
        .spec
        .zenoh
        .as_ref()
        .and_then(|z| z.acl.clone())
        .expect("the secured rig has access rules");
    let layout = sailbench_rigs::Layout::of(rig);
    let rules = sailbench_rigs::acl::AccessRules::of(&layout, &acl, "pool").expect("rules");
    let boat = rules
        .roles
        .iter()
        .find(|r| r.name == "boat")
        .expect("the boat's role");
    let probed = [
        COMPASS.name(),
        RUDDER_STATE.name(),
        SAIL_STATE.name(),
        MOTOR_STATE.name(),
        POWER.name(),
        BOAT_EVENTS.name(),
        STEP_DONE.name(),
        HEARTBEAT.name(),
    ];
    let missing: Vec<&str> = boat
        .publishes
        .iter()
        .copied()
        .filter(|t| !probed.contains(t))
        .collect();
    // The run's events (loops, tacks, its end) are the PC's: a forged loop end would cut a
    // run short and record it as finished.
    assert!(
        !boat.publishes.contains(EVENTS.name()),
        "the Pi's certificate may put {}: {:?}",
        EVENTS.name(),
        boat.publishes
    );
    assert!(
        missing.is_empty(),
        "topics the Pi may publish without a forgery probe: {missing:?} (of {:?})",
        boat.publishes
    );
}
