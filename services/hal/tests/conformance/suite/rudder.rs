//! Conformance of `RudderServos`.

use sailbench_hal::{RudderAngles, RudderServos, SetRudderError};

/// Builds a device under test expecting, in order, the given physical outputs.
pub trait RudderHarness {
    type Dut: RudderServos;
    /// `expected[i]` is what the i-th accepted command must put on the rudders.
    fn new(expected: &[RudderAngles]) -> Self;
    fn dut(&mut self) -> &mut Self::Dut;
    /// Checks the output side after the i-th accepted command.
    fn check_step(&mut self, i: usize);
    /// Lets the servos reach their command (emulation: advance its time).
    fn settle(&mut self);
    /// Checks that nothing else happened.
    fn finish(self);
    /// How far `actual()` may sit from `commanded()` once settled, degrees.
    const ACTUAL_TOLERANCE_DEG: f64;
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
        RudderAngles {
            left_deg: 55.0,
            right_deg: -70.0,
        },
        RudderAngles::both(1e9),
        RudderAngles::both(-40.0001),
    ];
    let exp = [
        RudderAngles {
            left_deg: 40.0,
            right_deg: -40.0,
        },
        RudderAngles::both(40.0),
        RudderAngles::both(-40.0),
    ];
    run::<H>(&cmds, &exp).finish();
}

pub fn in_range_commands_keep_their_sign<H: RudderHarness>() {
    let cmds = [
        RudderAngles {
            left_deg: 12.5,
            right_deg: -7.0,
        },
        RudderAngles::both(-33.0),
        RudderAngles::both(0.0),
    ];
    run::<H>(&cmds, &cmds).finish();
}

pub fn actual_follows_commanded_once_settled<H: RudderHarness>() {
    let cmds = [RudderAngles {
        left_deg: 25.0,
        right_deg: -18.0,
    }];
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
    for bad in [
        RudderAngles {
            left_deg: f64::NAN,
            right_deg: 0.0,
        },
        RudderAngles {
            left_deg: 0.0,
            right_deg: f64::INFINITY,
        },
    ] {
        let e = h.dut().set_angles(bad).unwrap_err();
        assert!(matches!(e, SetRudderError::NotFinite { .. }), "{e}");
    }
    assert_eq!(h.dut().commanded(), RudderAngles::default());
    h.finish();
}

macro_rules! instantiate_rudder_conformance {
    ($module:ident, $harness:ty) => {
        mod $module {
            use $crate::suite::rudder as s;
            #[test]
            fn out_of_range_commands_are_clipped_to_40() {
                s::out_of_range_commands_are_clipped_to_40::<$harness>();
            }
            #[test]
            fn in_range_commands_keep_their_sign() {
                s::in_range_commands_keep_their_sign::<$harness>();
            }
            #[test]
            fn actual_follows_commanded_once_settled() {
                s::actual_follows_commanded_once_settled::<$harness>();
            }
            #[test]
            fn non_finite_commands_are_rejected_and_not_sent() {
                s::non_finite_commands_are_rejected_and_not_sent::<$harness>();
            }
        }
    };
}
