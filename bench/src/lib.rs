//! The benchmarks behind `sailbench bench`: each measures the bench's own path and, in the
//! same run, a baseline (raw iceoryx2 and zenoh, the physics alone, a plain sleep loop, the
//! run unrecorded), and writes the figures and their ratios to a writer the caller gives
//! (standard output for the command), as text or as one JSON object. BENCHMARKS.md holds
//! the figures.

pub mod bus;
pub mod links;
pub mod physics;
pub mod record;
pub mod rt;

/// The median and the 99th percentile of `one_way` (nearest rank), ns; NaN of nothing.
pub fn percentiles(mut one_way: Vec<u64>) -> (f64, f64) {
    if one_way.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    one_way.sort_unstable();
    let at = |q: f64| one_way[((one_way.len() as f64 - 1.0) * q).round() as usize] as f64;
    (at(0.5), at(0.99))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_nearest_rank() {
        let v: Vec<u64> = (0..=100).rev().collect();
        assert_eq!(percentiles(v), (50.0, 99.0));
        assert_eq!(percentiles(vec![7]), (7.0, 7.0));
        let (a, b) = percentiles(Vec::new());
        assert!(a.is_nan() && b.is_nan());
    }
}
