//! The onboard compass: true heading plus a constant bias, an optional bias
//! step at a given time and seeded Gaussian noise, wrapped to (-180, 180].

use crate::rng::Noise;
use sailbench_geometry::angle::wrap180;
use serde::{Deserialize, Serialize};

/// Compass imperfections.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompassParams {
    /// Standard deviation of the white heading noise, degrees.
    pub noise_std_deg: f64,
    /// Constant bias added to every reading, degrees.
    pub bias_deg: f64,
    /// Extra bias added from `bias_step_at_s` on (a magnetic disturbance), degrees.
    pub bias_step_deg: f64,
    /// Sim time at which the bias step appears, s.
    pub bias_step_at_s: f64,
}

/// A seeded compass.
#[derive(Debug, Clone)]
pub struct Compass {
    p: CompassParams,
    step_at_ns: u64,
    noise: Noise,
}

impl Compass {
    /// A compass with its own noise stream.
    pub fn new(p: CompassParams, seed: u64) -> Self {
        Self {
            step_at_ns: (p.bias_step_at_s * 1e9).round() as u64,
            p,
            noise: Noise::new(seed),
        }
    }

    /// The bias in force at `now_ns`, degrees.
    pub fn bias_deg(&self, now_ns: u64) -> f64 {
        if now_ns >= self.step_at_ns {
            self.p.bias_deg + self.p.bias_step_deg
        } else {
            self.p.bias_deg
        }
    }

    /// One reading at `now_ns` of the true heading (degrees, any range),
    /// wrapped to (-180, 180].
    pub fn step(&mut self, now_ns: u64, true_heading_deg: f64) -> f64 {
        wrap180(true_heading_deg + self.bias_deg(now_ns) + self.noise.normal(self.p.noise_std_deg))
    }
}
