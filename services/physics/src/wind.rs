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
    /// The spatial fan field (an option, off in the shipped file; a file without the table
    /// has it off).
    #[serde(default)]
    pub fan_field: FanFieldParams,
}

/// The fans' spatial field (`pool.toml` `[wind.fan_field]`, off unless `enabled`): the fan
/// bank at the upper end (`y = length`) blows a plane jet of the bank's width whose two edges
/// spread as plane mixing layers into the still air beside it (Görtler's solution,
/// `U/U0 = (1 + erf(sigma * n / s)) / 2` at a distance `n` inside the edge and `s` from the
/// fans). Continuity then gives each layer an outward flow `U0 exp(-(sigma n / s)^2) / (2 sigma
/// sqrt(pi))`, which turns the wind by up to ~2 deg near the edges. Speed and direction vary
/// over (x, y); the speed is scaled so the pool centre keeps `mean_speed_m_s`, and the field
/// replaces `cross_variation` (the along-pool `along_variation` still applies).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FanFieldParams {
    /// Off: the uniform direction and linear speed variation of `[wind]` alone.
    pub enabled: bool,
    /// World x of the middle of the fan bank, m.
    pub bank_centre_x_m: f64,
    /// Width of the fan bank along the upper end, m.
    pub bank_width_m: f64,
    /// Görtler's spreading parameter of a plane mixing layer (larger = thinner layers).
    pub mixing_sigma: f64,
}

/// [`FanFieldParams`] in the form [`WindField::velocity_at`] uses.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FanField {
    length: f64,
    left_edge: f64,
    right_edge: f64,
    sigma: f64,
    /// 1 / the speed factor at the pool centre.
    inv_centre: f64,
}

/// The fans' distance the field is never evaluated closer than, m (the layers start at the
/// fans as steps; this keeps them finite there).
const FAN_FIELD_MIN_DISTANCE_M: f64 = 0.05;

impl FanField {
    fn new(p: &FanFieldParams, pool: &PoolParams) -> Self {
        let half = 0.5 * p.bank_width_m;
        let mut f = Self {
            length: pool.length_m,
            left_edge: p.bank_centre_x_m - half,
            right_edge: p.bank_centre_x_m + half,
            sigma: p.mixing_sigma,
            inv_centre: 1.0,
        };
        let (along, lateral) = f.shape(0.5 * pool.width_m, 0.5 * pool.length_m);
        f.inv_centre = 1.0 / along.hypot(lateral).max(1e-9);
        f
    }

    /// `(along, lateral)`: the flow's component along the fans' axis (toward -y) and across
    /// it (toward +x), in units of the core speed, at world `(x, y)`.
    #[inline]
    fn shape(&self, x: f64, y: f64) -> (f64, f64) {
        let s = (self.length - y).max(FAN_FIELD_MIN_DISTANCE_M);
        let k = self.sigma / s;
        let zl = k * (x - self.left_edge);
        let zr = k * (self.right_edge - x);
        let along = 0.5 * (erf(zl) + erf(zr));
        let c = 0.5 / (self.sigma * core::f64::consts::PI.sqrt());
        let lateral = c * ((-zr * zr).exp() - (-zl * zl).exp());
        (along, lateral)
    }

    /// `(speed factor, lateral / along)` at `(x, y)`: the speed relative to the pool centre's
    /// and the tangent of the turn toward +x.
    #[inline]
    fn at(&self, x: f64, y: f64) -> (f64, f64) {
        let (along, lateral) = self.shape(x, y);
        (
            along.hypot(lateral) * self.inv_centre,
            lateral / along.max(1e-9),
        )
    }
}

/// The error function, Abramowitz and Stegun 7.1.26 (absolute error below 1.5e-7).
#[inline]
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let y = 1.0 - poly * (-x * x).exp();
    y.copysign(x)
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
    /// The spatial fan field, when enabled.
    fan: Option<FanField>,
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
            fan: p
                .fan_field
                .enabled
                .then(|| FanField::new(&p.fan_field, pool)),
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
        if let Some(fan) = &self.fan {
            let (ratio, turn) = fan.at(x, y);
            let factor = ratio * (1.0 + self.p.along_variation * rel.y);
            let speed =
                ((self.p.mean_speed_m_s + self.speed.value + self.event_speed) * factor).max(0.0);
            // The field's +x is the flow turned 90 deg: (0, -1) -> (1, 0) for the fans' wind.
            let d = self.flow_dir;
            let across = Vector2::new(-d.y, d.x);
            return (d + across * turn).normalize() * speed;
        }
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
            fan_field: FanFieldParams::default(),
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

    fn fan_world(width: f64) -> WindField {
        let p = WindParams {
            along_variation: 0.0,
            gust_speed_sigma_m_s: 0.0,
            gust_direction_sigma_deg: 0.0,
            fan_field: FanFieldParams {
                enabled: true,
                bank_centre_x_m: 4.0,
                bank_width_m: width,
                mixing_sigma: 13.5,
            },
            ..params()
        };
        let pool = PoolParams {
            width_m: 8.0,
            length_m: 12.0,
        };
        WindField::new(&p, &pool, 0.02, 1)
    }

    /// Turn of the wind toward +x (degrees) and its speed at `(x, y)`.
    fn turn_and_speed(w: &WindField, x: f64, y: f64) -> (f64, f64) {
        let v = w.velocity_at(x, y);
        (v.x.atan2(-v.y).to_degrees(), v.norm())
    }

    #[test]
    fn the_error_function_matches_its_table() {
        for (x, want) in [
            (0.0, 0.0),
            (0.5, 0.520_499_88),
            (1.0, 0.842_700_79),
            (2.0, 0.995_322_27),
        ] {
            assert!((erf(x) - want).abs() < 2e-7, "erf({x}) = {}", erf(x));
            assert!((erf(-x) + want).abs() < 2e-7);
        }
    }

    /// The fan field is symmetric about the bank's axis (same speed, mirrored turn), keeps
    /// the mean speed at the pool centre, turns the wind outward in the edge layers by about
    /// 1/(2 sigma sqrt(pi)) / (1/2), and loses speed outside the bank, the more the farther.
    #[test]
    fn the_fan_field_is_symmetric_spreads_and_decays_outside_the_bank() {
        let w = fan_world(6.0);
        let (turn_c, speed_c) = turn_and_speed(&w, 4.0, 6.0);
        assert!(
            turn_c.abs() < 1e-9 && (speed_c - 1.3).abs() < 1e-9,
            "{turn_c} {speed_c}"
        );
        for (dx, y) in [(0.5, 3.0), (2.0, 6.0), (2.9, 1.0), (3.5, 9.0)] {
            let (tr, sr) = turn_and_speed(&w, 4.0 + dx, y);
            let (tl, sl) = turn_and_speed(&w, 4.0 - dx, y);
            assert!((tr + tl).abs() < 1e-9 && (sr - sl).abs() < 1e-9, "{dx} {y}");
        }
        // At the bank's edge the speed is half the core's and the wind turns outward by
        // atan(2 * 1/(2 sigma sqrt(pi))) = 2.4 deg, at any distance from the fans.
        for y in [2.0, 6.0, 10.0] {
            let (t, sp) = turn_and_speed(&w, 7.0, y);
            assert!((sp / 1.3 - 0.5).abs() < 0.01, "{y}: speed {sp}");
            let want = (1.0 / (13.5 * core::f64::consts::PI.sqrt()))
                .atan()
                .to_degrees();
            assert!((t - want).abs() < 0.05, "{y}: turn {t} vs {want}");
        }
        // Outside the bank the speed falls with the distance from its edge, and the layer
        // widens away from the fans (more speed left 0.5 m outside the edge far from them).
        let speed = |x: f64, y: f64| turn_and_speed(&w, x, y).1;
        assert!(speed(7.2, 3.0) > speed(7.5, 3.0) && speed(7.5, 3.0) > speed(7.9, 3.0));
        assert!(speed(7.5, 2.0) > speed(7.5, 10.0));
        // Deep in the core nothing turns; a bank across the whole end leaves the course
        // near the fans uniform (its edge layers, at the walls, are still thin there).
        assert!(turn_and_speed(&w, 5.0, 10.0).0.abs() < 1e-6);
        let full = fan_world(8.0);
        let (t, sp) = turn_and_speed(&full, 6.8, 10.0);
        assert!(t.abs() < 0.01 && (sp - 1.3).abs() < 1e-3, "{t} {sp}");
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
