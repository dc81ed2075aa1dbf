//! A rate-limited position servo with end stops and position feedback
//! (rudders: +-40 deg, sail: [-90, 90] deg).

use serde::{Deserialize, Serialize};

/// One servo's limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoParams {
    /// Lower end stop, degrees.
    pub min_deg: f64,
    /// Upper end stop, degrees.
    pub max_deg: f64,
    /// Largest slew rate, degrees per second.
    pub max_rate_deg_s: f64,
    /// Angle at power-up, degrees.
    pub initial_deg: f64,
}

/// Feedback after a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ServoState {
    /// Shaft angle, degrees.
    pub angle_deg: f64,
    /// Mean slew rate over the last step, degrees per second (signed).
    pub rate_deg_s: f64,
}

/// A servo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servo {
    p: ServoParams,
    state: ServoState,
}

impl Servo {
    /// A servo at its initial angle (clipped to the end stops), at rest.
    pub fn new(p: ServoParams) -> Self {
        Self {
            state: ServoState {
                angle_deg: p.initial_deg.clamp(p.min_deg, p.max_deg),
                rate_deg_s: 0.0,
            },
            p,
        }
    }

    /// The latest feedback.
    pub fn state(&self) -> ServoState {
        self.state
    }

    /// Moves toward `command_deg` (clipped to the end stops) for `dt_s`
    /// seconds at no more than the rate limit. A non-positive or non-finite
    /// `dt_s`, or a NaN command, leaves the shaft still.
    pub fn step(&mut self, dt_s: f64, command_deg: f64) -> ServoState {
        if !(dt_s > 0.0 && dt_s.is_finite()) || command_deg.is_nan() {
            self.state.rate_deg_s = 0.0;
            return self.state;
        }
        let target = command_deg.clamp(self.p.min_deg, self.p.max_deg);
        let max_move = self.p.max_rate_deg_s * dt_s;
        let delta = (target - self.state.angle_deg).clamp(-max_move, max_move);
        self.state = ServoState {
            angle_deg: (self.state.angle_deg + delta).clamp(self.p.min_deg, self.p.max_deg),
            rate_deg_s: delta / dt_s,
        };
        self.state
    }
}
