//! Two real processes exchange messages over iceoryx2 and over zenoh on 127.0.0.1.

use crate::common;

use std::time::{Duration, Instant};

use common::*;
use sailbench_bus::{Bus, Node};
use sailbench_bus_schema::{CompassHeading, Header, COMPASS};

/// Publishes compass messages from this process until the child `sailbench echo` has
/// printed `count` of them and exited; returns the headings it printed.
fn exchange(bus: &Bus, mut echo: Guard, count: usize) -> Vec<f64> {
    let node = Node::new(bus, "test-compass").expect("node");
    let mut publisher = node.publisher(COMPASS).expect("publisher");
    let start = Instant::now();
    let mut i = 0u64;
    let child = echo.0.as_mut().expect("child");
    while child.try_wait().expect("try_wait").is_none() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "echo never finished"
        );
        publisher
            .publish(
                i * 1000,
                CompassHeading {
                    header: Header::default(),
                    heading_deg: 10.0 + i as f32,
                },
            )
            .expect("publish");
        i += 1;
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = echo.wait_output(Duration::from_secs(5));
    assert!(
        out.status.success(),
        "echo failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), count, "{text}");
    let headings: Vec<f64> = lines
        .iter()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).expect("json line");
            v["heading_deg"].as_f64().expect("heading_deg")
        })
        .collect();
    // Consecutive messages of one publisher, in order, none lost in between.
    for w in headings.windows(2) {
        assert_eq!(w[1] - w[0], 1.0, "{headings:?}");
    }
    headings
}

/// `sailbench echo` of five compass headings, on the bus that `bus` names.
fn echo_args(bus: Vec<String>) -> Vec<String> {
    let mut args = s(&[
        "echo",
        "sensors/compass",
        "--json",
        "--count",
        "5",
        "--duration-s",
        "30",
    ]);
    args.extend(bus);
    args
}

#[test]
fn iceoryx2_processes_exchange_messages() {
    let space = IoxSpace::new("twoproc");
    let echo = Guard::spawn(sailbench(&echo_args(space.flags("lab"))));
    let bus = Bus::open(&space.config("lab"), "test-compass").expect("bus");
    let h = exchange(&bus, echo, 5);
    assert!(h[0] >= 10.0);
}

#[test]
fn zenoh_processes_exchange_messages_on_loopback() {
    let (echo, port) = spawn_listening(
        |port| {
            let mut bus = s(&["--backend", "zenoh", "--rig", "lab", "--listen"]);
            bus.push(format!("tcp/127.0.0.1:{port}"));
            sailbench(&echo_args(bus))
        },
        Duration::from_secs(10),
    );
    // Connect now that the child listens.
    let bus = wait_for(Duration::from_secs(10), || {
        Bus::open(&zenoh_config("lab", None, Some(port)), "test-compass").ok()
    })
    .expect("zenoh peer of the echo process");
    let h = exchange(&bus, echo, 5);
    assert!(h[0] >= 10.0);
}
