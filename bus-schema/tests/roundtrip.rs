//! Every message survives postcard and the envelope; no byte string makes a decoder panic.

use proptest::prelude::*;
use sailbench_bus_schema::wire::{self, DecodeError};
use sailbench_bus_schema::*;

/// Builds a message from arbitrary bytes (so every field, including bools and arrays, takes
/// random valid values), then checks encode -> decode -> encode is the identity on bytes.
fn roundtrip<M: Message>(seed: &[u8]) -> Result<(), TestCaseError> {
    let Ok((msg, _)) = postcard::take_from_bytes::<M>(seed) else {
        return Ok(());
    };
    let bytes = wire::encode(&msg);
    let back: M = wire::decode(&bytes).map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert_eq!(wire::encode(&back), bytes);
    Ok(())
}

/// The checks of one topic's message on `seed`: the roundtrip, and arbitrary bytes (alone and
/// behind a valid prefix) never panic its decoder.
fn check_topic<M: Message>(_: Topic<M>, seed: &[u8]) -> Result<(), TestCaseError> {
    roundtrip::<M>(seed)?;
    let mut framed = SCHEMA_FINGERPRINT.to_le_bytes().to_vec();
    framed.extend_from_slice(seed);
    let _ = wire::decode::<M>(&framed);
    let _ = wire::decode::<M>(seed);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    // Every topic of the schema, through `dispatch_topic!` (written from the topic list), so
    // a new topic is checked without an edit here.
    #[test]
    fn every_topic_s_message_roundtrips_and_no_bytes_panic_its_decoder(
        seed in proptest::collection::vec(any::<u8>(), 0..600)
    ) {
        for t in TOPICS {
            dispatch_topic!(t.index, |topic| check_topic(topic, &seed))
                .unwrap_or_else(|| panic!("{}: no dispatch arm", t.name))?;
        }
    }
}

#[test]
fn foreign_fingerprint_is_refused_with_both_fingerprints_named() {
    let msg = CompassHeading {
        header: Header::at(5),
        heading_deg: 12.5,
    };
    let mut bytes = wire::encode(&msg);
    bytes[0] ^= 0xff;
    let err = wire::decode::<CompassHeading>(&bytes).unwrap_err();
    assert!(matches!(err, DecodeError::Fingerprint { .. }));
    let text = err.to_string();
    assert!(
        text.contains(&format!("{SCHEMA_FINGERPRINT:016x}")),
        "{text}"
    );
}

#[test]
fn truncated_and_trailing_bytes_are_errors() {
    let msg = PowerSample {
        header: Header::at(1),
        bus_voltage_v: 8.1,
        current_a: 0.5,
        power_w: 4.05,
    };
    let bytes = wire::encode(&msg);
    assert!(matches!(
        wire::decode::<PowerSample>(&bytes[..bytes.len() - 1]),
        Err(DecodeError::Body { .. })
    ));
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(matches!(
        wire::decode::<PowerSample>(&longer),
        Err(DecodeError::Body { .. })
    ));
    assert!(matches!(
        wire::decode::<PowerSample>(&bytes[..3]),
        Err(DecodeError::TooShort { len: 3 })
    ));
}

#[test]
fn topic_names_are_unique_and_indexed_in_order() {
    for (i, t) in TOPICS.iter().enumerate() {
        assert_eq!(t.index, i);
        assert_eq!(topic_by_name(t.name).map(|x| x.index), Some(i));
        assert!(!t.fields.is_empty() && t.fields[0].name == "header");
    }
    assert_eq!(RUDDER_CMD.name(), "rudder/cmd");
}

#[test]
fn f32_fields_are_little_endian_on_the_wire() {
    // The documented byte format, checked: header varints, then the f32 bytes.
    let msg = CompassHeading {
        header: Header {
            time_ns: 300,
            seq: 1,
            source: 2,
        },
        heading_deg: 1.5,
    };
    let bytes = wire::encode(&msg);
    assert_eq!(&bytes[..8], &SCHEMA_FINGERPRINT.to_le_bytes());
    // 300 = 0b1_0010_1100 -> LEB128 0xac 0x02; then 1, 2.
    assert_eq!(&bytes[8..12], &[0xac, 0x02, 0x01, 0x02]);
    assert_eq!(&bytes[12..], &1.5f32.to_le_bytes());
}

#[test]
fn dispatch_topic_covers_every_topic() {
    for t in TOPICS {
        let name = dispatch_topic!(t.index, |topic| topic.name());
        assert_eq!(name, Some(t.name));
    }
    assert_eq!(dispatch_topic!(TOPIC_COUNT, |topic| topic.name()), None);
}
