//! Plausibility of a received message: one check per message type, written beside the
//! message in its row of the `messages!` table (`messages.rs`), so every receiving adapter
//! asks the same question ("could a working publisher have sent this?") and a refusal names
//! the field, its value and what was expected. Here: the trait, the refusal and the helpers
//! the checks are written with.
//!
//! The checks are what a value can be held to without knowing the run: finite numbers,
//! the ranges the schema documents (rudders +-40 deg, sail +-90 deg, duties 0 to 1, headings
//! in [-180, 180]), known codes, bit masks and counters that stay within the schema's
//! topics, and a name that is UTF-8. A lie inside those bounds passes: a plausible compass
//! heading that is wrong cannot be told from a right one by the message alone
//! (docs/lying-pi.md says per topic what a lie can still do).

use crate::TOPIC_COUNT;

/// Why a message is implausible: the field, its value and what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct Implausible {
    /// The field's name.
    pub field: &'static str,
    /// Its value as received.
    pub value: String,
    /// What a working publisher sends.
    pub expected: String,
}

impl std::fmt::Display for Implausible {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "field {} = {}: expected {}",
            self.field, self.value, self.expected
        )
    }
}

impl std::error::Error for Implausible {}

/// The check of one message type (every message of the schema has one).
pub trait Plausible {
    /// `Ok` when a working publisher could have sent this message.
    fn check(&self) -> Result<(), Implausible>;
}

/// The rudder limit of the schema (`RudderCommand`), degrees.
pub const RUDDER_LIMIT_DEG: f32 = 40.0;
/// The sail limit of the schema (`SailCommand`), degrees.
pub const SAIL_LIMIT_DEG: f32 = 90.0;
/// Largest battery bus voltage a sample may carry, V (the boat's pack is far below).
pub const MAX_BUS_VOLTAGE_V: f32 = 60.0;
/// Largest current a sample may carry either way, A.
pub const MAX_CURRENT_A: f32 = 200.0;

pub(crate) fn bad(
    field: &'static str,
    value: impl std::fmt::Display,
    expected: impl Into<String>,
) -> Implausible {
    Implausible {
        field,
        value: value.to_string(),
        expected: expected.into(),
    }
}

pub(crate) fn finite32(field: &'static str, v: f32) -> Result<(), Implausible> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(bad(field, v, "a finite number"))
    }
}

pub(crate) fn finite64(field: &'static str, v: f64) -> Result<(), Implausible> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(bad(field, v, "a finite number"))
    }
}

pub(crate) fn within(
    field: &'static str,
    v: f32,
    lo: f32,
    hi: f32,
    unit: &str,
) -> Result<(), Implausible> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(bad(field, v, format!("a finite {unit} from {lo} to {hi}")))
    }
}

pub(crate) fn heading(field: &'static str, v: f64) -> Result<(), Implausible> {
    if v.is_finite() && (-180.0..=180.0).contains(&v) {
        Ok(())
    } else {
        Err(bad(
            field,
            v,
            "a finite heading in degrees from -180 to 180",
        ))
    }
}

/// Bits only for the schema's topics.
pub(crate) fn mask(field: &'static str, m: u32) -> Result<(), Implausible> {
    if TOPIC_COUNT >= 32 || m >> TOPIC_COUNT == 0 {
        Ok(())
    } else {
        Err(bad(
            field,
            format!("{m:#x}"),
            format!("bits only for the schema's {TOPIC_COUNT} topics"),
        ))
    }
}

/// Counters only in the slots of the schema's topics.
pub(crate) fn slots(field: &'static str, v: &[u64]) -> Result<(), Implausible> {
    match v.iter().skip(TOPIC_COUNT).position(|&n| n != 0) {
        None => Ok(()),
        Some(i) => Err(bad(
            field,
            format!("{} in slot {}", v[TOPIC_COUNT + i], TOPIC_COUNT + i),
            format!("0 past the schema's {TOPIC_COUNT} topics"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Header;
    use crate::{
        CameraFix, CompassHeading, EnergyTotals, EventKind, Heartbeat, MotorCommand, MotorFeedback,
        NavState, PowerSample, RudderCommand, RudderFeedback, RunEvent, SailCommand, SailFeedback,
        SailForce, StepDone, TruePose, TrueWind,
    };

    #[test]
    fn a_default_message_of_every_type_passes_but_a_heartbeat_needs_a_name() {
        assert!(TrueWind::default().check().is_ok());
        assert!(TruePose::default().check().is_ok());
        assert!(CameraFix::default().check().is_ok());
        assert!(CompassHeading::default().check().is_ok());
        assert!(RudderCommand::default().check().is_ok());
        assert!(RudderFeedback::default().check().is_ok());
        assert!(SailCommand::default().check().is_ok());
        assert!(SailFeedback::default().check().is_ok());
        assert!(SailForce::default().check().is_ok());
        assert!(MotorCommand::default().check().is_ok());
        assert!(MotorFeedback::default().check().is_ok());
        assert!(PowerSample::default().check().is_ok());
        assert!(EnergyTotals::default().check().is_ok());
        assert!(NavState::default().check().is_ok());
        assert!(RunEvent::default().check().is_ok());
        assert!(StepDone::default().check().is_ok());
        let e = Heartbeat::default().check().unwrap_err();
        assert_eq!(e.field, "node_name");
        let mut hb = Heartbeat::default();
        hb.node_name[..7].copy_from_slice(b"devices");
        assert!(hb.check().is_ok());
        hb.node_name[20] = b'x';
        assert!(hb.check().is_err(), "bytes after the padding");
    }

    #[test]
    fn refusals_name_field_value_and_expectation() {
        let c = CompassHeading {
            header: Header::default(),
            heading_deg: f32::NAN,
        };
        assert_eq!(
            c.check().unwrap_err().to_string(),
            "field heading_deg = NaN: expected a finite heading in degrees from -180 to 180"
        );
        let c = CompassHeading {
            heading_deg: 400.0,
            ..c
        };
        assert!(c.check().unwrap_err().to_string().contains("= 400"));
        let r = RudderFeedback {
            left_deg: 41.0,
            ..RudderFeedback::default()
        };
        let e = r.check().unwrap_err();
        assert_eq!((e.field, e.value.as_str()), ("left_deg", "41"));
        let m = MotorFeedback {
            left_duty: 0.5,
            armed: false,
            ..MotorFeedback::default()
        };
        assert_eq!(m.check().unwrap_err().field, "armed");
        let p = PowerSample {
            bus_voltage_v: 12.0,
            current_a: 1e9,
            power_w: 1.0,
            ..PowerSample::default()
        };
        assert_eq!(p.check().unwrap_err().field, "current_a");
        let ev = RunEvent {
            kind: 200,
            ..RunEvent::default()
        };
        assert_eq!(ev.check().unwrap_err().field, "kind");
        let ev = RunEvent {
            kind: EventKind::Failsafe.code(),
            value: 7.0,
            ..RunEvent::default()
        };
        assert_eq!(ev.check().unwrap_err().field, "value");
        let mut sd = StepDone {
            publishes: 1,
            ..StepDone::default()
        };
        sd.published[0] = 5;
        assert!(sd.check().is_ok());
        sd.published[3] = u64::MAX;
        assert_eq!(sd.check().unwrap_err().field, "published");
        sd.published[3] = 0;
        sd.published[31] = 1;
        assert!(sd.check().unwrap_err().value.contains("slot 31"));
        let sd = StepDone {
            publishes: 1 << 31,
            ..StepDone::default()
        };
        assert_eq!(sd.check().unwrap_err().field, "publishes");
    }
}
