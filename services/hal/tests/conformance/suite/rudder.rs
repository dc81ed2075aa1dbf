//! Conformance of `RudderServos`.

use crate::suite::Harness;
use sailbench_hal::{RudderAngles, RudderServos, SetRudderError};

/// Builds a device under test expecting, in order, the given physical outputs.
pub trait RudderHarness: Harness<Dut: RudderServos> {
    /// `expected[i]` is what the i-th accepted command must put on the rudders.
    fn new(expected: &[RudderAngles]) -> Self;
    /// Checks the output side after the i-th accepted command.
    fn check_step(&mut self, i: usize);
    /// Lets the servos reach their command (emulation: advance its time).
    fn settle(&mut self);
    /// How far `actual()` may sit from `commanded()` once settled, degrees.
    const ACTUAL_TOLERANCE_DEG: f64;
}

const fn angles(left_deg: f64, right_deg: f64) -> RudderAngles {
    RudderAngles {
        left_deg,
        right_deg,
    }
}

fn run<H: RudderHarness>(cmds: &[RudderAngles], expected: &[RudderAngles]) -> H {
    let mut h = H::new(expected);
    for (i, (c, e)) in cmds.iter().zip(expected).enumerate() {
        let applied = h.dut().set_angles(*c).expect("command accepted");
        assert_eq!(applied, *e, "set_angles returns the clipped command");
        assert_eq!(h.dut().commanded(), *e);
        h.check_step(i);
    }
    h
}

pub fn out_of_range_commands_are_clipped_to_40<H: RudderHarness>() {
    let cmds = [
        angles(55.0, -70.0),
        RudderAngles::both(1e9),
        RudderAngles::both(-40.0001),
    ];
    let exp = [
        angles(40.0, -40.0),
        RudderAngles::both(40.0),
        RudderAngles::both(-40.0),
    ];
    run::<H>(&cmds, &exp).finish();
}

pub fn in_range_commands_keep_their_sign<H: RudderHarness>() {
    let cmds = [
        angles(12.5, -7.0),
        RudderAngles::both(-33.0),
        RudderAngles::both(0.0),
    ];
    run::<H>(&cmds, &cmds).finish();
}

pub fn actual_follows_commanded_once_settled<H: RudderHarness>() {
    let cmds = [angles(25.0, -18.0)];
    let mut h = run::<H>(&cmds, &cmds);
    h.settle();
    let a = h.dut().actual();
    assert!(
        (a.left_deg - 25.0).abs() <= H::ACTUAL_TOLERANCE_DEG,
        "{a:?}"
    );
    assert!(
        (a.right_deg + 18.0).abs() <= H::ACTUAL_TOLERANCE_DEG,
        "{a:?}"
    );
    h.finish();
}

pub fn non_finite_commands_are_rejected_and_not_sent<H: RudderHarness>() {
    let mut h = H::new(&[]);
    for bad in [angles(f64::NAN, 0.0), angles(0.0, f64::INFINITY)] {
        let e = h.dut().set_angles(bad).unwrap_err();
        assert!(matches!(e, SetRudderError::NotFinite { .. }), "{e}");
    }
    assert_eq!(h.dut().commanded(), RudderAngles::default());
    h.finish();
}

macro_rules! instantiate_rudder_conformance {
    ($module:ident, $harness:ty) => {
        stamp_conformance!($module, $harness, rudder:
            out_of_range_commands_are_clipped_to_40, in_range_commands_keep_their_sign,
            actual_follows_commanded_once_settled, non_finite_commands_are_rejected_and_not_sent);
    };
}
