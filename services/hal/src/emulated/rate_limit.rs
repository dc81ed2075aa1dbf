//! Slew-rate limiting of emulated servo positions.

/// Moves `actual` toward `target` by at most `rate_per_s * dt_s`; an infinite rate (or
/// a non-positive one, meaning "no limit") jumps straight to the target.
///
/// ```
/// use sailbench_hal::emulated::slew_toward;
/// assert_eq!(slew_toward(0.0, 40.0, 100.0, 0.1), 10.0);
/// assert_eq!(slew_toward(35.0, 40.0, 100.0, 0.1), 40.0);
/// assert_eq!(slew_toward(0.0, -40.0, f64::INFINITY, 0.01), -40.0);
/// ```
pub fn slew_toward(actual: f64, target: f64, rate_per_s: f64, dt_s: f64) -> f64 {
    if !rate_per_s.is_finite() || rate_per_s <= 0.0 {
        return target;
    }
    let step = rate_per_s * dt_s.max(0.0);
    actual + (target - actual).clamp(-step, step)
}
