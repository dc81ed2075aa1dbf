//! Garbage bytes, a foreign schema fingerprint and unknown topics are counted, reported and
//! dropped; the subscriber keeps working. A foreign schema on iceoryx2 is refused by name.

use crate::common;

use std::time::Duration;

use common::*;
use sailbench_bus::{Bus, BusError, DropReason, Node};
use sailbench_bus_schema::{wire, CompassHeading, Header, COMPASS, SCHEMA_FINGERPRINT};

#[test]
fn garbage_and_foreign_fingerprint_on_zenoh_are_counted_and_dropped() {
    let (rx_bus, tx_bus) = zenoh_pair("bad");
    let rx = Node::new(&rx_bus, "rx").expect("node");
    let tx = Node::new(&tx_bus, "tx").expect("node");
    let mut sub = rx.subscriber(COMPASS).expect("sub");
    let any = rx_bus.any_subscriber().expect("wildcard");
    let mut publisher = tx.publisher(COMPASS).expect("pub");

    // Wait until the link carries data.
    let first = publish_until_heard(
        Duration::from_secs(10),
        Duration::from_millis(30),
        |k| publisher.publish(k, CompassHeading::default()),
        || sub.try_recv().ok().flatten(),
    );
    assert!(first.is_some());
    while sub.try_recv().expect("recv").is_some() {}

    let good = CompassHeading {
        header: Header::at(5),
        heading_deg: 33.0,
    };
    let mut foreign = wire::encode(&good);
    foreign[..8].copy_from_slice(&(SCHEMA_FINGERPRINT ^ 1).to_le_bytes());
    for _ in 0..3 {
        tx_bus
            .put_raw("sensors/compass", vec![0xde, 0xad])
            .expect("garbage");
        tx_bus
            .put_raw("sensors/compass", foreign.clone())
            .expect("foreign");
    }
    tx_bus
        .put_raw("no/such/topic", vec![1, 2, 3])
        .expect("unknown");
    publisher.publish(99, good).expect("good");

    let got = wait_for(Duration::from_secs(10), || sub.try_recv().expect("recv"));
    let got = got.expect("the good message after the bad ones");
    assert_eq!(got.heading_deg, 33.0);
    assert!(
        sub.try_recv().expect("recv").is_none(),
        "bad payloads were delivered"
    );
    let stats = rx_bus.stats();
    assert_eq!(stats.count(DropReason::Undecodable, "sensors/compass"), 3);
    assert_eq!(
        stats.count(DropReason::SchemaMismatch, "sensors/compass"),
        3
    );

    // The wildcard subscriber sees the unknown key and counts it.
    let unknown = wait_for(Duration::from_secs(5), || {
        let _ = any.recv_timeout(Duration::from_millis(50));
        (stats.count(DropReason::UnknownTopic, "no/such/topic") > 0).then_some(())
    });
    assert!(unknown.is_some(), "unknown topic not counted");
}

#[test]
fn foreign_schema_on_iceoryx2_is_refused_with_both_fingerprints() {
    use iceoryx2::prelude::*;
    use iceoryx2::service::attribute::{AttributeKey, AttributeValue};
    let space = IoxSpace::new("foreign");
    let cfg = space.config("bad");
    let config = sailbench_bus::iceoryx_config(&cfg.iceoryx2).expect("config");
    // A peer from another build created the service with its own fingerprint.
    let node = NodeBuilder::new()
        .config(&config)
        .create::<ipc_threadsafe::Service>()
        .expect("node");
    let key = AttributeKey::new(b"sailbench.schema").expect("key");
    let value = AttributeValue::new(b"00000000deadbeef").expect("value");
    let _service = node
        .service_builder(&"sailbench/bad/sensors/compass".try_into().expect("name"))
        .publish_subscribe::<CompassHeading>()
        .max_publishers(8)
        .max_subscribers(16)
        .max_nodes(64)
        .subscriber_max_buffer_size(256)
        .history_size(0)
        .create_with_attributes(
            &AttributeSpecifier::new()
                .define(&key, &value)
                .expect("define"),
        )
        .expect("foreign service");

    let bus = Bus::open(&cfg, "ours").expect("bus");
    let ours = sailbench_bus::Node::new(&bus, "ours").expect("node");
    let err = ours
        .subscriber(COMPASS)
        .expect_err("must refuse a foreign schema");
    assert!(matches!(err, BusError::SchemaMismatch { .. }), "{err:?}");
    let text = err.to_string();
    assert!(text.contains("sensors/compass"), "{text}");
    assert!(
        text.contains(&format!("{SCHEMA_FINGERPRINT:016x}")),
        "{text}"
    );
    // Other topics still work.
    assert!(ours.subscriber(sailbench_bus_schema::RUDDER_CMD).is_ok());
}

#[test]
fn a_put_on_a_wildcard_key_is_dropped_and_counted_by_the_topic_subscriber() {
    use sailbench_bus_schema::{MotorCommand, MOTOR_CMD};
    let (rx_bus, tx_bus) = zenoh_pair("wild");
    let rx = Node::new(&rx_bus, "rx").expect("node");
    let tx = Node::new(&tx_bus, "motor").expect("node");
    let mut sub = rx.subscriber(MOTOR_CMD).expect("sub");
    let mut publisher = tx.publisher(MOTOR_CMD).expect("pub");
    let cmd = |duty: f32| MotorCommand {
        header: Header::at(7),
        left_duty: duty,
        right_duty: 0.0,
    };
    // Wait until the link carries data.
    let first = publish_until_heard(
        Duration::from_secs(10),
        Duration::from_millis(30),
        |_| publisher.publish(1, cmd(0.0)),
        || sub.try_recv().ok().flatten(),
    );
    assert!(first.is_some());
    while sub.try_recv().expect("recv").is_some() {}

    // A well-formed command (right fingerprint, the controller's node id) on keys that
    // match the subscriber's without being its topic.
    let mut forged = cmd(0.777);
    forged.header.source = tx.id();
    let bytes = wire::encode(&forged);
    let wild = ["motor/*", "*/cmd", "**", "motor/**", "mo$*/cmd"];
    for key in wild {
        tx_bus.put_raw(key, bytes.clone()).expect("wildcard put");
    }
    publisher.publish(99, cmd(0.25)).expect("good");
    let got = wait_for(Duration::from_secs(10), || sub.try_recv().expect("recv"))
        .expect("the good command after the forged ones");
    assert_eq!(
        got.left_duty, 0.25,
        "a forged command was delivered: {got:?}"
    );
    assert!(sub.try_recv().expect("recv").is_none(), "forged delivered");
    assert_eq!(
        rx_bus.stats().count(DropReason::KeyMismatch, "motor/cmd"),
        wild.len() as u64,
        "{:?}",
        rx_bus.stats().snapshot()
    );
}

#[test]
fn a_process_asked_to_keep_an_unknown_topic_names_it_and_does_not_start() {
    run_refused(
        &s(&["node", "course", "--keep-local", "nav/state,nav/nope"]),
        Duration::from_secs(30),
        &["--keep-local \"nav/nope\"", "not a topic of the schema"],
    );
}
