//! Conformance of `Compass`.

use crate::suite::Harness;
use sailbench_geometry::angle::wrap180;
use sailbench_hal::{Compass, SetCompassOffsetError};

/// Builds a device under test serving, read by read, the given sensor headings
/// (degrees, the chip's own 0..360 frame).
pub trait CompassHarness: Harness<Dut: Compass> {
    fn new(raw_deg: &[f64]) -> Self;
    fn before_read(&mut self, i: usize);
    /// Quantisation of the heading, degrees.
    const TOLERANCE_DEG: f64;
}

fn in_range(h: f64) -> bool {
    h > -180.0 && h <= 180.0
}

/// Reads the i-th heading: in range, and within the tolerance of `want`.
fn check_heading<H: CompassHarness>(h: &mut H, i: usize, want: f64) {
    h.before_read(i);
    let got = h.dut().heading_deg().unwrap();
    assert!(in_range(got), "{got}");
    assert!(
        wrap180(got - want).abs() <= H::TOLERANCE_DEG,
        "{got} vs {want}"
    );
}

pub fn heading_is_wrapped_to_half_open_180<H: CompassHarness>() {
    let raws = [0.0, 90.0, 180.0, 181.0, 270.0, 359.9375];
    let mut h = H::new(&raws);
    for (i, raw) in raws.iter().enumerate() {
        check_heading(&mut h, i, wrap180(*raw));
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
        check_heading(&mut h, i, wrap180(raw + off));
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
        stamp_conformance!($module, $harness, compass:
            heading_is_wrapped_to_half_open_180, offset_is_added_then_wrapped,
            offset_is_stored_wrapped_and_non_finite_rejected);
    };
}
