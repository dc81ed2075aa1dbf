//! Angles in the frame of the top-level `CONVENTIONS.md` (sections "Angles and wrap ranges",
//! "Heading and yaw rate", "Sail angle and Phi"): degrees unless the name says radians,
//! heading 0 = +y, clockwise positive.
//!
//! The wraps keep an angle already in range bit for bit (no round trip through `rem_euclid`,
//! which moves a small negative angle by an ulp), and pass NaN through so callers can find it.

use core::f64::consts::PI;

/// Wraps an angle in degrees to the half-open range (-180, 180].
///
/// ```
/// use sailbench_geometry::angle::wrap180;
/// assert_eq!(wrap180(190.0), -170.0);
/// assert_eq!(wrap180(-180.0), 180.0);
/// assert_eq!(wrap180(540.0), 180.0);
/// ```
#[inline]
pub fn wrap180(deg: f64) -> f64 {
    if deg > -180.0 && deg <= 180.0 {
        return deg;
    }
    let mut w = deg % 360.0;
    if w <= -180.0 {
        w += 360.0;
    } else if w > 180.0 {
        w -= 360.0;
    }
    w
}

/// Wraps an angle in degrees to [0, 360).
#[inline]
pub fn wrap360(deg: f64) -> f64 {
    let w = deg % 360.0;
    if w < 0.0 {
        // `w + 360.0` can round to 360.0 for a tiny negative w.
        let s = w + 360.0;
        if s >= 360.0 {
            0.0
        } else {
            s
        }
    } else {
        w
    }
}

/// Wraps an angle in radians to (-pi, pi].
#[inline]
pub fn wrap_pi(rad: f64) -> f64 {
    if rad > -PI && rad <= PI {
        return rad;
    }
    let mut w = rad % (2.0 * PI);
    if w <= -PI {
        w += 2.0 * PI;
    } else if w > PI {
        w -= 2.0 * PI;
    }
    w
}

/// Compass bearing (degrees, (-180, 180]) from `from` to `to`, both `(x, y)` in the pool frame:
/// 0 = toward +y, 90 = toward +x. Returns 0 when the points coincide.
///
/// ```
/// use sailbench_geometry::angle::bearing_deg;
/// assert!((bearing_deg((0.0, 0.0), (1.0, 0.0)) - 90.0).abs() < 1e-12);
/// assert!((bearing_deg((0.0, 0.0), (0.0, -1.0)) - 180.0).abs() < 1e-12);
/// ```
pub fn bearing_deg(from: (f64, f64), to: (f64, f64)) -> f64 {
    let dx = to.0 - from.0;
    let dy = to.1 - from.1;
    if dx == 0.0 && dy == 0.0 {
        return 0.0;
    }
    wrap180(dx.atan2(dy).to_degrees())
}

/// Heading relative to the wind's FROM direction, signed (+ = right of the wind), (-180, 180]:
/// the conventions' `theta_s`.
pub fn relative_to_wind(heading_deg: f64, wind_from_deg: f64) -> f64 {
    wrap180(heading_deg - wind_from_deg)
}

/// The paper's Phi (boom direction from the wind's FROM direction, clockwise) as the sail
/// angle relative to the hull: `sail = -wrap180(Phi - theta_s - 180)`; + = boom out to
/// starboard.
///
/// ```
/// use sailbench_geometry::angle::phi_to_sail_angle;
/// assert!((phi_to_sail_angle(135.0, 0.0) - 45.0).abs() < 1e-12);
/// ```
pub fn phi_to_sail_angle(phi_deg: f64, theta_s_deg: f64) -> f64 {
    -wrap180(phi_deg - theta_s_deg - 180.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn wrap180_edges() {
        assert_eq!(wrap180(180.0), 180.0);
        assert_eq!(wrap180(-180.0), 180.0);
        assert_eq!(wrap180(540.0), 180.0);
        assert_eq!(wrap180(181.0), -179.0);
        assert_eq!(wrap180(-181.0), 179.0);
        assert_eq!(wrap180(190.0), -170.0);
        assert_eq!(wrap180(-190.0), 170.0);
        assert_eq!(wrap180(730.0), 10.0);
        assert_eq!(wrap180(0.0), 0.0);
        assert!(wrap180(f64::NAN).is_nan());
        // In range, bit for bit.
        assert_eq!(wrap180(-0.1).to_bits(), (-0.1f64).to_bits());
    }

    #[test]
    fn wrap360_edges() {
        assert_eq!(wrap360(-90.0), 270.0);
        assert_eq!(wrap360(-10.0), 350.0);
        assert_eq!(wrap360(360.0), 0.0);
        assert_eq!(wrap360(-1e-20), 0.0);
    }

    #[test]
    fn wrap_pi_edges() {
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
        assert_eq!(wrap_pi(0.5), 0.5);
    }

    #[test]
    fn sail_angle_example_and_mirror() {
        // Heading 0, boom pointing 135 (south-east): out 45 to starboard.
        assert!((phi_to_sail_angle(135.0, 0.0) - 45.0).abs() < 1e-12);
        // Boom pointing 225 (south-west): out 45 to port.
        assert!((phi_to_sail_angle(225.0, 0.0) + 45.0).abs() < 1e-12);
        // Boom straight aft.
        assert!(phi_to_sail_angle(180.0, 0.0).abs() < 1e-12);
        // Heading +40 (right tacking), boom along the centre line aft (220).
        assert!(phi_to_sail_angle(220.0, 40.0).abs() < 1e-12);
    }

    #[test]
    fn bearing_quadrants() {
        assert!((bearing_deg((1.0, 1.0), (1.0, 5.0))).abs() < 1e-12);
        assert!((bearing_deg((1.0, 1.0), (0.0, 1.0)) + 90.0).abs() < 1e-12);
        assert!((bearing_deg((0.0, 0.0), (1.0, 1.0)) - 45.0).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn wrap180_in_range_and_congruent(a in -1.0e6f64..1.0e6) {
            let w = wrap180(a);
            prop_assert!(w > -180.0 && w <= 180.0);
            let k = ((a - w) / 360.0).round();
            prop_assert!((a - w - 360.0 * k).abs() < 1e-6);
            prop_assert_eq!(wrap180(w), w);
        }

        #[test]
        fn wrap360_in_range_and_congruent(a in -1.0e6f64..1.0e6) {
            let w = wrap360(a);
            prop_assert!((0.0..360.0).contains(&w));
            let k = ((a - w) / 360.0).round();
            prop_assert!((a - w - 360.0 * k).abs() < 1e-6);
        }
    }
}
