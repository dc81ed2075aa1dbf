//! Harnesses for the real drivers over embedded-hal-mock: every expected output or
//! sensor truth becomes the exact I2C transactions the chip would see or answer, and
//! `finish` checks that all of them, and nothing else, happened.

use embedded_hal_mock::eh1::delay::NoopDelay;
use embedded_hal_mock::eh1::i2c::{Mock, Transaction};
use sailbench_hal::emulated::PowerTruth;
use sailbench_hal::real::{
    Bno055Compass, Ina219Power, Pca9685Motors, Pca9685Rudders, Pca9685Sail, PwmBoard,
};
use sailbench_hal::rig::{Pca9685Table, PinTable, ServoChannel};
use sailbench_hal::RudderAngles;

use crate::suite::compass::CompassHarness;
use crate::suite::motors::{MotorHarness, MotorOutput};
use crate::suite::power::PowerHarness;
use crate::suite::rudder::RudderHarness;
use crate::suite::sail::SailHarness;
use crate::suite::Harness;
use crate::wire;

/// A real driver over a mock; `finish` checks the mock saw every expected transaction.
pub struct Real<D> {
    mock: Mock,
    dut: D,
}

impl<D> Harness for Real<D> {
    type Dut = D;
    fn dut(&mut self) -> &mut D {
        &mut self.dut
    }
    fn finish(mut self) {
        self.mock.done();
    }
}

pub fn table() -> PinTable {
    PinTable::hybrid_sailboat_ii().expect("shipped table")
}

fn channels(t: &PinTable) -> [u8; 5] {
    let p = &t.pca9685;
    [
        p.left_rudder.channel,
        p.right_rudder.channel,
        p.sail.channel,
        p.left_esc.channel,
        p.right_esc.channel,
    ]
}

fn servo_pulse(addr: u8, s: &ServoChannel, deg: f64) -> Transaction {
    let sign = match s.direction {
        sailbench_hal::pulse::Direction::Normal => 1.0,
        sailbench_hal::pulse::Direction::Reversed => -1.0,
    };
    wire::pca_pulse(
        addr,
        s.channel,
        wire::servo_us(deg, sign, s.trim_deg, s.travel_deg),
    )
}

/// The shipped table, and a PWM board over a mock expecting its init and then, step by
/// step, the transactions `step` gives for each of `expected` on the table's PCA9685.
fn board<E>(
    expected: &[E],
    step: impl Fn(&Pca9685Table, &E) -> Vec<Transaction>,
) -> (PinTable, Mock, PwmBoard<Mock>) {
    let t = table();
    let p = &t.pca9685;
    let mut tx = wire::pca_init(p.address, &channels(&t));
    tx.extend(expected.iter().flat_map(|e| step(p, e)));
    let mock = Mock::new(&tx);
    let b = PwmBoard::init(mock.clone(), p.address, p.timing(), &channels(&t)).expect("init");
    (t, mock, b)
}

pub type Rudders = Real<Pca9685Rudders<Mock>>;

impl RudderHarness for Rudders {
    /// 4.88 us ticks over 12.5 us per degree: half a tick is 0.2 degrees.
    const ACTUAL_TOLERANCE_DEG: f64 = 0.2;
    fn new(expected: &[RudderAngles]) -> Self {
        let (t, mock, b) = board(expected, |p, e| {
            vec![
                servo_pulse(p.address, &p.left_rudder, e.left_deg),
                servo_pulse(p.address, &p.right_rudder, e.right_deg),
            ]
        });
        let p = &t.pca9685;
        let dut = Pca9685Rudders::new(
            b,
            (p.left_rudder.channel, p.left_rudder.pulse_map()),
            (p.right_rudder.channel, p.right_rudder.pulse_map()),
        );
        Real { mock, dut }
    }
    fn check_step(&mut self, _: usize) {}
    fn settle(&mut self) {}
}

pub type Sail = Real<Pca9685Sail<Mock>>;

impl SailHarness for Sail {
    /// 4.88 us ticks over 5.56 us per degree.
    const ACTUAL_TOLERANCE_DEG: f64 = 0.45;
    fn new(expected: &[f64]) -> Self {
        let (t, mock, b) = board(expected, |p, e| vec![servo_pulse(p.address, &p.sail, *e)]);
        let p = &t.pca9685;
        let dut = Pca9685Sail::new(b, p.sail.channel, p.sail.pulse_map());
        Real { mock, dut }
    }
    fn check_step(&mut self, _: usize) {}
    fn settle(&mut self) {}
}

pub type Motors = Real<Pca9685Motors<Mock>>;

impl MotorHarness for Motors {
    fn new(expected: &[MotorOutput]) -> Self {
        let esc_us = |stop: f64, full: f64, d: f64| stop + d * (full - stop);
        let (t, mock, b) = board(expected, |p, e| {
            let (l, r) = (p.left_esc, p.right_esc);
            match e {
                MotorOutput::Duty(d) => vec![
                    wire::pca_pulse(
                        p.address,
                        l.channel,
                        esc_us(l.stop_pulse_us, l.full_pulse_us, d.left),
                    ),
                    wire::pca_pulse(
                        p.address,
                        r.channel,
                        esc_us(r.stop_pulse_us, r.full_pulse_us, d.right),
                    ),
                ],
                MotorOutput::Off => vec![
                    wire::pca_off(p.address, l.channel),
                    wire::pca_off(p.address, r.channel),
                ],
            }
        });
        let (l, r) = (t.pca9685.left_esc, t.pca9685.right_esc);
        let dut = Pca9685Motors::new(b, (l.channel, l.pulse_map()), (r.channel, r.pulse_map()));
        Real { mock, dut }
    }
    fn check_step(&mut self, _: usize) {}
}

/// Current LSB of the shipped table: ceil(3.2 A / 2^15) in whole microamperes.
pub fn current_lsb_a(t: &PinTable) -> f64 {
    (t.ina219.max_expected_current_a * 1e6 / 32768.0).ceil() * 1e-6
}

pub type Power = Real<Ina219Power<Mock>>;

impl PowerHarness for Power {
    /// 4 mV bus LSB; 98 uA current LSB; power LSB 20 x 98 uW plus truncation.
    const TOLERANCE: (f64, f64, f64) = (0.002, 0.000_05, 0.004);
    fn new(truths: &[PowerTruth]) -> Self {
        let t = table();
        let a = t.ina219.address;
        let lsb = current_lsb_a(&t);
        let mut tx = wire::ina_init(a, wire::ina_cal(lsb, t.ina219.shunt_ohms));
        for tr in truths {
            tx.extend(wire::ina_read(
                a,
                tr.bus_voltage_v,
                tr.current_a,
                lsb,
                false,
            ));
        }
        let mock = Mock::new(&tx);
        let dut =
            Ina219Power::init(mock.clone(), a, t.ina219.calibration().unwrap()).expect("init");
        Real { mock, dut }
    }
    fn before_read(&mut self, _: usize) {}
}

pub type Compass = Real<Bno055Compass<Mock>>;

impl CompassHarness for Compass {
    /// Half of the 1/16 degree LSB.
    const TOLERANCE_DEG: f64 = 1.0 / 32.0;
    fn new(raws: &[f64]) -> Self {
        let t = table();
        let a = t.compass.address;
        let mut tx = wire::bno_init(a);
        for r in raws {
            tx.extend(wire::bno_read(a, *r));
        }
        let mock = Mock::new(&tx);
        let dut = Bno055Compass::init(mock.clone(), a, t.compass.offset_deg, &mut NoopDelay::new())
            .expect("init");
        Real { mock, dut }
    }
    fn before_read(&mut self, _: usize) {}
}
