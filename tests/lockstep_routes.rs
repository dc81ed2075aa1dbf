//! The lockstep clock over zenoh starts only when every publisher knows the subscribers of
//! its topic: zenoh routes a message only where its tables hold a subscriber, so a message
//! sent before the subscriber's declaration arrived would be lost, and the subscriber would
//! wait for it forever.

use crate::common;

use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::*;
use sailbench_bus::lockstep::{run_group, run_participant, Clock, RunSpec};
use sailbench_bus::{Bus, BusConfig, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::{CompassHeading, Header, COMPASS};

#[test]
fn a_zenoh_publisher_is_matched_once_a_remote_subscriber_is_known() {
    let (a, port) = open_listening(|p| zenoh_config("routes", Some(p), None), "a");
    let b = Bus::open(&zenoh_config("routes", None, Some(port)), "b").expect("b");
    let pub_node = Node::new(&a, "p").expect("node");
    let _publisher = pub_node.publisher(COMPASS).expect("pub");
    let bit = 1u32 << COMPASS.index;
    assert_eq!(pub_node.masks().0 & bit, bit, "published topics");
    assert_eq!(
        pub_node.masks().2 & bit,
        0,
        "matched with no subscriber anywhere"
    );

    let sub_node = Node::new(&b, "q").expect("node");
    let sub = sub_node.subscriber(COMPASS).expect("sub");
    let seen = wait_for(Duration::from_secs(10), || {
        (pub_node.masks().2 & bit != 0).then_some(())
    });
    assert!(
        seen.is_some(),
        "the publisher never saw the remote subscriber"
    );
    drop(sub);
    let gone = wait_for(Duration::from_secs(10), || {
        (pub_node.masks().2 & bit == 0).then_some(())
    });
    assert!(
        gone.is_some(),
        "the publisher still matches a subscriber that left"
    );
}

struct Talker(Publisher<CompassHeading>);
impl Service for Talker {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        self.0.publish(
            ctx.now_ns,
            CompassHeading {
                header: Header::default(),
                heading_deg: ctx.step as f32,
            },
        )?;
        Ok(())
    }
}

struct Listener(Subscriber<CompassHeading>, Vec<f32>);
impl Service for Listener {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let got: Vec<f32> = self
            .0
            .drain(ctx.now_ns)?
            .iter()
            .map(|m| m.heading_deg)
            .collect();
        self.1.extend(got);
        Ok(())
    }
}

/// Peers that reach each other only through the clock's session unless gossip lets them
/// find each other; returns the clock's result and what the listener got.
fn run(gossip: bool, tag: &str) -> (Result<u64, String>, Vec<f32>) {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("zenoh.json5");
    std::fs::write(
        &file,
        format!("{{ scouting: {{ gossip: {{ enabled: {gossip} }} }} }}"),
    )
    .expect("config");
    let cfg = |listen: Option<u16>, connect: Option<u16>| -> BusConfig {
        let mut c = zenoh_config(tag, listen, connect);
        c.zenoh.config_file = Some(file.clone());
        c
    };
    let (clock_bus, port) = open_listening(|p| cfg(Some(p), None), "clock");
    let (pc, qc) = (cfg(None, Some(port)), cfg(None, Some(port)));
    let talker = std::thread::spawn(move || {
        let bus = Bus::open(&pc, "p").expect("p bus");
        let mut node = Node::new(&bus, "p").expect("node");
        let mut svc = Talker(node.publisher(COMPASS).expect("pub"));
        run_participant(&mut node, &mut svc, Duration::from_secs(6)).map(|_| ())
    });
    let listener = std::thread::spawn(move || {
        let bus = Bus::open(&qc, "q").expect("q bus");
        let mut node = Node::new(&bus, "q").expect("node");
        let mut svc = Listener(node.subscriber(COMPASS).expect("sub"), Vec::new());
        let r = run_participant(&mut node, &mut svc, Duration::from_secs(6));
        (r.map(|_| ()), svc.1)
    });
    let mut clock = Clock::new(&clock_bus, 2, Duration::from_secs(4))
        .expect("clock")
        .with_names(["p", "q"]);
    let result = clock
        .run_lockstep(&RunSpec::new(20_000_000, 50))
        .map(|r| r.steps)
        .map_err(|e| e.to_string());
    let _ = talker.join().expect("talker thread");
    let (_, got) = listener.join().expect("listener thread");
    (result, got)
}

#[test]
fn the_clock_waits_for_routes_and_names_a_publisher_without_one() {
    // The peers find each other: the run goes through, every message of steps 0..48 seen.
    let (result, got) = run(true, "routes-ok");
    assert_eq!(result, Ok(50));
    let want: Vec<f32> = (0..49).map(|s| s as f32).collect();
    assert_eq!(got, want);

    // Without gossip the talker never learns the listener's subscription (a peer does not
    // route for others): the clock does not start, and says which route is missing.
    let (result, got) = run(false, "routes-none");
    let err = result.expect_err("the clock must not start without the route");
    assert!(
        err.contains("'p' publishes sensors/compass ('q' subscribes), no route yet"),
        "{err}"
    );
    assert!(got.is_empty(), "{got:?}");
}

/// A listener whose messages stay readable once the service has moved into the clock.
struct SharedListener(Subscriber<CompassHeading>, Arc<Mutex<Vec<f32>>>);
impl Service for SharedListener {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let got = self.0.drain(ctx.now_ns)?.iter().map(|m| m.heading_deg);
        self.1.lock().expect("lock").extend(got);
        Ok(())
    }
}

/// A talker and a listener over iceoryx2, one stepped on the clock's own thread
/// (`run_lockstep_hosting`, with or without `one_hop`), the other a participant on a
/// thread of its own.
fn hosted_run(host_talker: bool, one_hop: bool, tag: &str) -> (Result<u64, String>, Vec<f32>) {
    let (result, heard, _) = hosted_steps(host_talker, one_hop, 50, tag);
    (result, heard)
}

/// [`hosted_run`] for `steps` steps; also gives the steps the participant ran.
fn hosted_steps(
    host_talker: bool,
    one_hop: bool,
    steps: u64,
    tag: &str,
) -> (Result<u64, String>, Vec<f32>, u64) {
    let space = IoxSpace::new(tag);
    let cfg = space.config("hosted");
    let clock_bus = Bus::open(&cfg, "clock").expect("clock bus");
    let host_bus = Bus::open(&cfg, "host").expect("host bus");
    let heard = Arc::new(Mutex::new(Vec::new()));
    let (other_cfg, other_heard) = (cfg.clone(), Arc::clone(&heard));
    let other = std::thread::spawn(move || {
        let bus = Bus::open(&other_cfg, "other").expect("other bus");
        if host_talker {
            let mut node = Node::new(&bus, "q").expect("node");
            let sub = node.subscriber(COMPASS).expect("sub");
            let mut svc = SharedListener(sub, other_heard);
            run_participant(&mut node, &mut svc, Duration::from_secs(6)).map(|r| r.steps)
        } else {
            let mut node = Node::new(&bus, "p").expect("node");
            let mut svc = Talker(node.publisher(COMPASS).expect("pub"));
            run_participant(&mut node, &mut svc, Duration::from_secs(6)).map(|r| r.steps)
        }
    });
    let mut members: Vec<(Node, Box<dyn Service>)> = Vec::new();
    if host_talker {
        let node = Node::new(&host_bus, "p").expect("node");
        let svc = Talker(node.publisher(COMPASS).expect("pub"));
        members.push((node, Box::new(svc)));
    } else {
        let node = Node::new(&host_bus, "q").expect("node");
        let svc = SharedListener(node.subscriber(COMPASS).expect("sub"), Arc::clone(&heard));
        members.push((node, Box::new(svc)));
    }
    let mut clock = Clock::new(&clock_bus, 2, Duration::from_secs(4))
        .expect("clock")
        .with_names(["p", "q"]);
    let result = clock
        .run_lockstep_hosting(
            &RunSpec::new(20_000_000, steps),
            &mut members,
            one_hop,
            |_| Ok(false),
        )
        .map(|r| r.steps)
        .map_err(|e| e.to_string());
    let ran = other
        .join()
        .expect("participant thread")
        .expect("participant");
    let got = heard.lock().expect("lock").clone();
    (result, got, ran)
}

/// A hosted run of 50 steps, the host talking and then listening (`tag` names its rigs),
/// hears exactly the messages of steps 0..k-1 at step k: 49 messages, in order.
fn assert_hosted_runs_hear_every_earlier_step(one_hop: bool, tag: &str) {
    let want: Vec<f32> = (0..49).map(|k| k as f32).collect();
    for host_talker in [true, false] {
        let rig = format!("{tag}{}", if host_talker { "ht" } else { "hl" });
        let (result, got) = hosted_run(host_talker, one_hop, &rig);
        assert_eq!(
            result,
            Ok(50),
            "one_hop {one_hop}, host_talker {host_talker}"
        );
        assert_eq!(got, want, "one_hop {one_hop}, host_talker {host_talker}");
    }
}

#[test]
fn services_stepped_on_the_clocks_thread_see_and_are_seen_as_in_one_process() {
    // Step k hears what was published in steps 0..k-1: 49 messages over 50 steps, in order.
    assert_hosted_runs_hear_every_earlier_step(false, "");
}

#[test]
fn one_hop_steps_see_what_the_star_sees() {
    // Each process runs step k on the other's counts of step k-1 only: still exactly the
    // messages of steps 0..k-1, in order, whichever side talks.
    assert_hosted_runs_hear_every_earlier_step(true, "1");
    // A run of no steps ticks none, in one hop as in the star.
    for one_hop in [false, true] {
        let (result, got, ran) = hosted_steps(true, one_hop, 0, if one_hop { "1h0" } else { "h0" });
        assert_eq!((result, ran), (Ok(0), 0), "one_hop {one_hop}");
        assert!(got.is_empty(), "one_hop {one_hop}: {got:?}");
    }
}

/// A service that only answers.
struct Quiet;
impl Service for Quiet {
    fn step(&mut self, _: &StepCtx) -> Result<(), ServiceError> {
        Ok(())
    }
}

#[test]
fn one_hop_steps_take_a_process_whose_answers_come_out_of_order() {
    // The other process holds several members, each answering with a publisher of its
    // own, and may be a step ahead: the clock must keep a later step's answers that come
    // before the last of the step it waits for (iceoryx2 hands out several publishers'
    // samples in no promised order).
    let space = IoxSpace::new("1hg");
    let cfg = space.config("hosted");
    let clock_bus = Bus::open(&cfg, "clock").expect("clock bus");
    let host_bus = Bus::open(&cfg, "host").expect("host bus");
    let heard = Arc::new(Mutex::new(Vec::new()));
    let (other_cfg, other_heard) = (cfg.clone(), Arc::clone(&heard));
    let names = ["p", "q", "r", "s", "t"];
    let other = std::thread::spawn(move || {
        let bus = Bus::open(&other_cfg, "other").expect("other bus");
        let mut members: Vec<(Node, Box<dyn Service>)> = Vec::new();
        let node = Node::new(&bus, "q").expect("node");
        let sub = node.subscriber(COMPASS).expect("sub");
        members.push((node, Box::new(SharedListener(sub, other_heard))));
        for n in ["r", "s", "t"] {
            members.push((Node::new(&bus, n).expect("node"), Box::new(Quiet)));
        }
        run_group(&mut members, Duration::from_secs(6)).map(|_| ())
    });
    let node = Node::new(&host_bus, "p").expect("node");
    let svc = Talker(node.publisher(COMPASS).expect("pub"));
    let mut members: Vec<(Node, Box<dyn Service>)> = vec![(node, Box::new(svc))];
    let mut clock = Clock::new(&clock_bus, names.len(), Duration::from_secs(4))
        .expect("clock")
        .with_names(names);
    let result = clock
        .run_lockstep_hosting(&RunSpec::new(20_000_000, 200), &mut members, true, |_| {
            Ok(false)
        })
        .map(|r| r.steps)
        .map_err(|e| e.to_string());
    other
        .join()
        .expect("participant thread")
        .expect("participant");
    assert_eq!(result, Ok(200));
    let want: Vec<f32> = (0..199).map(|k| k as f32).collect();
    assert_eq!(*heard.lock().expect("lock"), want);
}
