//! Angle helpers shared by the drivers: clipping in degrees (wrapping is
//! `sailbench_geometry::angle`, the one home of every wrap).

/// Clips `value` to `[-limit, limit]`.
pub fn clip_symmetric(value: f64, limit: f64) -> f64 {
    value.clamp(-limit, limit)
}
