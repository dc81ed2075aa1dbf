//! Angle helpers shared by the whole crate.

use core::f64::consts::PI;

/// Wraps an angle in radians to (-pi, pi].
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let mut w = a % (2.0 * PI);
    if w <= -PI {
        w += 2.0 * PI;
    } else if w > PI {
        w -= 2.0 * PI;
    }
    w
}

/// Wraps an angle in degrees to (-180, 180].
#[inline]
pub fn wrap180(a: f64) -> f64 {
    if a > -180.0 && a <= 180.0 {
        return a;
    }
    let mut w = a % 360.0;
    if w <= -180.0 {
        w += 360.0;
    } else if w > 180.0 {
        w -= 360.0;
    }
    w
}

/// Wraps an angle in degrees to [0, 360).
#[inline]
pub fn wrap360(a: f64) -> f64 {
    let w = a % 360.0;
    if w < 0.0 {
        // `w + 360.0` can round to 360.0 for tiny negative w.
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap180_range_and_examples() {
        assert_eq!(wrap180(180.0), 180.0);
        assert_eq!(wrap180(-180.0), 180.0);
        assert_eq!(wrap180(190.0), -170.0);
        assert_eq!(wrap180(-45.0), -45.0);
        assert_eq!(wrap180(720.0 + 10.0), 10.0);
    }

    #[test]
    fn wrap360_range() {
        assert_eq!(wrap360(-10.0), 350.0);
        assert_eq!(wrap360(360.0), 0.0);
        assert!(wrap360(-1e-20) < 360.0);
    }

    #[test]
    fn wrap_pi_range() {
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(0.5) - 0.5).abs() < 1e-15);
    }
}
