//! Pulse-width maths of the PCA9685 outputs: servo angle <-> pulse, ESC duty <-> pulse,
//! pulse <-> 12-bit PWM ticks. Pure functions, no bus.

use crate::clip_duty;

/// Which way a servo turns for a positive command, as mounted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Positive angle -> longer pulse.
    Normal,
    /// Positive angle -> shorter pulse (mirrored mounting).
    Reversed,
}

impl Direction {
    /// +1 or -1.
    pub const fn sign(self) -> f64 {
        match self {
            Direction::Normal => 1.0,
            Direction::Reversed => -1.0,
        }
    }
}

/// Angle to pulse map of one servo: `min_us..max_us` spans `-travel_deg..travel_deg`
/// (of the trimmed, direction-corrected angle); the centre pulse is the midpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoPulseMap {
    /// Pulse at `-travel_deg` (Normal direction), microseconds.
    pub min_us: f64,
    /// Pulse at `+travel_deg` (Normal direction), microseconds.
    pub max_us: f64,
    /// Half the angle range the pulse range spans, degrees.
    pub travel_deg: f64,
    /// Added to the command before mapping (mechanical zero correction), degrees.
    pub trim_deg: f64,
    /// Mounting direction.
    pub direction: Direction,
}

impl ServoPulseMap {
    /// Pulse width (us) for a commanded angle, clamped to `[min_us, max_us]`.
    pub fn pulse_us(&self, angle_deg: f64) -> f64 {
        let centre = 0.5 * (self.min_us + self.max_us);
        let half = 0.5 * (self.max_us - self.min_us);
        let x = self.direction.sign() * (angle_deg + self.trim_deg) / self.travel_deg;
        (centre + x * half).clamp(self.min_us, self.max_us)
    }

    /// The commanded angle a pulse width encodes (inverse of [`Self::pulse_us`]).
    pub fn angle_deg(&self, pulse_us: f64) -> f64 {
        let centre = 0.5 * (self.min_us + self.max_us);
        let half = 0.5 * (self.max_us - self.min_us);
        self.direction.sign() * (pulse_us - centre) / half * self.travel_deg - self.trim_deg
    }
}

/// Duty to pulse map of one ESC: `stop_us` = duty 0, `full_us` = duty 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EscPulseMap {
    /// Pulse for stop, microseconds (1000 on the shipped rig).
    pub stop_us: f64,
    /// Pulse for full throttle, microseconds (2000 on the shipped rig).
    pub full_us: f64,
}

impl EscPulseMap {
    /// Pulse width (us) for a duty, the duty clipped to [`crate::MOTOR_DUTY_RANGE`].
    pub fn pulse_us(&self, duty: f64) -> f64 {
        self.stop_us + clip_duty(duty) * (self.full_us - self.stop_us)
    }

    /// The duty a pulse width encodes.
    pub fn duty(&self, pulse_us: f64) -> f64 {
        clip_duty((pulse_us - self.stop_us) / (self.full_us - self.stop_us))
    }
}

/// PCA9685 timing: prescaler and tick length for an oscillator and a PWM frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PwmTiming {
    /// Value of the PRE_SCALE register.
    pub prescale: u8,
    /// Length of one of the 4096 counter ticks, microseconds.
    pub tick_us: f64,
}

impl PwmTiming {
    /// Ticks per PWM period.
    pub const TICKS: u16 = 4096;

    /// Datasheet eq. (1): `prescale = round(osc / (4096 * f)) - 1`, clamped to the
    /// register's valid 3..=255. The real period is `(prescale + 1) * 4096 / osc`.
    pub fn new(oscillator_hz: f64, frequency_hz: f64) -> Self {
        let p = (oscillator_hz / (4096.0 * frequency_hz)).round() - 1.0;
        let prescale = p.clamp(3.0, 255.0) as u8;
        let tick_us = (f64::from(prescale) + 1.0) * 1e6 / oscillator_hz;
        Self { prescale, tick_us }
    }

    /// The OFF count (ticks, ON at 0) closest to a pulse width, within 0..=4095.
    pub fn ticks(&self, pulse_us: f64) -> u16 {
        (pulse_us / self.tick_us).round().clamp(0.0, 4095.0) as u16
    }

    /// The pulse width a tick count produces, microseconds.
    pub fn pulse_us(&self, ticks: u16) -> f64 {
        f64::from(ticks) * self.tick_us
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifty_hz_on_25_mhz_gives_prescale_121() {
        let t = PwmTiming::new(25e6, 50.0);
        assert_eq!(t.prescale, 121);
        assert!((t.tick_us - 4.88).abs() < 1e-12);
        assert_eq!(t.ticks(1000.0), 205);
        assert_eq!(t.ticks(1500.0), 307);
        assert_eq!(t.ticks(2000.0), 410);
    }

    #[test]
    fn servo_map_is_inverse_and_respects_direction_and_trim() {
        let m = ServoPulseMap {
            min_us: 1000.0,
            max_us: 2000.0,
            travel_deg: 40.0,
            trim_deg: 2.0,
            direction: Direction::Reversed,
        };
        assert_eq!(m.pulse_us(-2.0), 1500.0);
        assert!(m.pulse_us(10.0) < 1500.0);
        assert!((m.angle_deg(m.pulse_us(17.0)) - 17.0).abs() < 1e-9);
        assert_eq!(m.pulse_us(1000.0), 1000.0);
    }

    #[test]
    fn esc_map_clamps_duty() {
        let e = EscPulseMap {
            stop_us: 1000.0,
            full_us: 2000.0,
        };
        assert_eq!(e.pulse_us(-1.0), 1000.0);
        assert_eq!(e.pulse_us(0.25), 1250.0);
        assert_eq!(e.pulse_us(7.0), 2000.0);
        assert_eq!(e.duty(1250.0), 0.25);
    }
}
