//! Every shipped parameter file parses; each kind of bad value is rejected
//! with a message naming the file, the key, the value and what was expected.

use sailbench_params::testing::{assert_mentions, rejection, replace_key};
use sailbench_physics::params::{BOAT_TOML, POOL_TOML};
use sailbench_physics::{BoatParams, EnvParams, Params, ParamsError};
use std::path::Path;

sailbench_params::shipped_params_tests!(BoatParams, EnvParams);

#[test]
fn the_params_folder_loads_as_the_compiled_in_copy() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("params");
    let from_disk = Params::load_dir(&dir).unwrap();
    assert_eq!(
        from_disk,
        Params::paper_defaults(),
        "embedded copy differs from the file"
    );
}

#[test]
fn defaults_match_the_paper() {
    let p = Params::paper_defaults();
    assert_eq!(p.boat.mass.mass_kg, 0.601);
    assert_eq!((p.env.pool.width_m, p.env.pool.length_m), (8.0, 12.0));
    assert!((1.2..=1.4).contains(&p.env.wind.mean_speed_m_s));
    assert_eq!(p.env.wind.from_deg, 0.0);
    assert_eq!(p.boat.rudder.max_angle_deg, 40.0);
}

fn boat_error(text: &str) -> (ParamsError, String) {
    let e = rejection::<BoatParams>(text);
    let msg = e.to_string();
    (e, msg)
}

#[test]
fn unknown_key_is_rejected_with_file_key_and_value() {
    let text = BOAT_TOML.replace("[hull]\n", "[hull]\nsurge_drag_typo = 0.3\n");
    let (e, msg) = boat_error(&text);
    assert!(matches!(e, ParamsError::UnknownKey { .. }), "{e:?}");
    assert_mentions(
        &msg,
        &[
            "params/boat.toml",
            "hull.surge_drag_typo",
            "0.3",
            "surge_linear_n_s_m",
        ],
    );
}

#[test]
fn unknown_table_is_rejected() {
    let text = format!("{BOAT_TOML}\n[keel]\narea_m2 = 0.01\n");
    let (e, msg) = boat_error(&text);
    assert!(matches!(e, ParamsError::UnknownKey { .. }), "{e:?}");
    assert_mentions(&msg, &["params/boat.toml", "keel"]);
}

#[test]
fn nan_is_rejected_with_the_expected_range() {
    let text = replace_key(BOAT_TOML, "", "mass_kg", "mass_kg = nan");
    let (e, msg) = boat_error(&text);
    assert!(matches!(e, ParamsError::NotFinite { .. }), "{e:?}");
    assert_mentions(
        &msg,
        &["params/boat.toml", "mass.mass_kg", "NaN", "(0, 20]"],
    );
}

#[test]
fn infinity_is_rejected() {
    let text = replace_key(BOAT_TOML, "", "area_m2", "area_m2 = inf");
    let (e, msg) = boat_error(&text);
    assert!(matches!(e, ParamsError::NotFinite { .. }), "{e:?}");
    assert_mentions(&msg, &["params/boat.toml", "sail.area_m2", "inf", "(0, 1]"]);
}

#[test]
fn wrong_type_is_rejected_with_key_value_and_type() {
    let text = replace_key(BOAT_TOML, "", "max_thrust_n", "max_thrust_n = \"strong\"");
    let (e, msg) = boat_error(&text);
    assert!(matches!(e, ParamsError::WrongType { .. }), "{e:?}");
    assert_mentions(
        &msg,
        &[
            "params/boat.toml",
            "motor.max_thrust_n",
            "\"strong\"",
            "f64",
        ],
    );
}

#[test]
fn out_of_range_is_rejected_with_key_value_and_range() {
    let text = replace_key(BOAT_TOML, "", "max_angle_deg", "max_angle_deg = 120.0");
    let (e, msg) = boat_error(&text);
    assert!(matches!(e, ParamsError::OutOfRange { .. }), "{e:?}");
    assert_mentions(
        &msg,
        &["params/boat.toml", "sail.max_angle_deg", "120", "(0, 90]"],
    );

    let text = replace_key(POOL_TOML, "", "dt_s", "dt_s = -0.01");
    let e = rejection::<EnvParams>(&text);
    assert_mentions(
        &e.to_string(),
        &["params/pool.toml", "sim.dt_s", "-0.01", "(0, 0.1]"],
    );
}

#[test]
fn nested_key_out_of_range_names_the_full_path() {
    let text = replace_key(BOAT_TOML, "", "stall_angle_deg", "stall_angle_deg = 75.0");
    let (_, msg) = boat_error(&text);
    assert_mentions(&msg, &["sail.aero.stall_angle_deg", "75", "(0, 60]"]);
}

#[test]
fn missing_key_is_rejected() {
    let text = BOAT_TOML
        .lines()
        .filter(|l| !l.starts_with("windage_cd "))
        .collect::<Vec<_>>()
        .join("\n");
    let (e, msg) = boat_error(&text);
    assert!(matches!(e, ParamsError::MissingKey { .. }), "{e:?}");
    assert_mentions(&msg, &["params/boat.toml", "windage_cd"]);
}

#[test]
fn syntax_error_names_file_and_line() {
    let text = replace_key(POOL_TOML, "", "width_m", "width_m = = 8");
    let e = rejection::<EnvParams>(&text);
    assert!(matches!(e, ParamsError::Syntax { .. }), "{e:?}");
    assert_mentions(&e.to_string(), &["params/pool.toml", "line"]);
}

/// The options' keys (issue 32 part 4) are checked like every other: a bad value names the
/// file, the key, the value and what was expected; a file without an option's table has the
/// option off.
#[test]
fn the_options_keys_are_validated_by_file_key_and_value() {
    type IsExpected = fn(&ParamsError) -> bool;
    let cases: [(&str, &str, &str, &[&str], IsExpected); 3] = [
        (
            "[windage_moment]",
            "side_area_m2",
            "side_area_m2 = -0.01",
            &["windage_moment.side_area_m2", "-0.01", "[0, 1]"],
            |e| matches!(e, ParamsError::OutOfRange { .. }),
        ),
        (
            "[sail.soft]",
            "luff_angle_deg",
            "luff_angle_deg = 25.0",
            &["sail.soft.luff_angle_deg", "25", "stall_angle_deg (20)"],
            |e| matches!(e, ParamsError::Invalid { .. }),
        ),
        (
            "[sail.soft]",
            "enabled",
            "enabled = \"yes\"",
            &["sail.soft.enabled", "\"yes\""],
            |e| matches!(e, ParamsError::WrongType { .. }),
        ),
    ];
    for (section, key, line, parts, ok) in cases {
        let (e, msg) = boat_error(&replace_key(BOAT_TOML, section, key, line));
        assert!(ok(&e), "{line}: {e:?}");
        assert_mentions(&msg, &["params/boat.toml"]);
        assert_mentions(&msg, parts);
    }

    let text = BOAT_TOML.replace("[windage_moment]\n", "[windage_moment]\ncentre_m = 0.1\n");
    let (e, msg) = boat_error(&text);
    assert!(matches!(e, ParamsError::UnknownKey { .. }), "{e:?}");
    assert_mentions(
        &msg,
        &["params/boat.toml", "windage_moment.centre_m", "centre_x_m"],
    );

    // Without the tables (an older boat file) both options are off.
    use sailbench_physics::ParamsFile;
    let start = BOAT_TOML.find("\n[windage_moment]").expect("options table");
    let older = BoatParams::from_toml_str(&BOAT_TOML[..start], "older.toml").expect("older");
    assert!(!older.windage_moment.enabled && !older.sail.soft.enabled);
    let shipped = Params::paper_defaults().boat;
    assert!(!shipped.windage_moment.enabled && !shipped.sail.soft.enabled);
}

/// The fan field's keys: a bank outside the pool, or an enabled field of no width, is
/// refused by file, key and value; the shipped pool file has the field off.
#[test]
fn the_fan_field_keys_are_validated_by_file_key_and_value() {
    let section = "[wind.fan_field]";
    let on = replace_key(POOL_TOML, section, "enabled", "enabled = true");
    for (text, key, line, value, range) in [
        (
            POOL_TOML,
            "bank_centre_x_m",
            "bank_centre_x_m = 9.5",
            "9.5",
            "[0, 8]",
        ),
        (
            on.as_str(),
            "bank_width_m",
            "bank_width_m = -1.0",
            "-1",
            "(0, 100]",
        ),
    ] {
        let e = rejection::<EnvParams>(&replace_key(text, section, key, line));
        assert!(matches!(e, ParamsError::OutOfRange { .. }), "{line}: {e:?}");
        let full_key = format!("wind.fan_field.{key}");
        assert_mentions(
            &e.to_string(),
            &["params/pool.toml", &full_key, value, range],
        );
    }
    assert!(!Params::paper_defaults().env.wind.fan_field.enabled);
}
