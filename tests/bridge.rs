//! iceoryx2 -> bridge -> zenoh -> bridge -> iceoryx2: every message arrives exactly once,
//! in order, and nothing echoes back.

use crate::common;

use std::time::Duration;

use common::*;
use sailbench_bus::{Bus, Node};
use sailbench_bus_schema::{Header, RudderCommand, SailCommand, RUDDER_CMD, SAIL_CMD};

fn bridge_args(space: &IoxSpace, name: &str, zenoh: &[String]) -> Vec<String> {
    let mut a = s(&[
        "bridge",
        "--duration-s",
        "60",
        "--topics",
        "rudder/cmd,sail/cmd",
        "--name",
        name,
    ]);
    a.extend(space.flags("pool"));
    a.extend_from_slice(zenoh);
    a
}

#[test]
fn topic_crosses_two_bridges_exactly_once() {
    let (pc, pi) = (IoxSpace::new("bridgepc"), IoxSpace::new("bridgepi"));
    let (_b1, port) = spawn_listening(
        |port| {
            let ep = format!("tcp/127.0.0.1:{port}");
            sailbench(&bridge_args(&pc, "bridge-pc", &["--listen".into(), ep]))
        },
        Duration::from_secs(20),
    );
    let ep = format!("tcp/127.0.0.1:{port}");
    let _b2 = Guard::spawn(sailbench(&bridge_args(
        &pi,
        "bridge-pi",
        &["--connect".into(), ep],
    )));

    let pc_bus = Bus::open(&pc.config("pool"), "test-pc").expect("pc bus");
    let pi_bus = Bus::open(&pi.config("pool"), "test-pi").expect("pi bus");
    let pc_node = Node::new(&pc_bus, "test-pc").expect("node");
    let pi_node = Node::new(&pi_bus, "test-pi").expect("node");
    let mut sail_pub = pc_node.publisher(SAIL_CMD).expect("pub");
    let mut sail_sub = pi_node.subscriber(SAIL_CMD).expect("sub");
    let mut cmd_pub = pc_node.publisher(RUDDER_CMD).expect("pub");
    let mut far = pi_node.subscriber(RUDDER_CMD).expect("sub");
    let mut near = pc_node.subscriber(RUDDER_CMD).expect("sub");

    // Warm up on another topic until the whole path forwards.
    let warm = SailCommand {
        angle_deg: 1.0,
        ..SailCommand::default()
    };
    let ready = publish_until_heard(
        Duration::from_secs(20),
        Duration::from_millis(40),
        |i| sail_pub.publish(i, warm),
        || sail_sub.try_recv().ok().flatten(),
    );
    assert!(ready.is_some(), "the bridges never forwarded sail/cmd");

    const N: u64 = 200;
    for k in 0..N {
        let angle = k as f32 * 0.1;
        cmd_pub
            .publish(
                1_000 + k,
                RudderCommand {
                    header: Header::default(),
                    left_deg: angle,
                    right_deg: -angle,
                },
            )
            .expect("publish");
        if k % 20 == 0 {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    let mut got = Vec::new();
    wait_for(Duration::from_secs(20), || {
        while let Some(m) = far.try_recv().expect("recv") {
            got.push(m);
        }
        (got.len() as u64 >= N).then_some(())
    });
    // Stragglers (duplicates, echoes) would show up within this extra wait.
    std::thread::sleep(Duration::from_millis(700));
    while let Some(m) = far.try_recv().expect("recv") {
        got.push(m);
    }
    assert_eq!(got.len() as u64, N, "exactly once on the far side");
    for (k, m) in got.iter().enumerate() {
        assert_eq!(
            m.header.seq, k as u64,
            "in order, headers forwarded untouched"
        );
        assert_eq!(m.header.time_ns, 1_000 + k as u64);
        assert_eq!(m.header.source, pc_node.id());
    }
    let mut mine = 0u64;
    while let Some(m) = near.try_recv().expect("recv") {
        assert_eq!(m.header.source, pc_node.id());
        mine += 1;
    }
    assert_eq!(mine, N, "nothing came back to the publishing side");
}
