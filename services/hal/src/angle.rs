//! Angle helpers shared by the drivers: wrapping and clipping in degrees.

/// Wraps an angle in degrees to (-180, 180].
///
/// ```
/// use sailbench_hal::angle::wrap180;
/// assert_eq!(wrap180(190.0), -170.0);
/// assert_eq!(wrap180(-180.0), 180.0);
/// assert_eq!(wrap180(540.0), 180.0);
/// ```
pub fn wrap180(deg: f64) -> f64 {
    // rem_euclid gives [0, 360] (360 only by rounding of tiny negatives)
    let r = deg.rem_euclid(360.0);
    if r > 180.0 {
        r - 360.0
    } else {
        r
    }
}

/// Clips `value` to `[-limit, limit]`.
pub fn clip_symmetric(value: f64, limit: f64) -> f64 {
    value.clamp(-limit, limit)
}
