//! Conformance of `SailServo`.

use crate::suite::Harness;
use sailbench_hal::{SailServo, SetSailError};

/// Builds a device under test expecting, in order, the given sail angles.
pub trait SailHarness: Harness<Dut: SailServo> {
    fn new(expected: &[f64]) -> Self;
    fn check_step(&mut self, i: usize);
    fn settle(&mut self);
    const ACTUAL_TOLERANCE_DEG: f64;
}

fn run<H: SailHarness>(cmds: &[f64], expected: &[f64]) -> H {
    let mut h = H::new(expected);
    for (i, (c, e)) in cmds.iter().zip(expected).enumerate() {
        assert_eq!(h.dut().set_angle(*c).expect("accepted"), *e);
        assert_eq!(h.dut().commanded(), *e);
        h.check_step(i);
    }
    h
}

pub fn out_of_range_commands_are_clipped_to_90<H: SailHarness>() {
    run::<H>(&[120.0, -91.0, -1e12], &[90.0, -90.0, -90.0]).finish();
}

pub fn starboard_positive_port_negative_pass_through<H: SailHarness>() {
    let cmds = [45.0, -30.0, 0.0, 89.5];
    let mut h = run::<H>(&cmds, &cmds);
    h.settle();
    assert!((h.dut().actual() - 89.5).abs() <= H::ACTUAL_TOLERANCE_DEG);
    h.finish();
}

pub fn non_finite_commands_are_rejected_and_not_sent<H: SailHarness>() {
    let mut h = H::new(&[]);
    for bad in [f64::NAN, f64::NEG_INFINITY] {
        assert!(matches!(
            h.dut().set_angle(bad),
            Err(SetSailError::NotFinite { .. })
        ));
    }
    assert_eq!(h.dut().commanded(), 0.0);
    h.finish();
}

macro_rules! instantiate_sail_conformance {
    ($module:ident, $harness:ty) => {
        stamp_conformance!($module, $harness, sail:
            out_of_range_commands_are_clipped_to_90, starboard_positive_port_negative_pass_through,
            non_finite_commands_are_rejected_and_not_sent);
    };
}
