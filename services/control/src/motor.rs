//! Tack-assist motor rule (paper section III): during a tack, the bow motor that turns the bow
//! toward the new setpoint runs until the heading error falls to the bound angle (30 deg).

use serde::{Deserialize, Serialize};

use crate::config::MotorConfig;
use sailbench_geometry::angle::wrap180;

/// A bow motor. Per the top-level `CONVENTIONS.md` (section "Motors") the RIGHT motor alone
/// turns the bow to PORT (counter-clockwise, heading decreasing) and the LEFT motor to
/// starboard.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MotorSide {
    /// Left bow motor: turns the bow clockwise.
    Left,
    /// Right bow motor: turns the bow counter-clockwise.
    Right,
}

impl MotorSide {
    /// The motor that turns the bow toward a heading error `wrap180(setpoint - heading)`:
    /// positive (clockwise) -> `Left`, negative -> `Right`, zero -> `None`.
    pub fn toward(error_deg: f64) -> Option<MotorSide> {
        if error_deg > 0.0 {
            Some(MotorSide::Left)
        } else if error_deg < 0.0 {
            Some(MotorSide::Right)
        } else {
            None
        }
    }
}

/// The rule's input for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorInput {
    /// The assisting side while a tack is in progress (from the course controller), else `None`.
    pub tack: Option<MotorSide>,
    /// The tack's heading setpoint, degrees.
    pub setpoint_deg: f64,
    /// The latest heading, degrees, or `None` if there is none.
    pub heading_deg: Option<f64>,
    /// Age of that heading, seconds (caller's clock).
    pub heading_age_s: f64,
    /// Any fault reported for the motors or the boat: forces both off.
    pub fault: bool,
}

/// Duties for both motors, each in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorOutput {
    /// Left bow motor duty.
    pub left_duty: f64,
    /// Right bow motor duty.
    pub right_duty: f64,
}

/// The tack-assist rule. Stateless: no hysteresis beyond the bound (the paper's rule).
///
/// The assisting motor runs at `assist_duty` exactly when all hold:
/// - a tack is in progress (`input.tack` is `Some(side)`);
/// - there is no fault;
/// - the heading is present, finite and not older than `stale_after_s`;
/// - `|wrap180(setpoint - heading)| > bound_deg` (strictly);
/// - the error still points the way that motor turns the bow (`MotorSide::toward(error)` is
///   `side`): should the boat overshoot the setpoint by more than the bound, the motor does not
///   push it further away.
///
/// Otherwise both duties are 0.
#[derive(Debug, Clone)]
pub struct TackAssist {
    cfg: MotorConfig,
}

impl TackAssist {
    /// A rule with the given (already validated) parameters.
    pub fn new(cfg: MotorConfig) -> Self {
        Self { cfg }
    }

    /// The parameters in use.
    pub fn config(&self) -> &MotorConfig {
        &self.cfg
    }

    /// The motor duties for this step.
    pub fn step(&self, input: &MotorInput) -> MotorOutput {
        let off = MotorOutput::default();
        let Some(side) = input.tack else {
            return off;
        };
        if input.fault {
            return off;
        }
        let fresh = input.heading_age_s.is_finite()
            && input.heading_age_s >= 0.0
            && input.heading_age_s <= self.cfg.stale_after_s;
        let heading = match input.heading_deg {
            Some(h) if h.is_finite() && fresh => h,
            _ => return off,
        };
        if !input.setpoint_deg.is_finite() {
            return off;
        }
        let error = wrap180(input.setpoint_deg - heading);
        if error.abs() <= self.cfg.bound_deg || MotorSide::toward(error) != Some(side) {
            return off;
        }
        match side {
            MotorSide::Left => MotorOutput {
                left_duty: self.cfg.assist_duty,
                right_duty: 0.0,
            },
            MotorSide::Right => MotorOutput {
                left_duty: 0.0,
                right_duty: self.cfg.assist_duty,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rule() -> TackAssist {
        TackAssist::new(MotorConfig::default())
    }

    fn input(tack: Option<MotorSide>, sp: f64, hd: Option<f64>) -> MotorInput {
        MotorInput {
            tack,
            setpoint_deg: sp,
            heading_deg: hd,
            heading_age_s: 0.05,
            fault: false,
        }
    }

    #[test]
    fn right_motor_while_turning_to_port_beyond_bound() {
        // Tack from +40 to -40: the bow must turn counter-clockwise -> right motor.
        let o = rule().step(&input(Some(MotorSide::Right), -40.0, Some(40.0)));
        assert_eq!((o.left_duty, o.right_duty), (0.0, 0.6));
        let o = rule().step(&input(Some(MotorSide::Right), -40.0, Some(-9.0)));
        assert_eq!(o.right_duty, 0.6, "error 31 > 30");
        let o = rule().step(&input(Some(MotorSide::Right), -40.0, Some(-10.0)));
        assert_eq!(o, MotorOutput::default(), "error exactly 30 is off");
        let o = rule().step(&input(Some(MotorSide::Right), -40.0, Some(-20.0)));
        assert_eq!(o, MotorOutput::default());
    }

    #[test]
    fn left_motor_while_turning_to_starboard() {
        let o = rule().step(&input(Some(MotorSide::Left), 40.0, Some(-40.0)));
        assert_eq!((o.left_duty, o.right_duty), (0.6, 0.0));
        let o = rule().step(&input(Some(MotorSide::Left), 40.0, Some(15.0)));
        assert_eq!(o, MotorOutput::default());
    }

    #[test]
    fn bound_is_configurable() {
        let r = TackAssist::new(MotorConfig {
            bound_deg: 10.0,
            ..MotorConfig::default()
        });
        let o = r.step(&input(Some(MotorSide::Left), 40.0, Some(15.0)));
        assert_eq!(o.left_duty, 0.6);
    }

    #[test]
    fn off_outside_a_tack() {
        assert_eq!(
            rule().step(&input(None, -40.0, Some(90.0))),
            MotorOutput::default()
        );
    }

    #[test]
    fn off_on_missing_stale_or_fault() {
        let r = rule();
        assert_eq!(
            r.step(&input(Some(MotorSide::Right), -40.0, None)),
            MotorOutput::default()
        );
        let mut i = input(Some(MotorSide::Right), -40.0, Some(40.0));
        i.heading_age_s = 0.6;
        assert_eq!(r.step(&i), MotorOutput::default());
        i.heading_age_s = f64::NAN;
        assert_eq!(r.step(&i), MotorOutput::default());
        let mut i = input(Some(MotorSide::Right), -40.0, Some(40.0));
        i.fault = true;
        assert_eq!(r.step(&i), MotorOutput::default());
        let i = input(Some(MotorSide::Right), -40.0, Some(f64::NAN));
        assert_eq!(r.step(&i), MotorOutput::default());
    }

    #[test]
    fn off_when_overshot_past_the_setpoint() {
        // Right motor tack to -40, but the heading is already at -80 (40 past): error +40.
        let o = rule().step(&input(Some(MotorSide::Right), -40.0, Some(-80.0)));
        assert_eq!(o, MotorOutput::default());
    }

    #[test]
    fn wrap_across_180() {
        // Setpoint -170, heading 150: short way is 40 deg clockwise -> left motor.
        let o = rule().step(&input(Some(MotorSide::Left), -170.0, Some(150.0)));
        assert_eq!(o.left_duty, 0.6);
    }
}
