//! Boat state and controls.

use nalgebra::Vector6;

/// State of the boat. Position in the pool (world) frame, heading clockwise
/// from +y, velocities in the body frame (u forward, v starboard, r clockwise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoatState {
    /// World x (across the pool), m.
    pub x: f64,
    /// World y (along the pool, toward the fans), m.
    pub y: f64,
    /// Heading psi, radians, 0 = +y, clockwise positive, wrapped to (-pi, pi].
    pub heading_rad: f64,
    /// Surge velocity, m/s.
    pub u: f64,
    /// Sway velocity (to starboard), m/s.
    pub v: f64,
    /// Yaw rate (clockwise), rad/s.
    pub r: f64,
}

impl BoatState {
    /// A boat at rest at `(x, y)` heading `heading_deg`.
    pub fn at_rest(x: f64, y: f64, heading_deg: f64) -> Self {
        Self {
            x,
            y,
            heading_rad: sailbench_geometry::angle::wrap_pi(heading_deg.to_radians()),
            u: 0.0,
            v: 0.0,
            r: 0.0,
        }
    }

    /// Velocity over ground in the world frame `(vx, vy)`, m/s.
    #[inline]
    pub fn world_velocity(&self) -> (f64, f64) {
        let (s, c) = self.heading_rad.sin_cos();
        (self.u * s + self.v * c, self.u * c - self.v * s)
    }

    /// Sets `u, v` from a world-frame velocity.
    #[inline]
    pub fn set_world_velocity(&mut self, vx: f64, vy: f64) {
        let (s, c) = self.heading_rad.sin_cos();
        self.u = vx * s + vy * c;
        self.v = vx * c - vy * s;
    }

    /// Speed over ground, m/s.
    #[inline]
    pub fn speed_over_ground(&self) -> f64 {
        self.u.hypot(self.v)
    }

    /// Heading in degrees, (-180, 180].
    #[inline]
    pub fn heading_deg(&self) -> f64 {
        sailbench_geometry::angle::wrap180(self.heading_rad.to_degrees())
    }

    /// The state as `(x, y, psi, u, v, r)`.
    #[inline]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(self.x, self.y, self.heading_rad, self.u, self.v, self.r)
    }

    /// The state from `(x, y, psi, u, v, r)` (heading not wrapped).
    #[inline]
    pub fn from_vector(s: &Vector6<f64>) -> Self {
        Self {
            x: s[0],
            y: s[1],
            heading_rad: s[2],
            u: s[3],
            v: s[4],
            r: s[5],
        }
    }
}

/// Actuator commands held for one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Controls {
    /// Rudder angle, degrees, positive turns the bow to port; clamped to the
    /// mechanical limit.
    pub rudder_deg: f64,
    /// Sail (boom) angle relative to the hull, degrees, from the stern-ward
    /// centre line, positive = boom out to starboard; clamped to the servo range.
    pub sail_deg: f64,
    /// Left motor duty, [0, 1].
    pub motor_left: f64,
    /// Right motor duty, [0, 1].
    pub motor_right: f64,
}

impl Controls {
    /// Clamps every command to its range; NaN becomes 0 (rudder/sail
    /// centred, motor off).
    pub fn sanitized(&self, rudder_max_deg: f64, sail_max_deg: f64) -> Self {
        fn clean(v: f64, lo: f64, hi: f64) -> f64 {
            if v.is_nan() {
                0.0
            } else {
                v.clamp(lo, hi)
            }
        }
        Self {
            rudder_deg: clean(self.rudder_deg, -rudder_max_deg, rudder_max_deg),
            sail_deg: clean(self.sail_deg, -sail_max_deg, sail_max_deg),
            motor_left: clean(self.motor_left, 0.0, 1.0),
            motor_right: clean(self.motor_right, 0.0, 1.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The world-frame velocity of `s` is `(vx, vy)`, to 1e-12.
    fn world_velocity_is(s: &BoatState, (vx, vy): (f64, f64)) -> bool {
        let (x, y) = s.world_velocity();
        (x - vx).abs() < 1e-12 && (y - vy).abs() < 1e-12
    }

    #[test]
    fn world_velocity_round_trip_and_frames() {
        let mut s = BoatState::at_rest(1.0, 1.0, 90.0);
        s.u = 1.0;
        assert!(world_velocity_is(&s, (1.0, 0.0)));
        s.set_world_velocity(0.3, -0.2);
        assert!(world_velocity_is(&s, (0.3, -0.2)));
    }

    #[test]
    fn sway_is_to_starboard() {
        // Heading +y: starboard is +x.
        let mut s = BoatState::at_rest(1.0, 1.0, 0.0);
        s.v = 1.0;
        assert!(world_velocity_is(&s, (1.0, 0.0)));
    }

    #[test]
    fn controls_are_clamped_and_nan_safe() {
        let c = Controls {
            rudder_deg: 90.0,
            sail_deg: f64::NAN,
            motor_left: -1.0,
            motor_right: 2.0,
        }
        .sanitized(40.0, 90.0);
        assert_eq!(c.rudder_deg, 40.0);
        assert_eq!(c.sail_deg, 0.0);
        assert_eq!(c.motor_left, 0.0);
        assert_eq!(c.motor_right, 1.0);
    }
}
