//! Emulation of the paper's two-axis sail force sensor: the true sail force
//! in the sail frame (see [`crate::sail`]) plus a fixed bias and seeded
//! Gaussian noise.

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Force sensor imperfections.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSensorParams {
    /// Standard deviation of the white noise on each axis, N.
    pub noise_std_n: f64,
    /// Constant bias on Fx, N.
    pub bias_x_n: f64,
    /// Constant bias on Fy, N.
    pub bias_y_n: f64,
}

/// A seeded, deterministic force sensor.
#[derive(Debug, Clone)]
pub struct ForceSensor {
    p: ForceSensorParams,
    rng: ChaCha8Rng,
}

impl ForceSensor {
    /// A sensor with its own RNG stream.
    pub fn new(p: &ForceSensorParams, seed: u64) -> Self {
        Self {
            p: *p,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// One reading `(Fx, Fy)` (N) of the true sail-frame force `(fx, fy)`.
    pub fn measure(&mut self, fx: f64, fy: f64) -> (f64, f64) {
        if self.p.noise_std_n == 0.0 {
            return (fx + self.p.bias_x_n, fy + self.p.bias_y_n);
        }
        const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
        let u1 = ((self.rng.next_u64() >> 11) + 1) as f64 * SCALE;
        let u2 = (self.rng.next_u64() >> 11) as f64 * SCALE;
        let radius = (-2.0 * u1.ln()).sqrt() * self.p.noise_std_n;
        let (s, c) = (core::f64::consts::TAU * u2).sin_cos();
        (
            fx + self.p.bias_x_n + radius * c,
            fy + self.p.bias_y_n + radius * s,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noiseless_sensor_adds_only_bias() {
        let mut s = ForceSensor::new(
            &ForceSensorParams {
                noise_std_n: 0.0,
                bias_x_n: 0.01,
                bias_y_n: -0.02,
            },
            1,
        );
        assert_eq!(s.measure(0.1, 0.2), (0.1 + 0.01, 0.2 - 0.02));
    }

    #[test]
    fn noise_has_the_configured_spread() {
        let mut s = ForceSensor::new(
            &ForceSensorParams {
                noise_std_n: 0.01,
                bias_x_n: 0.0,
                bias_y_n: 0.0,
            },
            9,
        );
        let n = 20_000;
        let var: f64 = (0..n).map(|_| s.measure(0.0, 0.0).0.powi(2)).sum::<f64>() / n as f64;
        assert!((var.sqrt() - 0.01).abs() < 0.0005);
    }
}
