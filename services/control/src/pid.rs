//! Rudder PID of the paper (eq. 1-2).
//!
//! ```text
//! e      = wrap180(setpoint - heading)                      [deg]
//! u      = Kp*e + Ki*I + Kd*D
//! raw    = base - pid_proportion * amplification * u      [deg]
//! rudder = clamp(raw, -max_rudder_deg, +max_rudder_deg)
//! ```
//!
//! With the rudder sign of the top-level `CONVENTIONS.md` (section "Rudder": positive turns the
//! bow to port) a positive error (setpoint clockwise of the heading) gives a negative rudder,
//! turning the bow clockwise, toward the setpoint.

use serde::{Deserialize, Serialize};

use crate::config::PidConfig;
use sailbench_geometry::angle::wrap180;

/// Which of the paper's three rudder base angles eq. (2) starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RudderBase {
    /// Left base: during right tacking (heading `+theta`).
    Left,
    /// Middle base: beam reach, the return legs and everything else.
    Middle,
    /// Right base: during left tacking (heading `-theta`).
    Right,
}

/// One PID step's input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidInput {
    /// Heading setpoint, degrees (any range; wrapped internally).
    pub setpoint_deg: f64,
    /// Measured heading, degrees (any range; wrapped internally).
    pub heading_deg: f64,
    /// Which base eq. (2) starts from (the course controller says which).
    pub base: RudderBase,
}

impl PidInput {
    /// The input that steers from `heading_deg` as the course controller's output `out`
    /// says: toward its setpoint, from its rudder base.
    pub fn following(out: &crate::course::CourseOutput, heading_deg: f64) -> Self {
        Self {
            setpoint_deg: out.setpoint_deg,
            heading_deg,
            base: out.rudder_base,
        }
    }
}

/// One PID step's output, with its terms for logging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidOutput {
    /// Rudder command, degrees, within `[-max_rudder_deg, max_rudder_deg]`.
    pub rudder_deg: f64,
    /// Heading error `wrap180(setpoint - heading)`, degrees.
    pub error_deg: f64,
    /// Control law output `u` of eq. (1).
    pub u: f64,
    /// The base angle used, degrees.
    pub base_deg: f64,
    /// True when the clip was active (`raw` beyond the limit).
    pub saturated: bool,
    /// The integral state `I` after this step, deg*s.
    pub integral: f64,
}

/// The rudder heading controller.
///
/// Design choices (stated because the paper leaves them open):
/// - **Derivative on measurement**: `D = -wrap180(heading - previous heading) / dt`. With a
///   constant setpoint this equals de/dt; at a setpoint step (every tack jumps it by 2*theta) it
///   avoids the derivative kick that de/dt would give. The wrapped difference makes a crossing of
///   +-180 a small step, not a 360 deg spike. The first step after construction or
///   [`reset`](Self::reset) has `D = 0`.
/// - **Filtered derivative**: as real PIDs do, `D` is low-passed by a first order filter of
///   time constant `derivative_filter_s` (backward Euler: `D += dt/(Tf+dt) * (D_raw - D)`;
///   `Tf = 0` leaves it raw). A raw difference of a compass sampled every control step turns
///   its white noise into a derivative noise of `noise*sqrt(2)/dt` (1.5 deg at 50 Hz: 106
///   deg/s), which would move the rudders on noise alone. The filtered `D` also feeds the
///   anti-windup closing rate below.
/// - **Amplification and clipping**: `u` is multiplied by `pid_proportion * amplification` and
///   the rudder is clipped to `+-max_rudder_deg` (40 by default). With the defaults
///   (`Kp = 0.2`, amplification 4, proportion 1) the P term alone saturates for
///   `|e| >= 50 deg`, so every tack (2*theta = 70..110 deg) and the beam-reach-to-close-hauled
///   turn start at full rudder.
/// - **Setpoint changes**: a setpoint jump larger than `setpoint_reset_deg` (20 by default)
///   clears the integral: the wind torque it had learnt belongs to the previous leg.
/// - **Anti-windup, conditional integration** (two conditions, both must hold for `e*dt` to be
///   added to `I`):
///   1. the error is not closing faster than `integral_rate_deg_s` (2 deg/s by default), i.e.
///      `d|e|/dt >= -integral_rate_deg_s` with `de/dt` on measurement. While the boat swings
///      toward the setpoint P and D do the work and nothing accumulates; once rudder torque and
///      wind torque balance short of the setpoint (the paper's equilibrium, section II-B) the
///      heading stalls and the integral takes over, removing the rest slowly and without the
///      overshoot an integral wound up during the swing would give. Unlike an error band this
///      cannot lock out the integral when the equilibrium error is large;
///   2. the resulting command is not beyond the clip in the direction the error pushes it (an
///      integration that moves the command back inside the clip is always allowed).
/// - `dt <= 0` or non-finite: no integration and `D = 0` for that step. A non-finite heading or
///   setpoint returns the base angle and leaves the state untouched.
#[derive(Debug, Clone)]
pub struct RudderPid {
    cfg: PidConfig,
    integral: f64,
    prev_heading: Option<f64>,
    prev_setpoint: Option<f64>,
    derivative: f64,
}

impl RudderPid {
    /// A controller with the given (already validated) parameters.
    pub fn new(cfg: PidConfig) -> Self {
        Self {
            cfg,
            integral: 0.0,
            prev_heading: None,
            prev_setpoint: None,
            derivative: 0.0,
        }
    }

    /// The parameters in use.
    pub fn config(&self) -> &PidConfig {
        &self.cfg
    }

    /// Clears the integral and the derivative memory.
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.prev_heading = None;
        self.prev_setpoint = None;
        self.derivative = 0.0;
    }

    /// The base angle for a selection, degrees.
    pub fn base_deg(&self, base: RudderBase) -> f64 {
        match base {
            RudderBase::Left => self.cfg.left_base_deg,
            RudderBase::Middle => self.cfg.middle_base_deg,
            RudderBase::Right => self.cfg.right_base_deg,
        }
    }

    /// Advances the controller by `dt_s` seconds and returns the rudder command.
    pub fn step(&mut self, input: &PidInput, dt_s: f64) -> PidOutput {
        let base_deg = self.base_deg(input.base);
        let max = self.cfg.max_rudder_deg;
        if !input.heading_deg.is_finite() || !input.setpoint_deg.is_finite() {
            return PidOutput {
                rudder_deg: base_deg.clamp(-max, max),
                error_deg: f64::NAN,
                u: 0.0,
                base_deg,
                saturated: false,
                integral: self.integral,
            };
        }
        let heading = wrap180(input.heading_deg);
        let setpoint = wrap180(input.setpoint_deg);
        if let Some(prev) = self.prev_setpoint {
            if wrap180(setpoint - prev).abs() > self.cfg.setpoint_reset_deg {
                self.integral = 0.0;
            }
        }
        let e = wrap180(setpoint - heading);
        let dt_ok = dt_s.is_finite() && dt_s > 0.0;
        let d = match (self.prev_heading, dt_ok) {
            (Some(prev), true) => {
                let raw = -wrap180(heading - prev) / dt_s;
                let tf = self.cfg.derivative_filter_s;
                self.derivative = if tf > 0.0 {
                    self.derivative + dt_s / (tf + dt_s) * (raw - self.derivative)
                } else {
                    raw
                };
                self.derivative
            }
            (None, _) => {
                self.derivative = 0.0;
                0.0
            }
            (Some(_), false) => 0.0,
        };
        let gain = self.cfg.pid_proportion * self.cfg.amplification;
        let raw_of =
            |i: f64| base_deg - gain * (self.cfg.kp * e + self.cfg.ki * i + self.cfg.kd * d);

        let closing_rate = if e >= 0.0 { -d } else { d }; // -d|e|/dt
        if dt_ok && closing_rate <= self.cfg.integral_rate_deg_s {
            let candidate = self.integral + e * dt_s;
            let raw = raw_of(candidate);
            let deeper = (raw > max && raw > raw_of(self.integral))
                || (raw < -max && raw < raw_of(self.integral));
            if !deeper {
                self.integral = candidate;
            }
        }
        self.prev_heading = Some(heading);
        self.prev_setpoint = Some(setpoint);

        let u = self.cfg.kp * e + self.cfg.ki * self.integral + self.cfg.kd * d;
        let raw = base_deg - gain * u;
        PidOutput {
            rudder_deg: raw.clamp(-max, max),
            error_deg: e,
            u,
            base_deg,
            saturated: raw.abs() > max,
            integral: self.integral,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A PID of the derivative alone (kd 1), its low-pass at `filter_s`.
    fn derivative_only(filter_s: f64) -> PidConfig {
        PidConfig {
            kp: 0.0,
            ki: 0.0,
            kd: 1.0,
            derivative_filter_s: filter_s,
            ..PidConfig::default()
        }
    }

    fn input(sp: f64, hd: f64, base: RudderBase) -> PidInput {
        PidInput {
            setpoint_deg: sp,
            heading_deg: hd,
            base,
        }
    }

    #[test]
    fn large_error_clips_at_40() {
        let mut pid = RudderPid::new(PidConfig::default());
        let o = pid.step(&input(90.0, 0.0, RudderBase::Middle), 0.1);
        assert_eq!(o.rudder_deg, -40.0);
        assert!(o.saturated);
        let o = pid.step(&input(-90.0, 0.0, RudderBase::Middle), 0.1);
        assert_eq!(o.rudder_deg, 40.0);
    }

    #[test]
    fn amplification_is_linear_below_the_clip() {
        let mut pid = RudderPid::new(PidConfig::default());
        // e = 10: raw = 0 - 1 * 4 * (0.2 * 10) = -8 (integral term from the first step: 0.1*10*dt).
        let o = pid.step(&input(10.0, 0.0, RudderBase::Middle), 0.0);
        assert!((o.rudder_deg + 8.0).abs() < 1e-12, "{o:?}");
        assert!(!o.saturated);
    }

    #[test]
    fn base_selection_by_tack_side() {
        let cfg = PidConfig {
            left_base_deg: -7.0,
            middle_base_deg: 1.0,
            right_base_deg: 9.0,
            ..PidConfig::default()
        };
        for (base, want) in [
            (RudderBase::Left, -7.0),
            (RudderBase::Middle, 1.0),
            (RudderBase::Right, 9.0),
        ] {
            let mut pid = RudderPid::new(cfg.clone());
            let o = pid.step(&input(40.0, 40.0, base), 0.1);
            assert_eq!(o.rudder_deg, want, "{base:?}");
            assert_eq!(o.base_deg, want);
        }
    }

    #[test]
    fn error_wraps_across_180() {
        let mut pid = RudderPid::new(PidConfig::default());
        // Setpoint 170, heading -170: the short way is 20 deg counter-clockwise.
        let o = pid.step(&input(170.0, -170.0, RudderBase::Middle), 0.0);
        assert!((o.error_deg + 20.0).abs() < 1e-9);
        assert!(o.rudder_deg > 0.0, "bow must turn to port: {o:?}");
    }

    #[test]
    fn derivative_sees_no_spike_across_180() {
        let cfg = derivative_only(0.0);
        let mut pid = RudderPid::new(cfg);
        pid.step(&input(180.0, 179.0, RudderBase::Middle), 0.1);
        // Heading moved +2 deg clockwise through 180 in 0.1 s: D = -20 deg/s.
        let o = pid.step(&input(180.0, -179.0, RudderBase::Middle), 0.1);
        assert!((o.u + 20.0).abs() < 1e-9, "{o:?}");
    }

    #[test]
    fn filtered_derivative_follows_a_steady_turn_and_damps_noise() {
        let cfg = derivative_only(0.1);
        // A steady turn at 10 deg/s: the filtered derivative settles on -10 deg/s.
        let mut pid = RudderPid::new(cfg.clone());
        let mut u = 0.0;
        for k in 0..100 {
            u = pid
                .step(&input(0.0, 0.2 * k as f64, RudderBase::Middle), 0.02)
                .u;
        }
        assert!((u + 10.0).abs() < 1e-6, "{u}");
        // Alternating +-1.5 deg (noise at the sampling rate): raw D would swing by 150 deg/s;
        // filtered, far less.
        let mut pid = RudderPid::new(cfg);
        let mut worst: f64 = 0.0;
        for k in 0..200 {
            let h = if k % 2 == 0 { 1.5 } else { -1.5 };
            let o = pid.step(&input(0.0, h, RudderBase::Middle), 0.02);
            if k > 50 {
                worst = worst.max(o.u.abs());
            }
        }
        assert!(worst < 150.0 / 4.0, "{worst}");
    }

    #[test]
    fn no_derivative_kick_on_setpoint_step() {
        let mut pid = RudderPid::new(PidConfig::default());
        pid.step(&input(40.0, 40.0, RudderBase::Left), 0.1);
        let o = pid.step(&input(-40.0, 40.0, RudderBase::Right), 0.1);
        // Only P: u = 0.2 * -80 = -16.
        assert!((o.u + 16.0).abs() < 1e-9, "{o:?}");
    }

    #[test]
    fn integral_cleared_on_setpoint_jump() {
        let mut pid = RudderPid::new(PidConfig::default());
        for _ in 0..10 {
            pid.step(&input(45.0, 40.0, RudderBase::Left), 0.1);
        }
        let i = pid.step(&input(45.0, 40.0, RudderBase::Left), 0.1).integral;
        assert!((i - 5.5).abs() < 1e-9, "{i}");
        // A tack: the setpoint jumps by 85 > 20, the integral is cleared; the command is then
        // saturated (e = -85) so nothing is added.
        let o = pid.step(&input(-45.0, 40.0, RudderBase::Right), 0.1);
        assert_eq!(o.integral, 0.0);
        assert!(o.saturated);
        // A small setpoint move keeps it.
        let mut pid = RudderPid::new(PidConfig::default());
        pid.step(&input(45.0, 40.0, RudderBase::Left), 0.1);
        let o = pid.step(&input(50.0, 40.0, RudderBase::Left), 0.1);
        assert!((o.integral - 1.5).abs() < 1e-9, "{o:?}");
    }

    #[test]
    fn no_integration_while_closing_fast() {
        // The raw derivative, so the closing rate is the step's own (the filtered one lags it).
        let mut pid = RudderPid::new(PidConfig {
            derivative_filter_s: 0.0,
            ..PidConfig::default()
        });
        pid.step(&input(90.0, 70.0, RudderBase::Middle), 0.1);
        let i0 = pid
            .step(&input(90.0, 70.0, RudderBase::Middle), 0.1)
            .integral;
        // Heading swings 1 deg per 0.1 s = 10 deg/s toward the setpoint: frozen.
        let o = pid.step(&input(90.0, 71.0, RudderBase::Middle), 0.1);
        assert_eq!(o.integral, i0);
        // Closing at 1 deg/s (< 2): integrates again (e = 18.9).
        let o = pid.step(&input(90.0, 71.1, RudderBase::Middle), 0.1);
        assert!((o.integral - (i0 + 1.89)).abs() < 1e-9, "{o:?}");
        // Moving away: integrates.
        let o2 = pid.step(&input(90.0, 70.0, RudderBase::Middle), 0.1);
        assert!(o2.integral > o.integral);
    }

    #[test]
    fn conditional_integration_stops_windup_when_saturated() {
        let mut pid = RudderPid::new(PidConfig::default());
        for _ in 0..100 {
            // e = 60: saturated, integrating further would push deeper into the clip.
            let o = pid.step(&input(60.0, 0.0, RudderBase::Middle), 0.1);
            assert!(o.saturated);
            assert_eq!(o.integral, 0.0);
        }
        // Once the heading is near the setpoint the command leaves the clip at once.
        let o = pid.step(&input(60.0, 55.0, RudderBase::Middle), 0.1);
        assert!(!o.saturated, "{o:?}");
    }

    #[test]
    fn non_finite_heading_returns_base() {
        let mut pid = RudderPid::new(PidConfig::default());
        let o = pid.step(&input(10.0, f64::NAN, RudderBase::Right), 0.1);
        assert_eq!(o.rudder_deg, 5.0);
    }

    proptest! {
        #[test]
        fn rudder_always_within_clip(
            steps in proptest::collection::vec((-720.0f64..720.0, -720.0f64..720.0, 0.0f64..1.0, 0u8..3), 1..50)
        ) {
            let mut pid = RudderPid::new(PidConfig::default());
            for (sp, hd, dt, b) in steps {
                let base = [RudderBase::Left, RudderBase::Middle, RudderBase::Right][b as usize];
                let o = pid.step(&input(sp, hd, base), dt);
                prop_assert!(o.rudder_deg.abs() <= 40.0);
                prop_assert!(o.error_deg > -180.0 && o.error_deg <= 180.0);
            }
        }
    }
}
