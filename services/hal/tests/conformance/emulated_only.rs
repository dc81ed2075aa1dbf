//! Checks that only make sense for the emulation.

use sailbench_hal::emulated::{EmulatedDevices, EmulatedRig, PowerTruth};
use sailbench_hal::{
    Compass, DeviceFault, HeadingReadError, PowerMonitor, PowerReadError, RudderAngles,
    RudderServos, SailServo,
};

#[test]
fn servos_slew_at_the_configured_rate_with_time_passed_in() {
    let mut rig = EmulatedRig::new();
    rig.rudders.set_angles(RudderAngles::both(30.0)).unwrap();
    rig.sail.set_angle(-60.0).unwrap();
    rig.shared.lock().unwrap().advance(0.02); // 500 deg/s -> 10 deg
    assert_eq!(rig.rudders.actual(), RudderAngles::both(10.0));
    assert_eq!(rig.sail.actual(), -10.0);
    rig.shared.lock().unwrap().advance(1.0);
    assert_eq!(rig.rudders.actual(), RudderAngles::both(30.0));
    assert_eq!(rig.sail.actual(), -60.0);
}

#[test]
fn offline_sensors_report_device_faults() {
    let mut rig = EmulatedRig::new();
    {
        let mut d = rig.shared.lock().unwrap();
        d.power_offline = true;
        d.compass_offline = true;
    }
    assert!(matches!(
        rig.power.read_power(),
        Err(PowerReadError::Device(DeviceFault::Offline { .. }))
    ));
    assert!(matches!(
        rig.compass.heading_deg(),
        Err(HeadingReadError::Device(DeviceFault::Offline { .. }))
    ));
}

#[test]
fn non_finite_environment_values_are_rejected() {
    let shared = EmulatedDevices::shared();
    let mut rig = EmulatedRig::on(shared.clone());
    shared.lock().unwrap().power = PowerTruth {
        bus_voltage_v: f64::NAN,
        current_a: 1.0,
    };
    shared.lock().unwrap().compass_raw_deg = f64::INFINITY;
    assert!(matches!(
        rig.power.read_power(),
        Err(PowerReadError::NotFinite {
            quantity: "bus_voltage_v",
            ..
        })
    ));
    assert!(matches!(
        rig.compass.heading_deg(),
        Err(HeadingReadError::NotFinite { .. })
    ));
}
