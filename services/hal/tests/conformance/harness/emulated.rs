//! Harnesses for the emulated devices: outputs are checked in the shared state.

use sailbench_hal::emulated::{
    EmulatedCompass, EmulatedDevices, EmulatedMotors, EmulatedPower, EmulatedRudders, EmulatedSail,
    PowerTruth, SharedDevices,
};
use sailbench_hal::RudderAngles;

use crate::suite::compass::CompassHarness;
use crate::suite::motors::{MotorHarness, MotorOutput};
use crate::suite::power::PowerHarness;
use crate::suite::rudder::RudderHarness;
use crate::suite::sail::SailHarness;

fn state(s: &SharedDevices) -> std::sync::MutexGuard<'_, EmulatedDevices> {
    s.lock().unwrap()
}

pub struct Rudders {
    shared: SharedDevices,
    dut: EmulatedRudders,
    expected: Vec<RudderAngles>,
}

impl RudderHarness for Rudders {
    type Dut = EmulatedRudders;
    const ACTUAL_TOLERANCE_DEG: f64 = 0.0;
    fn new(expected: &[RudderAngles]) -> Self {
        let shared = EmulatedDevices::shared();
        Self {
            dut: EmulatedRudders::new(shared.clone()),
            shared,
            expected: expected.to_vec(),
        }
    }
    fn dut(&mut self) -> &mut EmulatedRudders {
        &mut self.dut
    }
    fn check_step(&mut self, i: usize) {
        assert_eq!(state(&self.shared).rudders.commanded, self.expected[i]);
    }
    fn settle(&mut self) {
        state(&self.shared).advance(10.0);
    }
    fn finish(self) {}
}

pub struct Sail {
    shared: SharedDevices,
    dut: EmulatedSail,
    expected: Vec<f64>,
}

impl SailHarness for Sail {
    type Dut = EmulatedSail;
    const ACTUAL_TOLERANCE_DEG: f64 = 0.0;
    fn new(expected: &[f64]) -> Self {
        let shared = EmulatedDevices::shared();
        Self {
            dut: EmulatedSail::new(shared.clone()),
            shared,
            expected: expected.to_vec(),
        }
    }
    fn dut(&mut self) -> &mut EmulatedSail {
        &mut self.dut
    }
    fn check_step(&mut self, i: usize) {
        assert_eq!(state(&self.shared).sail.commanded, self.expected[i]);
    }
    fn settle(&mut self) {
        state(&self.shared).advance(10.0);
    }
    fn finish(self) {}
}

pub struct Motors {
    shared: SharedDevices,
    dut: EmulatedMotors,
    expected: Vec<MotorOutput>,
}

impl MotorHarness for Motors {
    type Dut = EmulatedMotors;
    fn new(expected: &[MotorOutput]) -> Self {
        let shared = EmulatedDevices::shared();
        Self {
            dut: EmulatedMotors::new(shared.clone()),
            shared,
            expected: expected.to_vec(),
        }
    }
    fn dut(&mut self) -> &mut EmulatedMotors {
        &mut self.dut
    }
    fn check_step(&mut self, i: usize) {
        let m = state(&self.shared).motors;
        match self.expected[i] {
            MotorOutput::Duty(d) => assert!(m.armed && m.duty == d, "{m:?} vs {d:?}"),
            MotorOutput::Off => assert!(!m.armed && m.duty == Default::default(), "{m:?}"),
        }
    }
    fn finish(self) {}
}

pub struct Power {
    shared: SharedDevices,
    dut: EmulatedPower,
    truths: Vec<PowerTruth>,
}

impl PowerHarness for Power {
    type Dut = EmulatedPower;
    const TOLERANCE: (f64, f64, f64) = (1e-12, 1e-12, 1e-12);
    fn new(truths: &[PowerTruth]) -> Self {
        let shared = EmulatedDevices::shared();
        Self {
            dut: EmulatedPower::new(shared.clone()),
            shared,
            truths: truths.to_vec(),
        }
    }
    fn before_read(&mut self, i: usize) {
        state(&self.shared).power = self.truths[i];
    }
    fn dut(&mut self) -> &mut EmulatedPower {
        &mut self.dut
    }
    fn finish(self) {}
}

pub struct Compass {
    shared: SharedDevices,
    dut: EmulatedCompass,
    raws: Vec<f64>,
}

impl CompassHarness for Compass {
    type Dut = EmulatedCompass;
    const TOLERANCE_DEG: f64 = 1e-9;
    fn new(raws: &[f64]) -> Self {
        let shared = EmulatedDevices::shared();
        Self {
            dut: EmulatedCompass::new(shared.clone()),
            shared,
            raws: raws.to_vec(),
        }
    }
    fn before_read(&mut self, i: usize) {
        state(&self.shared).compass_raw_deg = self.raws[i];
    }
    fn dut(&mut self) -> &mut EmulatedCompass {
        &mut self.dut
    }
    fn finish(self) {}
}
