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
    let out = succeeded(echo.wait_output(Duration::from_secs(5)));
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

/// `sailbench echo` of `count` compass headings, on the bus that `bus` names.
fn echo_args(count: usize, bus: Vec<String>) -> Vec<String> {
    let mut args = s(&["echo", "sensors/compass", "--json", "--count"]);
    args.push(count.to_string());
    args.extend(s(&["--duration-s", "30"]));
    args.extend(bus);
    args
}

#[test]
fn iceoryx2_processes_exchange_messages() {
    let space = IoxSpace::new("twoproc");
    let echo = Guard::spawn(sailbench(&echo_args(5, space.flags("lab"))));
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
            sailbench(&echo_args(5, bus))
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

#[test]
fn a_segment_a_killed_process_left_unsized_does_not_hang_the_next_node() {
    // A process killed between making a segment's file and sizing it leaves the file at
    // size 0 and write-only; iceoryx2 0.10, cleaning up after the dead node, opens it and
    // waits for its size for ever when it may open a write-only file (as root, as in CI).
    use std::os::unix::fs::PermissionsExt as _;
    let space = IoxSpace::new("unsized");
    // Two processes connected by a topic: the STAr link publishes the fixes sent to it,
    // the echo prints them.
    let port = free_port();
    let udp = format!("127.0.0.1:{port}");
    let mut link = s(&["star-link", "--count", "1000000", "--duration-s", "30"]);
    link.extend(s(&["--udp", &udp]));
    link.extend(space.flags("lab"));
    let mut echo = s(&["echo", "star/fix", "--json", "--count", "1000000"]);
    echo.extend(s(&["--duration-s", "30"]));
    echo.extend(space.flags("lab"));
    let mut children = [
        Guard::spawn(sailbench(&link)),
        Guard::spawn(sailbench(&echo)),
    ];
    let tx = std::net::UdpSocket::bind("127.0.0.1:0").expect("udp");
    let connected = wait_for(Duration::from_secs(20), || {
        tx.send_to(b"2.5,6.25,0.8,77,4", ("127.0.0.1", port)).ok()?;
        std::thread::sleep(Duration::from_millis(50));
        (!space.shm_files(".connection").is_empty()).then_some(())
    });
    assert!(connected.is_some(), "the echo never connected to the link");
    for g in &mut children {
        let mut child = g.0.take().expect("child");
        child.kill().expect("SIGKILL");
        child.wait().expect("reap");
    }
    // Their connection, made to look as a kill before its sizing leaves it.
    let files = space.shm_files(".connection");
    assert!(!files.is_empty(), "the dead processes left no connection");
    for f in &files {
        let file = std::fs::OpenOptions::new()
            .write(true)
            .open(f)
            .expect("open");
        file.set_len(0).expect("truncate");
        std::fs::set_permissions(f, std::fs::Permissions::from_mode(0o200)).expect("chmod");
    }
    // A new node of the prefix cleans up after the dead ones as it is made.
    let (done, opened) = std::sync::mpsc::channel();
    let cfg = space.config("lab");
    std::thread::spawn(move || {
        let bus = Bus::open(&cfg, "after-the-kill").map(drop);
        let _ = done.send(bus.map_err(|e| e.to_string()));
    });
    let opened = opened
        .recv_timeout(Duration::from_secs(60))
        .expect("a node made after the killed processes never came back");
    opened.expect("open a bus after the killed processes");
    for f in &files {
        assert!(!f.exists(), "{} was left", f.display());
    }
}
