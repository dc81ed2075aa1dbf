//! Every shipped parameter file parses and matches the paper; each kind of
//! bad value is rejected with a message naming file, key, value, expected.

use sailbench_params::testing::{assert_mentions, rejection, replace_key};
use sailbench_params::{ParamsFile, ShippedFile};
use sailbench_sensors::electrical_params::ELECTRICAL_TOML;
use sailbench_sensors::sensors_params::SENSORS_TOML;
use sailbench_sensors::star_params::STAR_TOML;
use sailbench_sensors::{ElectricalParams, ParamsError, SensorsParams, StarParams};

sailbench_params::shipped_params_tests!(StarParams, SensorsParams, ElectricalParams);

#[test]
fn defaults_match_the_paper() {
    let s = StarParams::shipped();
    assert_eq!(s.cameras.len(), 6);
    assert_eq!((s.pool.width_m, s.pool.length_m), (8.0, 12.0));
    let e = ElectricalParams::shipped();
    assert_eq!((e.battery.empty_v, e.battery.full_v), (7.8, 8.4));
    assert_eq!((e.ina219.bus_lsb_mv, e.ina219.shunt_lsb_uv), (4.0, 10.0));
    let n = SensorsParams::shipped();
    assert_eq!(
        (n.rudder_left.min_deg, n.rudder_left.max_deg),
        (-40.0, 40.0)
    );
    assert_eq!((n.sail.min_deg, n.sail.max_deg), (-90.0, 90.0));
}

#[test]
fn out_of_range_value_is_rejected() {
    let t = replace_key(ELECTRICAL_TOML, "[battery]", "empty_v", "empty_v = 8.6");
    let e = rejection::<ElectricalParams>(&t);
    assert!(matches!(e, ParamsError::OutOfRange { .. }), "{e:?}");
    assert_mentions(
        &e.to_string(),
        &[
            "params/electrical.toml",
            "battery.empty_v",
            "8.6",
            "[0, 8.4)",
        ],
    );
    let t = replace_key(SENSORS_TOML, "[rudder_left]", "max_deg", "max_deg = 45.0");
    let e = rejection::<SensorsParams>(&t);
    assert_mentions(
        &e.to_string(),
        &[
            "params/sensors.toml",
            "rudder_left.max_deg",
            "45",
            "[0, 40]",
        ],
    );
    let t = replace_key(
        STAR_TOML,
        "[detection]",
        "dropout_probability",
        "dropout_probability = 1.0",
    );
    let e = rejection::<StarParams>(&t);
    assert_mentions(
        &e.to_string(),
        &[
            "params/star.toml",
            "detection.dropout_probability",
            "1",
            "[0, 1)",
        ],
    );
}

#[test]
fn camera_key_errors_name_the_array_entry() {
    // Third camera (index 2): yaw out of range.
    let mut t = String::new();
    let mut n = -1;
    for l in STAR_TOML.lines() {
        if l.starts_with("[[cameras]]") {
            n += 1;
        }
        if n == 2 && l.starts_with("yaw_deg ") {
            t.push_str("yaw_deg = 200.0\n");
        } else {
            t.push_str(l);
            t.push('\n');
        }
    }
    let e = StarParams::from_toml_str(&t, "star.toml").unwrap_err();
    assert_mentions(
        &e.to_string(),
        &["star.toml", "cameras[2].yaw_deg", "200", "[-180, 180]"],
    );
    // Wrong type inside an array entry.
    let t = t.replace("yaw_deg = 200.0", "yaw_deg = \"north\"");
    let e = StarParams::from_toml_str(&t, "star.toml").unwrap_err();
    assert!(matches!(e, ParamsError::WrongType { .. }), "{e:?}");
    assert_mentions(
        &e.to_string(),
        &["star.toml", "cameras[2].yaw_deg", "\"north\"", "f64"],
    );
}

#[test]
fn non_finite_values_are_rejected() {
    for bad in ["nan", "inf", "-inf"] {
        let t = replace_key(
            SENSORS_TOML,
            "[compass]",
            "noise_std_deg",
            &format!("noise_std_deg = {bad}"),
        );
        let e = rejection::<SensorsParams>(&t);
        assert!(matches!(e, ParamsError::NotFinite { .. }), "{e:?}");
        assert_mentions(
            &e.to_string(),
            &["params/sensors.toml", "compass.noise_std_deg", "[0, 45]"],
        );
    }
}

#[test]
fn wrong_type_is_rejected() {
    let t = replace_key(
        ELECTRICAL_TOML,
        "[ina219]",
        "shunt_ohm",
        "shunt_ohm = \"0.1\"",
    );
    let e = rejection::<ElectricalParams>(&t);
    assert!(matches!(e, ParamsError::WrongType { .. }), "{e:?}");
    assert_mentions(
        &e.to_string(),
        &[
            "params/electrical.toml",
            "ina219.shunt_ohm",
            "\"0.1\"",
            "f64",
        ],
    );
    let t = replace_key(STAR_TOML, "[intrinsics]", "width_px", "width_px = 1280.5");
    let e = rejection::<StarParams>(&t);
    assert!(matches!(e, ParamsError::WrongType { .. }), "{e:?}");
    assert_mentions(
        &e.to_string(),
        &["params/star.toml", "intrinsics.width_px", "1280.5"],
    );
}

#[test]
fn unknown_and_missing_keys_are_rejected() {
    let t = replace_key(
        ELECTRICAL_TOML,
        "[load]",
        "motor_exponent",
        "motor_exponent = 1.5\nmotor_exponnent = 1.5",
    );
    let e = rejection::<ElectricalParams>(&t);
    assert!(matches!(e, ParamsError::UnknownKey { .. }), "{e:?}");
    assert_mentions(
        &e.to_string(),
        &[
            "params/electrical.toml",
            "load.motor_exponnent",
            "1.5",
            "motor_exponent",
        ],
    );
    let t = replace_key(SENSORS_TOML, "[sail]", "initial_deg", "");
    let e = rejection::<SensorsParams>(&t);
    assert!(matches!(e, ParamsError::MissingKey { .. }), "{e:?}");
    assert_mentions(&e.to_string(), &["params/sensors.toml", "initial_deg"]);
}

#[test]
fn views_that_leave_the_pool_uncovered_are_rejected() {
    let t = replace_key(STAR_TOML, "[intrinsics]", "focal_px", "focal_px = 1000.0");
    let e = rejection::<StarParams>(&t);
    assert!(matches!(e, ParamsError::Coverage { .. }), "{e:?}");
    assert_mentions(
        &e.to_string(),
        &["params/star.toml", "cameras", "seen by no camera", "cover"],
    );
}
