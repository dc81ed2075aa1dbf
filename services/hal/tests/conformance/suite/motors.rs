//! Conformance of `Motors`.

use crate::suite::Harness;
use sailbench_hal::{MotorDuty, Motors, SetDutyError};

/// What the ESC outputs must show after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotorOutput {
    /// Armed, at this duty.
    Duty(MotorDuty),
    /// Disarmed: no drive.
    Off,
}

/// Builds a device under test expecting, in order, the given outputs.
pub trait MotorHarness: Harness<Dut: Motors> {
    fn new(expected: &[MotorOutput]) -> Self;
    fn check_step(&mut self, i: usize);
}

const fn duty(left: f64, right: f64) -> MotorDuty {
    MotorDuty { left, right }
}

/// A device under test armed (step 0: at zero) and then driven at `d` (step 1), whose
/// third output must be `last`.
fn armed_and_driven<H: MotorHarness>(d: MotorDuty, last: MotorOutput) -> H {
    let mut h = H::new(&[
        MotorOutput::Duty(MotorDuty::ZERO),
        MotorOutput::Duty(d),
        last,
    ]);
    h.dut().arm().unwrap();
    h.check_step(0);
    h.dut().set_duty(d).unwrap();
    h.check_step(1);
    h
}

pub fn starts_disarmed_and_ignores_duty<H: MotorHarness>() {
    let mut h = H::new(&[]);
    assert!(!h.dut().is_armed());
    assert_eq!(h.dut().set_duty(duty(0.5, 0.7)).unwrap(), MotorDuty::ZERO);
    assert_eq!(h.dut().duty(), MotorDuty::ZERO);
    h.finish();
}

pub fn arm_starts_at_zero_and_duty_is_clipped<H: MotorHarness>() {
    let exp = [
        MotorOutput::Duty(MotorDuty::ZERO),
        MotorOutput::Duty(duty(1.0, 0.0)),
        MotorOutput::Duty(duty(0.25, 0.75)),
    ];
    let mut h = H::new(&exp);
    h.dut().arm().unwrap();
    assert!(h.dut().is_armed());
    assert_eq!(h.dut().duty(), MotorDuty::ZERO);
    h.check_step(0);
    assert_eq!(h.dut().set_duty(duty(1.5, -0.2)).unwrap(), duty(1.0, 0.0));
    h.check_step(1);
    assert_eq!(
        h.dut().set_duty(duty(0.25, 0.75)).unwrap(),
        duty(0.25, 0.75)
    );
    assert_eq!(h.dut().duty(), duty(0.25, 0.75));
    h.check_step(2);
    h.finish();
}

pub fn safe_state_zeroes_the_motors_and_keeps_them_armed<H: MotorHarness>() {
    let mut h: H = armed_and_driven(duty(0.6, 0.3), MotorOutput::Duty(MotorDuty::ZERO));
    h.dut().safe_state().unwrap();
    assert_eq!(h.dut().duty(), MotorDuty::ZERO);
    assert!(h.dut().is_armed());
    h.check_step(2);
    h.finish();
}

pub fn safe_state_when_disarmed_keeps_them_off<H: MotorHarness>() {
    let mut h = H::new(&[MotorOutput::Off]);
    h.dut().safe_state().unwrap();
    assert_eq!(h.dut().duty(), MotorDuty::ZERO);
    h.check_step(0);
    h.finish();
}

pub fn disarm_stops_and_later_duty_is_ignored<H: MotorHarness>() {
    let mut h: H = armed_and_driven(duty(0.9, 0.9), MotorOutput::Off);
    h.dut().disarm().unwrap();
    assert!(!h.dut().is_armed());
    h.check_step(2);
    assert_eq!(h.dut().set_duty(duty(1.0, 1.0)).unwrap(), MotorDuty::ZERO);
    assert_eq!(h.dut().duty(), MotorDuty::ZERO);
    h.finish();
}

pub fn non_finite_duty_is_rejected<H: MotorHarness>() {
    let mut h = H::new(&[MotorOutput::Duty(MotorDuty::ZERO)]);
    h.dut().arm().unwrap();
    h.check_step(0);
    for bad in [duty(f64::NAN, 0.0), duty(0.0, f64::INFINITY)] {
        assert!(matches!(
            h.dut().set_duty(bad),
            Err(SetDutyError::NotFinite { .. })
        ));
    }
    assert_eq!(h.dut().duty(), MotorDuty::ZERO);
    h.finish();
}

macro_rules! instantiate_motor_conformance {
    ($module:ident, $harness:ty) => {
        stamp_conformance!($module, $harness, motors:
            starts_disarmed_and_ignores_duty, arm_starts_at_zero_and_duty_is_clipped,
            safe_state_zeroes_the_motors_and_keeps_them_armed,
            safe_state_when_disarmed_keeps_them_off, disarm_stops_and_later_duty_is_ignored,
            non_finite_duty_is_rejected);
    };
}
