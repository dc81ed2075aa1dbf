//! The close-hauled heading angle θ (the paper's sweep variable, 35–55°): the one range that
//! every place a θ comes in is checked against (a controller file's `course.theta_deg`, a
//! scenario's `runs.theta_deg`, `sail --theta`, an optimiser's lattice), so that no door
//! takes a θ another refuses.

/// The lowest θ, degrees, itself excluded: at 0 the boat would head straight into the wind.
pub const THETA_MIN_DEG: f64 = 0.0;
/// The highest θ, degrees, itself excluded: at 90 the boat is abeam of the wind, no longer
/// close-hauled.
pub const THETA_MAX_DEG: f64 = 90.0;
/// What a θ must be, in the words of an error message.
pub const THETA_EXPECTED: &str = "a close-hauled angle in (0, 90) degrees";

/// Whether `theta_deg` is a close-hauled angle: finite and strictly between
/// [`THETA_MIN_DEG`] and [`THETA_MAX_DEG`] (NaN is not).
pub fn theta_ok(theta_deg: f64) -> bool {
    theta_deg > THETA_MIN_DEG && theta_deg < THETA_MAX_DEG
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_ends_and_non_numbers_are_refused() {
        for t in [
            0.0,
            -0.0,
            90.0,
            -1.0,
            90.5,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            assert!(!theta_ok(t), "{t}");
        }
        for t in [f64::MIN_POSITIVE, 35.0, 40.0, 55.0, 89.999] {
            assert!(theta_ok(t), "{t}");
        }
    }
}
