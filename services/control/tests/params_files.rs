//! Every shipped parameter file parses and validates; bad values are rejected with messages
//! naming the file, the dotted key, the value and the expected range.

use std::path::{Path, PathBuf};

use sailbench_control::{ConfigError, ControllerConfig};
use sailbench_params::testing::{replace_key, toml_files};

fn params_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("params")
}

fn shipped() -> String {
    std::fs::read_to_string(params_dir().join("controller.toml")).unwrap()
}

#[test]
fn every_shipped_params_file_parses() {
    let files = toml_files(&params_dir());
    for path in &files {
        ControllerConfig::load(path).unwrap_or_else(|e| panic!("{e}"));
    }
    assert!(!files.is_empty(), "no params/*.toml found");
}

#[test]
fn shipped_controller_toml_holds_the_defaults() {
    let cfg = ControllerConfig::load(params_dir().join("controller.toml")).unwrap();
    assert_eq!(cfg, ControllerConfig::default());
    assert_eq!((cfg.pid.kp, cfg.pid.ki, cfg.pid.kd), (0.2, 0.1, 0.01));
    assert_eq!(cfg.motor.bound_deg, 30.0);
    assert_eq!(cfg.pid.max_rudder_deg, 40.0);
}

#[test]
fn every_key_in_the_shipped_file_has_a_comment() {
    let text = shipped();
    let lines: Vec<&str> = text.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim();
        if t.is_empty() || t.starts_with('#') || t.starts_with('[') {
            continue;
        }
        assert!(
            i > 0 && lines[i - 1].trim().starts_with('#'),
            "line {}: `{t}` has no comment above it",
            i + 1
        );
    }
}

/// The shipped file with the line setting `key` (its first) replaced by `new_line`.
fn with_line(key: &str, new_line: &str) -> String {
    replace_key(&shipped(), "", key, new_line)
}

fn err(text: &str) -> String {
    ControllerConfig::from_toml_str(text, "params/controller.toml")
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_values_are_rejected_with_their_messages() {
    let f = "params/controller.toml";
    let cases = [
        ("kp", "kp = -0.1", format!("{f}: key `pid.kp`: value -0.1: expected a finite number in [0, 100]")),
        ("ki", "ki = nan", format!("{f}: key `pid.ki`: value NaN: expected a finite number in [0, 100]")),
        ("kd", "kd = inf", format!("{f}: key `pid.kd`: value inf: expected a finite number in [0, 100]")),
        ("max_rudder_deg", "max_rudder_deg = 45.0", format!("{f}: key `pid.max_rudder_deg`: value 45: expected a finite number in (0, 40]")),
        ("left_base_deg", "left_base_deg = -41.0", format!("{f}: key `pid.left_base_deg`: value -41: expected a finite number in [-40, 40]")),
        ("assist_duty", "assist_duty = 1.5", format!("{f}: key `motor.assist_duty`: value 1.5: expected a finite number in (0, 1]")),
        ("bound_deg", "bound_deg = 0.0", format!("{f}: key `motor.bound_deg`: value 0: expected a finite number in (0, 180)")),
        ("middle_bar_x_m", "middle_bar_x_m = 7.5", format!("{f}: key `course.middle_bar_x_m`: value 7.5: expected a finite number in (1.3, 6.8), i.e. greater than course.left_bar_x_m and less than course.right_bar_x_m")),
        ("right_bar_x_m", "right_bar_x_m = 9.0", format!("{f}: key `course.right_bar_x_m`: value 9: expected a finite number in [0, 8]")),
        ("start_y_m", "start_y_m = 0.5", format!("{f}: key `course.start_y_m`: value 0.5: expected a finite number in (1, 10.5), i.e. between course.lower_bar_y_m and course.upper_bar_y_m")),
        ("theta_deg", "theta_deg = 90.0", format!("{f}: key `course.theta_deg`: value 90: expected a finite number in (0, 90)")),
        ("wind_from_deg", "wind_from_deg = -180.0", format!("{f}: key `course.wind_from_deg`: value -180: expected a finite number in (-180, 180]")),
        ("bar_hysteresis_m", "bar_hysteresis_m = 1.5", format!("{f}: key `course.bar_hysteresis_m`: value 1.5: expected a finite number in [0, 1.15), i.e. at least 0 and less than half the smallest bar spacing")),
    ];
    for (key, line, want) in cases {
        let got = err(&with_line(key, line));
        assert_eq!(got, want, "for `{line}`");
    }
}

#[test]
fn schema_errors_name_line_key_and_value() {
    let cases = [
        // Unknown key.
        (
            with_line("kp", "kpp = 0.2"),
            "params/controller.toml:",
            "pid.kpp",
            "unknown field `kpp`",
        ),
        // Wrong type.
        (
            with_line("kd", "kd = \"fast\""),
            "params/controller.toml:",
            "pid.kd",
            "invalid type",
        ),
        // Unknown table.
        (
            format!("{}\n[sail]\nx = 1\n", shipped()),
            "params/controller.toml:",
            "sail",
            "unknown field `sail`",
        ),
    ];
    for (text, file, key, msg) in cases {
        let e = ControllerConfig::from_toml_str(&text, "params/controller.toml").unwrap_err();
        let s = e.to_string();
        match &e {
            ConfigError::Parse { key: k, line, .. } => {
                assert_eq!(k, key, "{s}");
                assert!(*line > 0, "{s}");
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
        assert!(s.starts_with(file) && s.contains(msg), "{s}");
    }
    // Wrong type: the offending text is quoted as the value.
    let s = err(&with_line("kd", "kd = \"fast\""));
    assert!(s.contains("value `\"fast\"`"), "{s}");
    // Missing key.
    // (The shipped line carries its unit and source as a trailing comment.)
    let e = ControllerConfig::from_toml_str(&with_line("kd", ""), "p.toml");
    let s = e.unwrap_err().to_string();
    assert!(
        s.contains("key `pid.kd`") && s.contains("missing field `kd`"),
        "{s}"
    );
    // Syntax error.
    let s = err(&with_line("kp", "kp = = 1"));
    assert!(s.starts_with("params/controller.toml:"), "{s}");
}

#[test]
fn missing_file_names_the_file() {
    let e = ControllerConfig::load("params/does-not-exist.toml").unwrap_err();
    assert!(matches!(e, ConfigError::Io { .. }));
    assert!(e
        .to_string()
        .starts_with("params/does-not-exist.toml: cannot read"));
}
