//! Plausibility of a received message: one check per message type, here beside the
//! messages, so every receiving adapter asks the same question ("could a working publisher
//! have sent this?") and a refusal names the field, its value and what was expected.
//!
//! The checks are what a value can be held to without knowing the run: finite numbers,
//! the ranges the schema documents (rudders +-40 deg, sail +-90 deg, duties 0 to 1, headings
//! in [-180, 180]), known codes, bit masks and counters that stay within the schema's
//! topics, and a name that is UTF-8. A lie inside those bounds passes: a plausible compass
//! heading that is wrong cannot be told from a right one by the message alone
//! (docs/lying-pi.md says per topic what a lie can still do).

use crate::{
    CameraFix, CompassHeading, EnergyTotals, MotorCommand, MotorFeedback, NavState, PowerSample,
    RudderCommand, RudderFeedback, RunEvent, SailCommand, SailFeedback, SailForce, TruePose,
    TrueWind,
};
use crate::{
    ClockMode, ClockTick, EventKind, Heartbeat, Leg, NodeStateCode, RudderBase, StepDone,
    TOPIC_COUNT,
};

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

fn bad(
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

fn finite32(field: &'static str, v: f32) -> Result<(), Implausible> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(bad(field, v, "a finite number"))
    }
}

fn finite64(field: &'static str, v: f64) -> Result<(), Implausible> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(bad(field, v, "a finite number"))
    }
}

fn within(field: &'static str, v: f32, lo: f32, hi: f32, unit: &str) -> Result<(), Implausible> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(bad(field, v, format!("a finite {unit} from {lo} to {hi}")))
    }
}

fn heading(field: &'static str, v: f64) -> Result<(), Implausible> {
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
fn mask(field: &'static str, m: u32) -> Result<(), Implausible> {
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
fn slots(field: &'static str, v: &[u64]) -> Result<(), Implausible> {
    match v.iter().skip(TOPIC_COUNT).position(|&n| n != 0) {
        None => Ok(()),
        Some(i) => Err(bad(
            field,
            format!("{} in slot {}", v[TOPIC_COUNT + i], TOPIC_COUNT + i),
            format!("0 past the schema's {TOPIC_COUNT} topics"),
        )),
    }
}

impl Plausible for TrueWind {
    fn check(&self) -> Result<(), Implausible> {
        within("speed_m_s", self.speed_m_s, 0.0, 100.0, "speed in m/s")?;
        heading("from_deg", f64::from(self.from_deg))
    }
}

impl Plausible for TruePose {
    fn check(&self) -> Result<(), Implausible> {
        finite64("x_m", self.x_m)?;
        finite64("y_m", self.y_m)?;
        heading("heading_deg", self.heading_deg)?;
        finite64("surge_m_s", self.surge_m_s)?;
        finite64("sway_m_s", self.sway_m_s)?;
        finite64("yaw_rate_deg_s", self.yaw_rate_deg_s)
    }
}

impl Plausible for CameraFix {
    fn check(&self) -> Result<(), Implausible> {
        within("quality", self.quality, 0.0, 1.0, "quality")?;
        if self.camera > 5 && self.camera != 255 {
            return Err(bad(
                "camera",
                self.camera,
                "a camera from 0 to 5, or 255 for none",
            ));
        }
        if self.valid {
            finite32("x_m", self.x_m)?;
            finite32("y_m", self.y_m)?;
        }
        Ok(())
    }
}

impl Plausible for CompassHeading {
    fn check(&self) -> Result<(), Implausible> {
        heading("heading_deg", f64::from(self.heading_deg))
    }
}

impl Plausible for RudderCommand {
    fn check(&self) -> Result<(), Implausible> {
        let l = RUDDER_LIMIT_DEG;
        within("left_deg", self.left_deg, -l, l, "angle in degrees")?;
        within("right_deg", self.right_deg, -l, l, "angle in degrees")
    }
}

impl Plausible for RudderFeedback {
    fn check(&self) -> Result<(), Implausible> {
        let l = RUDDER_LIMIT_DEG;
        within("left_deg", self.left_deg, -l, l, "angle in degrees")?;
        within("right_deg", self.right_deg, -l, l, "angle in degrees")
    }
}

impl Plausible for SailCommand {
    fn check(&self) -> Result<(), Implausible> {
        let l = SAIL_LIMIT_DEG;
        within("angle_deg", self.angle_deg, -l, l, "angle in degrees")
    }
}

impl Plausible for SailFeedback {
    fn check(&self) -> Result<(), Implausible> {
        let l = SAIL_LIMIT_DEG;
        within("angle_deg", self.angle_deg, -l, l, "angle in degrees")
    }
}

impl Plausible for SailForce {
    fn check(&self) -> Result<(), Implausible> {
        finite32("fx_n", self.fx_n)?;
        finite32("fy_n", self.fy_n)
    }
}

impl Plausible for MotorCommand {
    fn check(&self) -> Result<(), Implausible> {
        within("left_duty", self.left_duty, 0.0, 1.0, "duty")?;
        within("right_duty", self.right_duty, 0.0, 1.0, "duty")
    }
}

impl Plausible for MotorFeedback {
    fn check(&self) -> Result<(), Implausible> {
        within("left_duty", self.left_duty, 0.0, 1.0, "duty")?;
        within("right_duty", self.right_duty, 0.0, 1.0, "duty")?;
        if !self.armed && (self.left_duty != 0.0 || self.right_duty != 0.0) {
            return Err(bad(
                "armed",
                format!(
                    "false with duties {} and {}",
                    self.left_duty, self.right_duty
                ),
                "duties 0 while disarmed (the failsafe holds the motors off)",
            ));
        }
        Ok(())
    }
}

impl Plausible for PowerSample {
    fn check(&self) -> Result<(), Implausible> {
        within(
            "bus_voltage_v",
            self.bus_voltage_v,
            0.0,
            MAX_BUS_VOLTAGE_V,
            "voltage in V",
        )?;
        let c = MAX_CURRENT_A;
        within("current_a", self.current_a, -c, c, "current in A")?;
        let p = MAX_BUS_VOLTAGE_V * MAX_CURRENT_A;
        within("power_w", self.power_w, -p, p, "power in W")
    }
}

impl Plausible for EnergyTotals {
    fn check(&self) -> Result<(), Implausible> {
        finite64("total_j", self.total_j)?;
        finite64("loop_j", self.loop_j)?;
        finite64("tack_j", self.tack_j)
    }
}

impl Plausible for NavState {
    fn check(&self) -> Result<(), Implausible> {
        finite32("heading_setpoint_deg", self.heading_setpoint_deg)?;
        finite32("heading_error_deg", self.heading_error_deg)?;
        if Leg::from_code(self.leg).is_none() {
            return Err(bad("leg", self.leg, "a Leg code"));
        }
        if RudderBase::from_code(self.rudder_base).is_none() {
            return Err(bad("rudder_base", self.rudder_base, "a RudderBase code"));
        }
        if !(-1..=1).contains(&self.tack_side) {
            return Err(bad("tack_side", self.tack_side, "-1, 0 or 1"));
        }
        Ok(())
    }
}

impl Plausible for RunEvent {
    fn check(&self) -> Result<(), Implausible> {
        let Some(kind) = EventKind::from_code(self.kind) else {
            return Err(bad("kind", self.kind, "an EventKind code"));
        };
        finite32("value", self.value)?;
        if kind == EventKind::Failsafe && self.value != 1.0 && self.value != 2.0 {
            return Err(bad(
                "value",
                self.value,
                "a failsafe trip code: 1 (command timeout) or 2 (link lost)",
            ));
        }
        Ok(())
    }
}

impl Plausible for Heartbeat {
    fn check(&self) -> Result<(), Implausible> {
        let end = self
            .node_name
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(self.node_name.len());
        let padded = self.node_name[end..].iter().all(|&b| b == 0);
        if end == 0 || !padded || std::str::from_utf8(&self.node_name[..end]).is_err() {
            return Err(bad(
                "node_name",
                format!("{:?}", String::from_utf8_lossy(&self.node_name)),
                "a UTF-8 name, zero padded",
            ));
        }
        if NodeStateCode::from_code(self.state).is_none() {
            return Err(bad("state", self.state, "a NodeStateCode"));
        }
        mask("publishes", self.publishes)?;
        mask("subscribes", self.subscribes)
    }
}

impl Plausible for ClockTick {
    fn check(&self) -> Result<(), Implausible> {
        if ClockMode::from_code(self.mode).is_none() {
            return Err(bad("mode", self.mode, "a ClockMode code"));
        }
        if self.dt_ns == 0 {
            return Err(bad("dt_ns", 0, "a step longer than 0 ns"));
        }
        slots("watermarks", &self.watermarks)
    }
}

impl Plausible for StepDone {
    fn check(&self) -> Result<(), Implausible> {
        mask("publishes", self.publishes)?;
        mask("subscribes", self.subscribes)?;
        mask("matched", self.matched)?;
        slots("published", &self.published)?;
        // A topic the node does not publish has no count.
        if let Some(i) =
            (0..TOPIC_COUNT).find(|&i| self.published[i] != 0 && self.publishes & (1 << i) == 0)
        {
            return Err(bad(
                "published",
                format!("{} on topic {i}", self.published[i]),
                "0 on a topic the node does not publish (bit unset in `publishes`)",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Header;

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
