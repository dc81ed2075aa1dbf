//! The shipped pin table parses; bad values are rejected with file, key, value, expected.

use sailbench_hal::rig::{ParamsError, PinTable};

const SHIPPED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/rigs/hybrid-sailboat-ii.toml");

#[test]
fn shipped_hybrid_sailboat_ii_table_parses_and_validates() {
    let t = PinTable::load(SHIPPED).expect("shipped table is valid");
    assert_eq!(t.i2c.bus, "/dev/i2c-1");
    assert_eq!(t.pca9685.address, 0x40);
    assert_eq!(t.pca9685.timing().prescale, 121);
    assert_eq!(t.ina219.address, 0x41);
    assert_eq!(t.compass.address, 0x28);
    assert_eq!(
        t,
        PinTable::hybrid_sailboat_ii().unwrap(),
        "embedded copy is the same file"
    );
}

/// Replaces `from` (which must occur once) in the shipped text and parses it.
fn parse_with(from: &str, to: &str) -> ParamsError {
    let text = PinTable::HYBRID_SAILBOAT_II_TOML;
    assert_eq!(text.matches(from).count(), 1, "{from:?} must occur once");
    PinTable::parse(&text.replace(from, to), "bad.toml").expect_err("must be rejected")
}

fn assert_invalid(err: ParamsError, want_key: &str, want_value: &str) {
    match &err {
        ParamsError::Invalid {
            file,
            key,
            value,
            expected,
        } => {
            assert_eq!(file, "bad.toml");
            assert_eq!(key, want_key);
            assert_eq!(value, want_value);
            assert!(!expected.is_empty());
            let msg = err.to_string();
            assert!(
                msg.contains("bad.toml") && msg.contains(want_key) && msg.contains(want_value),
                "{msg}"
            );
        }
        other => panic!("expected Invalid, got {other:?}"),
    }
}

#[test]
fn channel_above_15_is_rejected() {
    assert_invalid(
        parse_with("channel = 2\n", "channel = 16\n"),
        "pca9685.sail.channel",
        "16",
    );
}

#[test]
fn duplicate_channel_is_rejected() {
    assert_invalid(
        parse_with("channel = 4\n", "channel = 3\n"),
        "pca9685.right_esc.channel",
        "3",
    );
}

#[test]
fn nan_trim_is_rejected() {
    let text = PinTable::HYBRID_SAILBOAT_II_TOML.replacen("trim_deg = 0.0", "trim_deg = nan", 1);
    let err = PinTable::parse(&text, "bad.toml").unwrap_err();
    assert_invalid(err, "pca9685.left_rudder.trim_deg", "NaN");
}

#[test]
fn inverted_pulse_range_is_rejected() {
    let err = parse_with(
        "channel = 4\nstop_pulse_us = 1000.0\nfull_pulse_us = 2000.0",
        "channel = 4\nstop_pulse_us = 1000.0\nfull_pulse_us = 900.0",
    );
    assert_invalid(err, "pca9685.right_esc.full_pulse_us", "900");
}

#[test]
fn rudder_travel_below_the_mechanical_limit_is_rejected() {
    let text =
        PinTable::HYBRID_SAILBOAT_II_TOML.replacen("travel_deg = 40.0", "travel_deg = 30.0", 1);
    assert_invalid(
        PinTable::parse(&text, "bad.toml").unwrap_err(),
        "pca9685.left_rudder.travel_deg",
        "30",
    );
}

#[test]
fn address_collision_is_rejected() {
    assert_invalid(
        parse_with("address = 0x41", "address = 0x40"),
        "ina219.address",
        "0x40",
    );
}

#[test]
fn current_beyond_shunt_full_scale_is_rejected() {
    assert_invalid(
        parse_with(
            "max_expected_current_a = 3.2",
            "max_expected_current_a = 5.0",
        ),
        "ina219.max_expected_current_a",
        "5",
    );
}

#[test]
fn bno055_address_outside_its_two_is_rejected() {
    assert_invalid(
        parse_with("address = 0x28", "address = 0x30"),
        "compass.address",
        "0x30",
    );
}

#[test]
fn unknown_key_is_a_parse_error_naming_file_and_key() {
    let err = parse_with("[compass]\n", "[compass]\ncolour = \"red\"\n");
    let msg = err.to_string();
    assert!(matches!(err, ParamsError::UnknownKey { .. }), "{err}");
    assert!(msg.contains("bad.toml") && msg.contains("colour"), "{msg}");
}

#[test]
fn unknown_compass_kind_is_refused_naming_key_and_value() {
    let err = parse_with("kind = \"bno055\"", "kind = \"hmc5883l\"");
    assert_invalid(err, "compass.kind", "\"hmc5883l\"");
}

#[test]
fn missing_file_is_a_read_error_naming_it() {
    let err = PinTable::load("/nonexistent/rig.toml").unwrap_err();
    assert!(matches!(err, ParamsError::Read { .. }));
    assert!(err.to_string().contains("/nonexistent/rig.toml"));
}
