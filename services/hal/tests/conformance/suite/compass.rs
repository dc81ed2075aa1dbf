//! Conformance of `Compass`.

use sailbench_geometry::angle::wrap180;
use sailbench_hal::{Compass, SetCompassOffsetError};

/// Builds a device under test serving, read by read, the given sensor headings
/// (degrees, the chip's own 0..360 frame).
pub trait CompassHarness {
    type Dut: Compass;
    fn new(raw_deg: &[f64]) -> Self;
    fn before_read(&mut self, i: usize);
    fn dut(&mut self) -> &mut Self::Dut;
    fn finish(self);
    /// Quantisation of the heading, degrees.
    const TOLERANCE_DEG: f64;
}

fn in_range(h: f64) -> bool {
    h > -180.0 && h <= 180.0
}

pub fn heading_is_wrapped_to_half_open_180<H: CompassHarness>() {
    let raws = [0.0, 90.0, 180.0, 181.0, 270.0, 359.9375];
    let mut h = H::new(&raws);
    for (i, raw) in raws.iter().enumerate() {
        h.before_read(i);
        let got = h.dut().heading_deg().unwrap();
        assert!(in_range(got), "{got}");
        let want = wrap180(*raw);
        assert!(
            wrap180(got - want).abs() <= H::TOLERANCE_DEG,
            "{got} vs {want}"
        );
    }
    h.finish();
}

pub fn offset_is_added_then_wrapped<H: CompassHarness>() {
    let cases = [(10.0, 175.0), (350.0, 40.0), (200.0, -20.0), (0.0, -180.0)];
    let raws: Vec<f64> = cases.iter().map(|c| c.0).collect();
    let mut h = H::new(&raws);
    for (i, (raw, off)) in cases.iter().enumerate() {
        h.dut().set_offset_deg(*off).unwrap();
        assert!(in_range(h.dut().offset_deg()));
        h.before_read(i);
        let got = h.dut().heading_deg().unwrap();
        assert!(in_range(got), "{got}");
        let want = wrap180(raw + off);
        assert!(
            wrap180(got - want).abs() <= H::TOLERANCE_DEG,
            "{got} vs {want}"
        );
    }
    h.finish();
}

pub fn offset_is_stored_wrapped_and_non_finite_rejected<H: CompassHarness>() {
    let mut h = H::new(&[]);
    h.dut().set_offset_deg(540.0).unwrap();
    assert_eq!(h.dut().offset_deg(), 180.0);
    h.dut().set_offset_deg(-190.0).unwrap();
    assert_eq!(h.dut().offset_deg(), 170.0);
    assert!(matches!(
        h.dut().set_offset_deg(f64::NAN),
        Err(SetCompassOffsetError::NotFinite { .. })
    ));
    assert_eq!(h.dut().offset_deg(), 170.0);
    h.finish();
}

macro_rules! instantiate_compass_conformance {
    ($module:ident, $harness:ty) => {
        mod $module {
            use $crate::suite::compass as s;
            #[test]
            fn heading_is_wrapped_to_half_open_180() {
                s::heading_is_wrapped_to_half_open_180::<$harness>();
            }
            #[test]
            fn offset_is_added_then_wrapped() {
                s::offset_is_added_then_wrapped::<$harness>();
            }
            #[test]
            fn offset_is_stored_wrapped_and_non_finite_rejected() {
                s::offset_is_stored_wrapped_and_non_finite_rejected::<$harness>();
            }
        }
    };
}
