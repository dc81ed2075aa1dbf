//! Test support for the crates' tests of the physics. Not part of the API.

/// The manoeuvre the dt-halving tests sail, at `t` seconds from the start: a beam reach
/// (heading setpoint 90, sail 42.5) until 20 s, close-hauled at 45 (sail 12.5) until 40 s,
/// then a tack to -45 (sail -12.5). Gives (heading setpoint, sail angle), degrees.
pub fn reach_then_tack(t: f64) -> (f64, f64) {
    match t {
        t if t < 20.0 => (90.0, 42.5),
        t if t < 40.0 => (45.0, 12.5),
        _ => (-45.0, -12.5),
    }
}
