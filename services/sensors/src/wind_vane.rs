//! The masthead wind vane: the apparent wind angle relative to the bow, as the vane swings to
//! it (a first-order lag) and with seeded white noise, read at a fixed rate, wrapped to
//! (-180, 180]. Angles as in CONVENTIONS.md: 0 = wind from dead ahead, positive = from
//! starboard.

use crate::rng::Noise;
use sailbench_geometry::angle::wrap180;
use serde::{Deserialize, Serialize};

/// The vane's imperfections and its output rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindVaneParams {
    /// Standard deviation of the white angle noise, degrees.
    pub noise_std_deg: f64,
    /// Time constant of the vane's swing to a new wind angle (first-order lag), s.
    pub time_constant_s: f64,
    /// Readings per second.
    pub rate_hz: f64,
}

impl Default for WindVaneParams {
    /// The shipped vane (no parameter file: these are its values).
    fn default() -> Self {
        Self {
            // estimate: a hobby masthead vane on a magnetic angle encoder (AS5600 class,
            // 0.1 deg resolution); what is left is the vane's flutter in the fans' turbulent
            // flow and the mast's roll, a few degrees. Plausible range [1, 5].
            noise_std_deg: 3.0,
            // estimate: a light vane's distance constant of about 0.5 m over the pool's
            // apparent wind of about 1.5 m/s (fans 1.2-1.4 m/s, the boat's speed on top):
            // 0.5 m / 1.5 m/s = 0.33 s. Plausible range [0.1, 1].
            time_constant_s: 0.3,
            // setting: 10 readings per second, the rate of the boat's power samples.
            rate_hz: 10.0,
        }
    }
}

/// The direction the apparent wind comes FROM relative to the bow, degrees, clockwise
/// (+ = from starboard), (-180, 180]: the true wind (its speed and the pool-frame direction
/// it blows FROM) less the boat's motion (heading; surge along the bow, sway to starboard),
/// at the boat's centre (the yaw rate's share at the masthead is left out).
pub fn apparent_wind_angle_deg(
    wind_speed_m_s: f64,
    wind_from_deg: f64,
    heading_deg: f64,
    surge_m_s: f64,
    sway_m_s: f64,
) -> f64 {
    // The air's velocity in the body frame (x to the bow, y to starboard): it moves toward
    // the direction opposite the one it comes from.
    let (s, c) = (wind_from_deg - heading_deg).to_radians().sin_cos();
    let (ax, ay) = (
        -wind_speed_m_s * c - surge_m_s,
        -wind_speed_m_s * s - sway_m_s,
    );
    wrap180((-ay).atan2(-ax).to_degrees())
}

/// The same direction as [`apparent_wind_angle_deg`], as the unit vector (sin, cos) of that
/// angle, which is what the vane swings along ([`WindVane::step_toward`]): no angle is taken
/// and turned back into a vector, and in dead calm it is (0, 1), the bow, as the angle's 0.
pub fn apparent_wind_dir(
    wind_speed_m_s: f64,
    wind_from_deg: f64,
    heading_deg: f64,
    surge_m_s: f64,
    sway_m_s: f64,
) -> (f64, f64) {
    let (s, c) = (wind_from_deg - heading_deg).to_radians().sin_cos();
    // Where the air comes from in the body frame: against its velocity.
    let (fx, fy) = (
        wind_speed_m_s * c + surge_m_s,
        wind_speed_m_s * s + sway_m_s,
    );
    let r = fx.hypot(fy);
    if r > 0.0 && r.is_finite() {
        (fy / r, fx / r)
    } else {
        (0.0, 1.0)
    }
}

/// A seeded wind vane.
#[derive(Debug, Clone)]
pub struct WindVane {
    p: WindVaneParams,
    period_ns: u64,
    next_ns: u64,
    /// Where the vane points, as a unit vector's (sin, cos), and when it was last fed.
    vane: Option<(f64, f64, u64)>,
    /// The lag's gain for the last interval between feeds (ns, gain): the step is fixed, so
    /// its exponential is taken once (the gain of 0 ns is 0).
    gain: (u64, f64),
    noise: Noise,
}

impl WindVane {
    /// A vane with its own noise stream.
    pub fn new(p: WindVaneParams, seed: u64) -> Self {
        Self {
            period_ns: (1e9 / p.rate_hz).round().max(1.0) as u64,
            next_ns: 0,
            vane: None,
            gain: (0, 0.0),
            noise: Noise::new(seed),
            p,
        }
    }

    /// Feeds the apparent wind angle at `now_ns` (degrees, any range); the vane swings
    /// toward it. Returns a reading when one is due at the vane's rate.
    pub fn step(&mut self, now_ns: u64, apparent_deg: f64) -> Option<f64> {
        self.step_toward(now_ns, apparent_deg.to_radians().sin_cos())
    }

    /// As [`WindVane::step`], with the apparent wind's direction as the unit vector (sin, cos)
    /// of its angle ([`apparent_wind_dir`]).
    pub fn step_toward(&mut self, now_ns: u64, (ts, tc): (f64, f64)) -> Option<f64> {
        let (s, c) = match self.vane {
            None => (ts, tc),
            Some((s, c, t)) => {
                let dt_ns = now_ns.saturating_sub(t);
                if self.gain.0 != dt_ns {
                    let dt = dt_ns as f64 * 1e-9;
                    let a = 1.0 - (-dt / self.p.time_constant_s.max(1e-9)).exp();
                    self.gain = (dt_ns, a);
                }
                let a = self.gain.1;
                (s + a * (ts - s), c + a * (tc - c))
            }
        };
        self.vane = Some((s, c, now_ns));
        if now_ns < self.next_ns {
            return None;
        }
        while self.next_ns <= now_ns {
            self.next_ns += self.period_ns;
        }
        let pointing = s.atan2(c).to_degrees();
        Some(wrap180(pointing + self.noise.normal(self.p.noise_std_deg)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STEP_NS: u64 = 20_000_000;

    #[test]
    fn the_apparent_wind_is_the_true_wind_at_rest_and_the_headwind_of_motion_in_calm() {
        // At rest: the true wind's direction relative to the bow.
        assert!((apparent_wind_angle_deg(1.3, 0.0, 90.0, 0.0, 0.0) + 90.0).abs() < 1e-9);
        assert!((apparent_wind_angle_deg(1.3, 30.0, -20.0, 0.0, 0.0) - 50.0).abs() < 1e-9);
        // In calm air, moving ahead: from dead ahead; sliding to starboard: from starboard.
        assert!(apparent_wind_angle_deg(0.0, 0.0, 45.0, 0.5, 0.0).abs() < 1e-9);
        assert!((apparent_wind_angle_deg(0.0, 0.0, 45.0, 0.0, 0.2) - 90.0).abs() < 1e-9);
        // A beam reach: the boat's speed draws the apparent wind forward.
        let beam = apparent_wind_angle_deg(1.3, 0.0, 90.0, 0.5, 0.0);
        let want = -(1.3f64).atan2(0.5).to_degrees();
        assert!((beam - want).abs() < 1e-9, "{beam} vs {want}");
    }

    #[test]
    fn the_apparent_wind_s_vector_is_its_angle_s() {
        for (w, from, hdg, u, v) in [
            (1.3, 0.0, 90.0, 0.0, 0.0),
            (1.3, 30.0, -20.0, 0.5, -0.1),
            (1.2, 170.0, 10.0, 0.4, 0.05),
            (0.0, 0.0, 45.0, 0.0, 0.2),
            (0.0, 0.0, 45.0, 0.0, 0.0),
        ] {
            let (s, c) = apparent_wind_dir(w, from, hdg, u, v);
            let (es, ec) = apparent_wind_angle_deg(w, from, hdg, u, v)
                .to_radians()
                .sin_cos();
            assert!(
                (s - es).abs() < 1e-12 && (c - ec).abs() < 1e-12,
                "{w} {from} {hdg}"
            );
        }
    }

    #[test]
    fn the_vane_lags_to_a_new_wind_with_its_time_constant_at_its_rate() {
        let p = WindVaneParams {
            noise_std_deg: 0.0,
            ..WindVaneParams::default()
        };
        let mut v = WindVane::new(p, 1);
        assert_eq!(v.step(0, 0.0), Some(0.0));
        // A step to 60 deg: after one time constant the vane is most of the way there.
        let mut readings = Vec::new();
        let steps = (p.time_constant_s * 1e9 / STEP_NS as f64).round() as u64;
        for k in 1..=steps {
            if let Some(r) = v.step(k * STEP_NS, 60.0) {
                readings.push(r);
            }
        }
        assert!(readings.windows(2).all(|w| w[1] > w[0]), "{readings:?}");
        let end = *readings.last().expect("readings");
        assert!(
            (30.0..52.0).contains(&end),
            "{end} after about one time constant"
        );
        // One second at 50 steps a second gives ten readings.
        let mut v = WindVane::new(p, 1);
        let n = (0..50)
            .filter(|k| v.step(k * STEP_NS, 10.0).is_some())
            .count();
        assert_eq!(n, 10);
        // Across the wrap: from 170 to -170 deg the short way, through 180.
        let mut v = WindVane::new(p, 1);
        v.step(0, 170.0);
        let r: Vec<f64> = (1..100)
            .filter_map(|k| v.step(k * STEP_NS, -170.0))
            .collect();
        assert!(r.iter().all(|a| a.abs() > 165.0), "{r:?}");
    }

    #[test]
    fn the_noise_has_the_vane_s_spread_and_its_own_stream() {
        let p = WindVaneParams::default();
        let mut v = WindVane::new(p, 9);
        let xs: Vec<f64> = (0..20_000u64)
            .filter_map(|k| v.step(k * STEP_NS, 45.0))
            .map(|a| a - 45.0)
            .collect();
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let std = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!(mean.abs() < 0.2, "{mean}");
        assert!((std - p.noise_std_deg).abs() < 0.15, "{std}");
        let mut a = WindVane::new(p, 9);
        let mut b = WindVane::new(p, 10);
        assert_ne!(a.step(0, 0.0), b.step(0, 0.0));
    }
}
