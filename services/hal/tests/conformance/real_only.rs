//! Checks that only make sense for the real drivers.

use embedded_hal::i2c::ErrorKind;
use embedded_hal_mock::eh1::delay::NoopDelay;
use embedded_hal_mock::eh1::i2c::{Mock, Transaction as T};
use sailbench_hal::real::{Ina219Power, Pca9685Rudders, PwmBoard, RealRig, RigBuses};
use sailbench_hal::{
    DeviceFault, PowerMonitor, PowerReadError, RudderAngles, RudderServos, SetRudderError,
};

use crate::harness::real::{current_lsb_a, table};
use crate::wire;

#[test]
fn positive_rudder_lengthens_left_pulse_and_shortens_mirrored_right() {
    let t = table();
    let p = &t.pca9685;
    let mut tx = wire::pca_init(0x40, &[0, 1, 2, 3, 4]);
    // +20 deg: left 1750 us = 359 ticks (0x167) on LED0; right (reversed) 1250 us =
    // 256 ticks (0x100) on LED1.
    tx.push(T::write(0x40, vec![0x06, 0, 0, 0x67, 0x01]));
    tx.push(T::write(0x40, vec![0x0A, 0, 0, 0x00, 0x01]));
    let mut mock = Mock::new(&tx);
    let b = PwmBoard::init(mock.clone(), 0x40, p.timing(), &[0, 1, 2, 3, 4]).unwrap();
    let mut r = Pca9685Rudders::new(
        b,
        (p.left_rudder.channel, p.left_rudder.pulse_map()),
        (p.right_rudder.channel, p.right_rudder.pulse_map()),
    );
    r.set_angles(RudderAngles::both(20.0)).unwrap();
    mock.done();
}

#[test]
fn i2c_failure_is_reported_with_its_kind() {
    let t = table();
    let p = &t.pca9685;
    let mut tx = wire::pca_init(0x40, &[0]);
    tx.push(
        wire::pca_pulse(0x40, 0, 1500.0).with_error(ErrorKind::NoAcknowledge(
            embedded_hal::i2c::NoAcknowledgeSource::Address,
        )),
    );
    let mut mock = Mock::new(&tx);
    let b = PwmBoard::init(mock.clone(), 0x40, p.timing(), &[0]).unwrap();
    let mut r = Pca9685Rudders::new(
        b,
        (0, p.left_rudder.pulse_map()),
        (1, p.right_rudder.pulse_map()),
    );
    let e = r.set_angles(RudderAngles::both(0.0)).unwrap_err();
    match e {
        SetRudderError::Device(DeviceFault::I2c { device, kind, .. }) => {
            assert_eq!(device, "PCA9685");
            assert!(matches!(kind, ErrorKind::NoAcknowledge(_)));
        }
        other => panic!("{other:?}"),
    }
    mock.done();
}

#[test]
fn ina219_overflow_flag_is_an_error() {
    let t = table();
    let a = t.ina219.address;
    let lsb = current_lsb_a(&t);
    let mut tx = wire::ina_init(a, wire::ina_cal(lsb, t.ina219.shunt_ohms));
    tx.extend(wire::ina_read(a, 8.0, 1.0, lsb, true));
    let mut mock = Mock::new(&tx);
    let mut p = Ina219Power::init(mock.clone(), a, t.ina219.calibration().unwrap()).unwrap();
    assert_eq!(p.read_power(), Err(PowerReadError::MathOverflow));
    mock.done();
}

#[test]
fn shipped_table_calibration_register_is_0x1052() {
    // 98 uA LSB, 0.1 ohm: trunc(0.04096 / 9.8e-6) = 4179, bit 0 cleared -> 4178.
    let t = table();
    assert_eq!(
        wire::ina_cal(current_lsb_a(&t), t.ina219.shunt_ohms),
        0x1052
    );
}

#[test]
fn real_rig_init_brings_up_all_three_chips_in_order() {
    let t = table();
    let mut pwm = Mock::new(&wire::pca_init(0x40, &[0, 1, 2, 3, 4]));
    let mut power = Mock::new(&wire::ina_init(0x41, 0x1052));
    let mut compass = Mock::new(&wire::bno_init(0x28));
    let buses = RigBuses {
        pwm: pwm.clone(),
        power: power.clone(),
        compass: compass.clone(),
    };
    let rig = RealRig::init(buses, &t, &mut NoopDelay::new()).unwrap();
    drop(rig);
    pwm.done();
    power.done();
    compass.done();
}
