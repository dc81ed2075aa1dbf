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
use crate::suite::Harness;

/// An emulated device on a fresh shared state, with what each step must show in it.
pub struct Emulated<D, T> {
    shared: SharedDevices,
    dut: D,
    expected: Vec<T>,
}

impl<D, T: Clone> Emulated<D, T> {
    fn build(new: fn(SharedDevices) -> D, expected: &[T]) -> Self {
        let shared = EmulatedDevices::shared();
        Self {
            dut: new(shared.clone()),
            shared,
            expected: expected.to_vec(),
        }
    }
}

impl<D, T> Harness for Emulated<D, T> {
    type Dut = D;
    fn dut(&mut self) -> &mut D {
        &mut self.dut
    }
    fn finish(self) {}
}

fn state(s: &SharedDevices) -> std::sync::MutexGuard<'_, EmulatedDevices> {
    s.lock().unwrap()
}

/// The harness `$name` of an emulated servo driver `$dut` (the `$servo` of the shared
/// state, positions of type `$angle`): each step's command is checked as the state holds
/// it, exactly, and the servo settles by slewing for 10 s.
macro_rules! servo_harness {
    ($name:ident: $harness:ident for $dut:ident, $angle:ty, $servo:ident) => {
        pub type $name = Emulated<$dut, $angle>;

        impl $harness for $name {
            const ACTUAL_TOLERANCE_DEG: f64 = 0.0;
            fn new(expected: &[$angle]) -> Self {
                Self::build($dut::new, expected)
            }
            fn check_step(&mut self, i: usize) {
                assert_eq!(state(&self.shared).$servo.commanded, self.expected[i]);
            }
            fn settle(&mut self) {
                state(&self.shared).advance(10.0);
            }
        }
    };
}

servo_harness!(Rudders: RudderHarness for EmulatedRudders, RudderAngles, rudders);
servo_harness!(Sail: SailHarness for EmulatedSail, f64, sail);

pub type Motors = Emulated<EmulatedMotors, MotorOutput>;

impl MotorHarness for Motors {
    fn new(expected: &[MotorOutput]) -> Self {
        Self::build(EmulatedMotors::new, expected)
    }
    fn check_step(&mut self, i: usize) {
        let m = state(&self.shared).motors;
        match self.expected[i] {
            MotorOutput::Duty(d) => assert!(m.armed && m.duty == d, "{m:?} vs {d:?}"),
            MotorOutput::Off => assert!(!m.armed && m.duty == Default::default(), "{m:?}"),
        }
    }
}

pub type Power = Emulated<EmulatedPower, PowerTruth>;

impl PowerHarness for Power {
    const TOLERANCE: (f64, f64, f64) = (1e-12, 1e-12, 1e-12);
    fn new(truths: &[PowerTruth]) -> Self {
        Self::build(EmulatedPower::new, truths)
    }
    fn before_read(&mut self, i: usize) {
        state(&self.shared).power = self.expected[i];
    }
}

pub type Compass = Emulated<EmulatedCompass, f64>;

impl CompassHarness for Compass {
    const TOLERANCE_DEG: f64 = 1e-9;
    fn new(raws: &[f64]) -> Self {
        Self::build(EmulatedCompass::new, raws)
    }
    fn before_read(&mut self, i: usize) {
        state(&self.shared).compass_raw_deg = self.expected[i];
    }
}
