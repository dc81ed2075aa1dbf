//! Semantic validation of the parameter structs and mapping of TOML errors to file, line,
//! dotted key and value.

use std::path::{Path, PathBuf};

use crate::config::{CourseConfig, MotorConfig, PidConfig, POOL_X_M, POOL_Y_M, RUDDER_LIMIT_DEG};
use crate::error::ConfigError;

pub(crate) fn validate_pid(c: &Check, p: &PidConfig) -> Result<(), ConfigError> {
    c.range("pid.kp", p.kp, Bound::Incl(0.0), Bound::Incl(100.0))?;
    c.range("pid.ki", p.ki, Bound::Incl(0.0), Bound::Incl(100.0))?;
    c.range("pid.kd", p.kd, Bound::Incl(0.0), Bound::Incl(100.0))?;
    c.range(
        "pid.pid_proportion",
        p.pid_proportion,
        Bound::Excl(0.0),
        Bound::Incl(100.0),
    )?;
    c.range(
        "pid.amplification",
        p.amplification,
        Bound::Excl(0.0),
        Bound::Incl(1000.0),
    )?;
    c.range(
        "pid.max_rudder_deg",
        p.max_rudder_deg,
        Bound::Excl(0.0),
        Bound::Incl(RUDDER_LIMIT_DEG),
    )?;
    let m = p.max_rudder_deg;
    for (key, v) in [
        ("pid.left_base_deg", p.left_base_deg),
        ("pid.middle_base_deg", p.middle_base_deg),
        ("pid.right_base_deg", p.right_base_deg),
    ] {
        c.range(key, v, Bound::Incl(-m), Bound::Incl(m))?;
    }
    c.range(
        "pid.setpoint_reset_deg",
        p.setpoint_reset_deg,
        Bound::Excl(0.0),
        Bound::Incl(180.0),
    )?;
    c.range(
        "pid.integral_rate_deg_s",
        p.integral_rate_deg_s,
        Bound::Incl(0.0),
        Bound::Incl(1000.0),
    )?;
    c.range(
        "pid.derivative_filter_s",
        p.derivative_filter_s,
        Bound::Incl(0.0),
        Bound::Incl(10.0),
    )
}

pub(crate) fn validate_motor(c: &Check, m: &MotorConfig) -> Result<(), ConfigError> {
    c.range(
        "motor.assist_duty",
        m.assist_duty,
        Bound::Excl(0.0),
        Bound::Incl(1.0),
    )?;
    c.range(
        "motor.bound_deg",
        m.bound_deg,
        Bound::Excl(0.0),
        Bound::Excl(180.0),
    )?;
    c.range(
        "motor.stale_after_s",
        m.stale_after_s,
        Bound::Excl(0.0),
        Bound::Incl(60.0),
    )
}

pub(crate) fn validate_course(c: &Check, k: &CourseConfig) -> Result<(), ConfigError> {
    let x = (Bound::Incl(0.0), Bound::Incl(POOL_X_M));
    let y = (Bound::Incl(0.0), Bound::Incl(POOL_Y_M));
    c.range("course.left_bar_x_m", k.left_bar_x_m, x.0, x.1)?;
    c.range("course.middle_bar_x_m", k.middle_bar_x_m, x.0, x.1)?;
    c.range("course.right_bar_x_m", k.right_bar_x_m, x.0, x.1)?;
    c.range("course.upper_bar_y_m", k.upper_bar_y_m, y.0, y.1)?;
    c.range("course.lower_bar_y_m", k.lower_bar_y_m, y.0, y.1)?;
    c.range("course.start_x_m", k.start_x_m, x.0, x.1)?;
    c.range("course.start_y_m", k.start_y_m, y.0, y.1)?;
    c.range(
        "course.middle_bar_x_m",
        k.middle_bar_x_m,
        Bound::Excl(k.left_bar_x_m),
        Bound::Excl(k.right_bar_x_m),
    )
    .map_err(|e| {
        c.relation(
            e,
            "greater than course.left_bar_x_m and less than course.right_bar_x_m",
        )
    })?;
    c.range(
        "course.upper_bar_y_m",
        k.upper_bar_y_m,
        Bound::Excl(k.lower_bar_y_m),
        Bound::Incl(POOL_Y_M),
    )
    .map_err(|e| c.relation(e, "greater than course.lower_bar_y_m"))?;
    c.range(
        "course.start_x_m",
        k.start_x_m,
        Bound::Excl(k.left_bar_x_m),
        Bound::Excl(k.right_bar_x_m),
    )
    .map_err(|e| c.relation(e, "between course.left_bar_x_m and course.right_bar_x_m"))?;
    c.range(
        "course.start_y_m",
        k.start_y_m,
        Bound::Excl(k.lower_bar_y_m),
        Bound::Excl(k.upper_bar_y_m),
    )
    .map_err(|e| c.relation(e, "between course.lower_bar_y_m and course.upper_bar_y_m"))?;
    c.range(
        "course.start_radius_m",
        k.start_radius_m,
        Bound::Excl(0.0),
        Bound::Incl(5.0),
    )?;
    c.range(
        "course.theta_deg",
        k.theta_deg,
        Bound::Excl(sailbench_geometry::THETA_MIN_DEG),
        Bound::Excl(sailbench_geometry::THETA_MAX_DEG),
    )?;
    c.range(
        "course.wind_from_deg",
        k.wind_from_deg,
        Bound::Excl(-180.0),
        Bound::Incl(180.0),
    )?;
    let spacing = (k.middle_bar_x_m - k.left_bar_x_m)
        .min(k.right_bar_x_m - k.middle_bar_x_m)
        .min(k.upper_bar_y_m - k.lower_bar_y_m);
    c.range(
        "course.bar_hysteresis_m",
        k.bar_hysteresis_m,
        Bound::Incl(0.0),
        Bound::Excl(spacing / 2.0),
    )
    .map_err(|e| c.relation(e, "at least 0 and less than half the smallest bar spacing"))?;
    c.range(
        "course.tack_end_error_deg",
        k.tack_end_error_deg,
        Bound::Excl(0.0),
        Bound::Excl(180.0),
    )
}

#[derive(Clone, Copy)]
enum Bound {
    Incl(f64),
    Excl(f64),
}

pub(crate) struct Check<'a> {
    pub(crate) file: &'a Path,
}

impl Check<'_> {
    /// Finite and within the bounds, else an `Invalid` error naming the range.
    fn range(&self, key: &str, v: f64, lo: Bound, hi: Bound) -> Result<(), ConfigError> {
        let ok_lo = match lo {
            Bound::Incl(b) => v >= b,
            Bound::Excl(b) => v > b,
        };
        let ok_hi = match hi {
            Bound::Incl(b) => v <= b,
            Bound::Excl(b) => v < b,
        };
        if v.is_finite() && ok_lo && ok_hi {
            return Ok(());
        }
        let (l, lv) = match lo {
            Bound::Incl(b) => ('[', b),
            Bound::Excl(b) => ('(', b),
        };
        let (h, hv) = match hi {
            Bound::Incl(b) => (']', b),
            Bound::Excl(b) => (')', b),
        };
        Err(ConfigError::Invalid {
            file: self.file.to_path_buf(),
            key: key.to_owned(),
            value: v.to_string(),
            expected: format!("a finite number in {l}{lv}, {hv}{h}"),
        })
    }

    /// Adds the named relation to a range error's expectation.
    fn relation(&self, e: ConfigError, what: &str) -> ConfigError {
        match e {
            ConfigError::Invalid {
                file,
                key,
                value,
                expected,
            } => ConfigError::Invalid {
                file,
                key,
                value,
                expected: format!("{expected}, i.e. {what}"),
            },
            other => other,
        }
    }
}

/// Maps a toml error to file, line, column, dotted key and offending text.
pub(crate) fn parse_error(text: &str, file: &Path, e: &toml::de::Error) -> ConfigError {
    let message = e.message().trim().to_owned();
    let Some(span) = e.span() else {
        return ConfigError::Parse {
            file: file.to_path_buf(),
            line: 0,
            column: 0,
            key: String::new(),
            value: String::new(),
            message,
        };
    };
    let start = span.start.min(text.len());
    let end = span.end.clamp(start, text.len());
    let before = &text[..start];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |s| s.chars().count()) + 1;
    let value: String = text[start..end]
        .lines()
        .next()
        .unwrap_or("")
        .chars()
        .take(60)
        .collect();
    let mut key = key_at_line(text, line);
    // A missing key is reported at its table: name the key itself.
    if let Some(name) = message
        .strip_prefix("missing field `")
        .and_then(|m| m.split('`').next())
    {
        key = if key.is_empty() {
            name.to_owned()
        } else {
            format!("{key}.{name}")
        };
    }
    ConfigError::Parse {
        file: PathBuf::from(file),
        line,
        column,
        key,
        value,
        message,
    }
}

/// Best-effort dotted key of the entry on 1-based `line`: the last `[table]` header above it
/// plus the bare key before `=`, or the header itself on a header line.
fn key_at_line(text: &str, line: usize) -> String {
    let mut table = String::new();
    for (i, raw) in text.lines().enumerate() {
        let l = raw.trim();
        if l.starts_with('[') {
            table = l
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim()
                .to_owned();
            if i + 1 == line {
                return table;
            }
            continue;
        }
        if i + 1 == line {
            let key = l
                .split('=')
                .next()
                .unwrap_or("")
                .trim()
                .trim_matches('"')
                .to_owned();
            return match (table.is_empty(), key.is_empty()) {
                (true, _) => key,
                (false, true) => table,
                (false, false) => format!("{table}.{key}"),
            };
        }
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_at_line_finds_table_and_key() {
        let t = "# c\n[pid]\nkp = 1\n\n[course]\n theta_deg = 3\n";
        assert_eq!(key_at_line(t, 3), "pid.kp");
        assert_eq!(key_at_line(t, 6), "course.theta_deg");
        assert_eq!(key_at_line(t, 5), "course");
    }
}
