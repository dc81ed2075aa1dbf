//! Angle helpers (degrees).

/// Wraps degrees to `(-180, 180]`.
pub fn wrap180(deg: f64) -> f64 {
    let w = (deg + 180.0).rem_euclid(360.0) - 180.0;
    if w <= -180.0 {
        w + 360.0
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::wrap180;

    #[test]
    fn wraps_to_half_open_interval() {
        assert_eq!(wrap180(180.0), 180.0);
        assert_eq!(wrap180(-180.0), 180.0);
        assert_eq!(wrap180(190.0), -170.0);
        assert_eq!(wrap180(-190.0), 170.0);
        assert_eq!(wrap180(720.0), 0.0);
        assert!((wrap180(-0.5) + 0.5).abs() < 1e-12);
    }
}
