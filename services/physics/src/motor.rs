//! The two bow motors (left/right of the centre line).
//!
//! Thrust of each: `T = T_max * duty * clamp(1 - u / u_max, 0, 1)`; it falls
//! off linearly with surge speed and never reverses. The RIGHT motor sits to
//! starboard, so alone it turns the bow to PORT (counter-clockwise).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Motor geometry and thrust curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorParams {
    /// Static thrust of one motor at duty 1, N.
    pub max_thrust_n: f64,
    /// Surge speed at which thrust has fallen to zero, m/s.
    pub zero_thrust_speed_m_s: f64,
    /// Lateral offset of each propeller from the centre line, m.
    pub y_m: f64,
}

/// Thrust (N) of one motor at `duty` in [0, 1] and surge speed `u`.
#[inline]
pub fn thrust(p: &MotorParams, duty: f64, u: f64) -> f64 {
    let fall = (1.0 - u / p.zero_thrust_speed_m_s).clamp(0.0, 1.0);
    p.max_thrust_n * duty * fall
}

/// Body force `(X, Y, N)` of both motors.
#[inline]
pub fn motor_force(p: &MotorParams, duty_left: f64, duty_right: f64, u: f64) -> Vector3<f64> {
    let tl = thrust(p, duty_left, u);
    let tr = thrust(p, duty_right, u);
    // Yaw moment N = x*Fy - y*Fx; left at y = -y_m, right at y = +y_m.
    Vector3::new(tl + tr, 0.0, p.y_m * (tl - tr))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> MotorParams {
        MotorParams {
            max_thrust_n: 0.4,
            zero_thrust_speed_m_s: 1.5,
            y_m: 0.09,
        }
    }

    #[test]
    fn thrust_falls_with_speed_and_never_reverses() {
        let p = params();
        assert!((thrust(&p, 1.0, 0.0) - 0.4).abs() < 1e-12);
        assert!((thrust(&p, 1.0, 0.75) - 0.2).abs() < 1e-12);
        assert_eq!(thrust(&p, 1.0, 3.0), 0.0);
        assert_eq!(thrust(&p, 0.0, 0.0), 0.0);
    }

    #[test]
    fn right_motor_alone_gives_counter_clockwise_moment() {
        let f = motor_force(&params(), 0.0, 1.0, 0.0);
        assert!(f.z < 0.0 && f.x > 0.0);
        let f = motor_force(&params(), 1.0, 0.0, 0.0);
        assert!(f.z > 0.0);
    }
}
