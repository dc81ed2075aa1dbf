//! Angle helpers in the frame of the top-level `CONVENTIONS.md` (sections "Angles and wrap
//! ranges", "Heading and yaw rate"): degrees, heading 0 = +y, clockwise positive.

/// Wraps an angle in degrees to the half-open range (-180, 180].
///
/// Non-finite input is returned unchanged (NaN stays NaN) so callers can detect it.
///
/// ```
/// use sailbench_control::angle::wrap180;
/// assert_eq!(wrap180(190.0), -170.0);
/// assert_eq!(wrap180(-180.0), 180.0);
/// ```
pub fn wrap180(deg: f64) -> f64 {
    if !deg.is_finite() {
        return deg;
    }
    let w = deg.rem_euclid(360.0); // [0, 360)
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

/// Wraps an angle in degrees to [0, 360).
pub fn wrap360(deg: f64) -> f64 {
    if !deg.is_finite() {
        return deg;
    }
    let w = deg.rem_euclid(360.0);
    // rem_euclid can return 360.0 for tiny negative inputs through rounding.
    if w >= 360.0 {
        0.0
    } else {
        w
    }
}

/// Compass bearing (degrees, (-180, 180]) from `from` to `to`, both `(x, y)` in the pool frame:
/// 0 = toward +y, 90 = toward +x. Returns 0 when the points coincide.
///
/// ```
/// use sailbench_control::angle::bearing_deg;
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

/// Heading relative to the wind's FROM direction, signed (+ = right of the wind), (-180, 180].
/// This is the conventions' `theta_s`.
pub fn relative_to_wind(heading_deg: f64, wind_from_deg: f64) -> f64 {
    wrap180(heading_deg - wind_from_deg)
}

/// The paper's Phi (boom direction from the wind's FROM direction, clockwise) converted to the
/// sail angle relative to the hull, per the top-level `CONVENTIONS.md` (section "Sail angle
/// and Phi"):
/// `sail = -wrap180(Phi - theta_s - 180)`; + = boom out to starboard.
///
/// ```
/// use sailbench_control::angle::phi_to_sail_angle;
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
        assert_eq!(wrap180(0.0), 0.0);
        assert!(wrap180(f64::NAN).is_nan());
    }

    #[test]
    fn wrap360_edges() {
        assert_eq!(wrap360(-90.0), 270.0);
        assert_eq!(wrap360(360.0), 0.0);
        assert_eq!(wrap360(-1e-20), 0.0);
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
    }
}
