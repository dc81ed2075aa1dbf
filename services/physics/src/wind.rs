//! The fans' wind field: a mean wind from a configurable direction (default
//! from +y toward -y), an optional linear variation across and along the
//! pool, and seeded gusts in speed and direction (two Ornstein-Uhlenbeck
//! processes advanced once per fixed step).

use crate::pool::PoolParams;
use nalgebra::Vector2;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Wind field parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindParams {
    /// Mean wind speed at the pool centre, m/s.
    pub mean_speed_m_s: f64,
    /// Compass direction the wind blows FROM, degrees (0 = from +y).
    pub from_deg: f64,
    /// Relative speed change from the centre to the x = width wall (linear,
    /// the x = 0 wall gets the opposite sign), fraction.
    pub cross_variation: f64,
    /// Relative speed change from the centre to the fans' end y = length
    /// (linear, the far end gets the opposite sign), fraction.
    pub along_variation: f64,
    /// Stationary standard deviation of the gust speed, m/s (0 = no gusts).
    pub gust_speed_sigma_m_s: f64,
    /// Correlation time of the gust speed, s.
    pub gust_speed_tau_s: f64,
    /// Stationary standard deviation of the gust direction, degrees.
    pub gust_direction_sigma_deg: f64,
    /// Correlation time of the gust direction, s.
    pub gust_direction_tau_s: f64,
}

/// A scripted gust: speed and direction offsets that rise and fall as a raised cosine
/// (smooth at both ends) over `duration_s` from `start_s`, on top of the random gusts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GustEvent {
    /// Sim time the gust starts, s.
    pub start_s: f64,
    /// How long it lasts, s (> 0).
    pub duration_s: f64,
    /// Peak change of the wind speed, m/s (negative = a lull).
    pub speed_delta_m_s: f64,
    /// Peak change of the FROM direction, degrees (clockwise positive).
    pub direction_delta_deg: f64,
}

impl GustEvent {
    /// The pulse's weight at `t_s`: 0 outside, rising to 1 at mid-gust.
    #[inline]
    pub fn weight(&self, t_s: f64) -> f64 {
        let x = (t_s - self.start_s) / self.duration_s;
        if (0.0..1.0).contains(&x) {
            0.5 * (1.0 - (core::f64::consts::TAU * x).cos())
        } else {
            0.0
        }
    }
}

/// One exactly discretised Ornstein-Uhlenbeck process (zero mean).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ou {
    value: f64,
    decay: f64,
    kick: f64,
}

impl Ou {
    fn new(sigma: f64, tau: f64, dt: f64) -> Self {
        let decay = (-dt / tau).exp();
        Self {
            value: 0.0,
            decay,
            kick: sigma * (1.0 - decay * decay).sqrt(),
        }
    }

    #[inline]
    fn advance(&mut self, normal: f64) {
        self.value = self.value * self.decay + self.kick * normal;
    }
}

/// The wind field with its gust state and its own seeded RNG.
#[derive(Debug, Clone)]
pub struct WindField {
    p: WindParams,
    centre: Vector2<f64>,
    inv_half: Vector2<f64>,
    speed: Ou,
    direction: Ou,
    /// `-(sin, cos)` of the current FROM direction: unit vector of the flow.
    flow_dir: Vector2<f64>,
    rng: ChaCha8Rng,
    /// Scripted gusts, their current speed offset, and the step clock they run on.
    events: Vec<GustEvent>,
    event_speed: f64,
    dt_s: f64,
    steps: u64,
}

impl WindField {
    /// A calm-gust field (gust state zero) for a pool, a fixed `dt` and a seed.
    pub fn new(p: &WindParams, pool: &PoolParams, dt_s: f64, seed: u64) -> Self {
        Self {
            p: *p,
            centre: Vector2::new(0.5 * pool.width_m, 0.5 * pool.length_m),
            inv_half: Vector2::new(2.0 / pool.width_m, 2.0 / pool.length_m),
            speed: Ou::new(p.gust_speed_sigma_m_s, p.gust_speed_tau_s, dt_s),
            direction: Ou::new(
                p.gust_direction_sigma_deg.to_radians(),
                p.gust_direction_tau_s,
                dt_s,
            ),
            flow_dir: Self::flow_dir(p.from_deg.to_radians()),
            rng: ChaCha8Rng::seed_from_u64(seed),
            events: Vec::new(),
            event_speed: 0.0,
            dt_s,
            steps: 0,
        }
    }

    /// Adds scripted gusts (replacing any set before); they act from the next step on.
    pub fn set_events(&mut self, events: Vec<GustEvent>) {
        self.events = events;
    }

    fn flow_dir(from_rad: f64) -> Vector2<f64> {
        let (s, c) = from_rad.sin_cos();
        Vector2::new(-s, -c)
    }

    /// Advances both gust processes by one fixed step.
    #[inline]
    pub fn advance(&mut self) {
        let (n1, n2) = self.normal_pair();
        self.speed.advance(n1);
        self.steps += 1;
        let mut event_dir = 0.0;
        if !self.events.is_empty() {
            let t = self.steps as f64 * self.dt_s;
            self.event_speed = 0.0;
            for e in &self.events {
                let w = e.weight(t);
                self.event_speed += w * e.speed_delta_m_s;
                event_dir += w * e.direction_delta_deg.to_radians();
            }
        }
        if self.direction.kick != 0.0 || !self.events.is_empty() {
            if self.direction.kick != 0.0 {
                self.direction.advance(n2);
            }
            self.flow_dir =
                Self::flow_dir(self.p.from_deg.to_radians() + self.direction.value + event_dir);
        }
    }

    /// Current gust speed offset (m/s) and direction offset (rad).
    pub fn gust(&self) -> (f64, f64) {
        (self.speed.value, self.direction.value)
    }

    /// True wind velocity (world frame, m/s: the direction the air moves)
    /// at world position `(x, y)`.
    #[inline]
    pub fn velocity_at(&self, x: f64, y: f64) -> Vector2<f64> {
        let rel = Vector2::new(
            (x - self.centre.x) * self.inv_half.x,
            (y - self.centre.y) * self.inv_half.y,
        );
        let factor = 1.0 + self.p.cross_variation * rel.x + self.p.along_variation * rel.y;
        let speed =
            ((self.p.mean_speed_m_s + self.speed.value + self.event_speed) * factor).max(0.0);
        self.flow_dir * speed
    }

    /// Two independent standard normals (Box-Muller) from the seeded RNG.
    #[inline]
    fn normal_pair(&mut self) -> (f64, f64) {
        const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
        // u1 in (0, 1], u2 in [0, 1).
        let u1 = ((self.rng.next_u64() >> 11) + 1) as f64 * SCALE;
        let u2 = (self.rng.next_u64() >> 11) as f64 * SCALE;
        let radius = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (core::f64::consts::TAU * u2).sin_cos();
        (radius * c, radius * s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scripted_gust_rises_and_falls_back_to_the_mean() {
        let mut p = params();
        p.gust_speed_sigma_m_s = 0.0;
        p.gust_direction_sigma_deg = 0.0;
        let mut w = WindField::new(&p, &POOL, 0.1, 1);
        w.set_events(vec![GustEvent {
            start_s: 1.0,
            duration_s: 2.0,
            speed_delta_m_s: 0.5,
            direction_delta_deg: 20.0,
        }]);
        let mut speeds = Vec::new();
        let mut dirs = Vec::new();
        for _ in 0..40 {
            w.advance();
            let v = w.velocity_at(4.0, 6.0);
            speeds.push(v.norm());
            dirs.push((-v.x).atan2(-v.y).to_degrees());
        }
        let base = p.mean_speed_m_s;
        assert!((speeds[5] - base).abs() < 1e-12, "before: {}", speeds[5]);
        // Mid-gust at t = 2 s (step 20): the full offsets.
        assert!(
            (speeds[19] - (base + 0.5)).abs() < 1e-9,
            "peak {}",
            speeds[19]
        );
        assert!(
            (dirs[19] - (p.from_deg + 20.0)).abs() < 1e-6,
            "dir {}",
            dirs[19]
        );
        assert!((speeds[35] - base).abs() < 1e-12, "after: {}", speeds[35]);
    }

    fn params() -> WindParams {
        WindParams {
            mean_speed_m_s: 1.3,
            from_deg: 0.0,
            cross_variation: 0.05,
            along_variation: 0.04,
            gust_speed_sigma_m_s: 0.05,
            gust_speed_tau_s: 4.0,
            gust_direction_sigma_deg: 4.0,
            gust_direction_tau_s: 6.0,
        }
    }

    const POOL: PoolParams = PoolParams {
        width_m: 8.0,
        length_m: 12.0,
    };

    #[test]
    fn default_wind_blows_toward_minus_y_at_mean_speed() {
        let w = WindField::new(&params(), &POOL, 0.01, 1);
        let v = w.velocity_at(4.0, 6.0);
        assert!(v.x.abs() < 1e-12);
        assert!((v.y + 1.3).abs() < 1e-12);
        // Stronger toward the fans and toward x = width.
        assert!(w.velocity_at(4.0, 12.0).norm() > 1.3);
        assert!(w.velocity_at(8.0, 6.0).norm() > w.velocity_at(0.0, 6.0).norm());
    }

    #[test]
    fn gust_statistics_match_parameters() {
        let mut w = WindField::new(&params(), &POOL, 0.05, 7);
        let n = 200_000;
        let (mut sum, mut sum2) = (0.0, 0.0);
        for _ in 0..n {
            w.advance();
            let g = w.gust().0;
            sum += g;
            sum2 += g * g;
        }
        let mean = sum / n as f64;
        let sd = (sum2 / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((sd - 0.05).abs() < 0.01, "sd {sd}");
    }

    #[test]
    fn same_seed_same_gusts() {
        let mut a = WindField::new(&params(), &POOL, 0.01, 42);
        let mut b = WindField::new(&params(), &POOL, 0.01, 42);
        let mut c = WindField::new(&params(), &POOL, 0.01, 43);
        let mut differs = false;
        for _ in 0..1000 {
            a.advance();
            b.advance();
            c.advance();
            assert_eq!(a.gust().0.to_bits(), b.gust().0.to_bits());
            differs |= a.gust().0 != c.gust().0;
        }
        assert!(differs);
    }
}
