//! Conformance of `PowerMonitor`.

use crate::suite::Harness;
use sailbench_hal::emulated::PowerTruth;
use sailbench_hal::PowerMonitor;

/// Builds a device under test serving, read by read, the given battery truths.
pub trait PowerHarness: Harness<Dut: PowerMonitor> {
    fn new(truths: &[PowerTruth]) -> Self;
    /// Makes the i-th truth the next one read.
    fn before_read(&mut self, i: usize);
    /// Quantisation of voltage (V), current (A) and power (W).
    const TOLERANCE: (f64, f64, f64);
}

fn truth(bus_voltage_v: f64, current_a: f64) -> PowerTruth {
    PowerTruth {
        bus_voltage_v,
        current_a,
    }
}

pub fn reads_are_finite_and_match_the_truth<H: PowerHarness>() {
    // The paper's battery window is 7.8-8.4 V; currents up to near full scale.
    let truths = [truth(8.4, 0.0), truth(8.1, 1.25), truth(7.8, 2.9)];
    let (tv, ti, _) = H::TOLERANCE;
    let mut h = H::new(&truths);
    for (i, t) in truths.iter().enumerate() {
        h.before_read(i);
        let r = h.dut().read_power().expect("read");
        assert!(r.bus_voltage_v.is_finite() && r.current_a.is_finite() && r.power_w.is_finite());
        assert!(
            (r.bus_voltage_v - t.bus_voltage_v).abs() <= tv,
            "{r:?} vs {t:?}"
        );
        assert!((r.current_a - t.current_a).abs() <= ti, "{r:?} vs {t:?}");
    }
    h.finish();
}

pub fn power_is_voltage_times_current<H: PowerHarness>() {
    let truths = [truth(8.2, 0.5), truth(7.9, 2.0), truth(8.0, 3.1)];
    let (_, _, tp) = H::TOLERANCE;
    let mut h = H::new(&truths);
    for i in 0..truths.len() {
        h.before_read(i);
        let r = h.dut().read_power().expect("read");
        let vi = r.bus_voltage_v * r.current_a;
        assert!(
            (r.power_w - vi).abs() <= 0.01 * vi.abs() + tp,
            "{r:?}: P vs V*I = {vi}"
        );
    }
    h.finish();
}

macro_rules! instantiate_power_conformance {
    ($module:ident, $harness:ty) => {
        stamp_conformance!($module, $harness, power:
            reads_are_finite_and_match_the_truth, power_is_voltage_times_current);
    };
}
