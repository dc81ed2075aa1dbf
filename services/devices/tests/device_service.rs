//! The device service over the emulated drivers: commands reach the devices, readings reach
//! the bus, and a broken device is counted without stopping the others.

use sailbench_bus::{Bus, Node, Service, StepCtx};
use sailbench_bus_schema::*;
use sailbench_devices::{CommandSources, DeviceService, Devices};
use sailbench_hal::emulated::{
    EmulatedCompass, EmulatedMotors, EmulatedPower, EmulatedRig, EmulatedRudders, EmulatedSail,
    SharedDevices,
};

fn ctx(step: u64) -> StepCtx {
    StepCtx {
        step,
        now_ns: step * 20_000_000,
        dt_ns: 20_000_000,
    }
}

fn rudder_cmd(left_deg: f32, right_deg: f32) -> RudderCommand {
    RudderCommand {
        header: Header::default(),
        left_deg,
        right_deg,
    }
}

fn motor_cmd(left_duty: f32, right_duty: f32) -> MotorCommand {
    MotorCommand {
        header: Header::default(),
        left_duty,
        right_duty,
    }
}

type EmulatedService =
    DeviceService<EmulatedRudders, EmulatedSail, EmulatedMotors, EmulatedPower, EmulatedCompass>;

/// A device service (node "devices", power every 5 steps) over a fresh emulated rig that
/// obeys `sources`, with its node and the rig's shared state.
fn emulated_service(bus: &Bus, sources: CommandSources) -> (Node, EmulatedService, SharedDevices) {
    let rig = EmulatedRig::new();
    let shared = rig.shared.clone();
    let node = Node::new(bus, "devices").expect("node");
    let svc = DeviceService::new(&node, Devices::from(rig), 5, sources).expect("service");
    (node, svc, shared)
}

#[test]
fn commands_reach_devices_and_a_dead_compass_does_not_stop_the_rudders() {
    let bus = Bus::in_process();
    let (_node, mut svc, shared) = emulated_service(&bus, CommandSources::named("pc", "pc", "pc"));
    let pc = Node::new(&bus, "pc").expect("node");
    let mut rudder = pc.publisher(RUDDER_CMD).expect("pub");
    let mut motor = pc.publisher(MOTOR_CMD).expect("pub");
    let mut compass = pc.subscriber(COMPASS).expect("sub");
    let mut state = pc.subscriber(RUDDER_STATE).expect("sub");
    let mut motors = pc.subscriber(MOTOR_STATE).expect("sub");

    shared.lock().expect("lock").compass_raw_deg = 30.0;
    rudder.publish(0, rudder_cmd(55.0, -10.0)).expect("pub");
    motor.publish(0, motor_cmd(0.5, 2.0)).expect("pub");
    svc.step(&ctx(1)).expect("step");
    let d = shared.lock().expect("lock").clone();
    assert_eq!(
        (d.rudders.commanded.left_deg, d.rudders.commanded.right_deg),
        (40.0, -10.0),
        "clipped to 40"
    );
    assert!(d.motors.armed);
    assert_eq!(
        (d.motors.duty.left, d.motors.duty.right),
        (0.5, 1.0),
        "duty clipped to 1"
    );
    assert_eq!(
        compass
            .latest(ctx(2).now_ns)
            .expect("recv")
            .map(|c| c.heading_deg),
        Some(30.0)
    );
    assert!(motors
        .latest(ctx(2).now_ns)
        .expect("recv")
        .is_some_and(|m| m.armed));

    // The compass dies: it is counted, the rudders keep being driven and reported.
    shared.lock().expect("lock").compass_offline = true;
    rudder
        .publish(ctx(2).now_ns, rudder_cmd(5.0, 5.0))
        .expect("pub");
    svc.step(&ctx(3))
        .expect("a dead compass must not fail the step");
    assert_eq!(svc.errors()[4], 1);
    assert_eq!(shared.lock().expect("lock").rudders.commanded.left_deg, 5.0);
    assert!(state.latest(ctx(4).now_ns).expect("recv").is_some());
    assert!(
        compass.latest(ctx(4).now_ns).expect("recv").is_none(),
        "no heading from a dead compass"
    );

    // A command the ESCs reject (NaN) puts the motors into their safe state.
    motor
        .publish(ctx(3).now_ns, motor_cmd(f32::NAN, 0.3))
        .expect("pub");
    svc.step(&ctx(4)).expect("step");
    let d = shared.lock().expect("lock").clone();
    assert_eq!((d.motors.duty.left, d.motors.duty.right), (0.0, 0.0));
    assert_eq!(svc.errors()[2], 1);
}

#[test]
fn commands_from_a_source_that_is_not_the_controller_are_ignored_and_counted() {
    let bus = Bus::in_process();
    let sources = CommandSources::named("rudder", "sail", "motor");
    let (_node, mut svc, shared) = emulated_service(&bus, sources);
    let motor_ctl = Node::new(&bus, "motor").expect("node");
    let intruder = Node::new(&bus, "sailbench-put").expect("node");
    let mut good = motor_ctl.publisher(MOTOR_CMD).expect("pub");
    let mut bad = intruder.publisher(MOTOR_CMD).expect("pub");
    let mut bad_rudder = intruder.publisher(RUDDER_CMD).expect("pub");
    let cmd = |duty: f32| motor_cmd(duty, 0.0);
    for _ in 0..3 {
        bad.publish(0, cmd(0.777)).expect("pub");
    }
    bad_rudder.publish(0, rudder_cmd(30.0, 30.0)).expect("pub");
    svc.step(&ctx(1)).expect("step");
    let d = shared.lock().expect("lock").clone();
    assert!(!d.motors.armed, "a foreign command armed the motors");
    assert_eq!(d.motors.duty.left, 0.0);
    assert_eq!(d.rudders.commanded.left_deg, 0.0);
    let foreign = svc.foreign_commands();
    assert_eq!(
        foreign.get(&("motor/cmd", intruder.id())),
        Some(&3),
        "{foreign:?}"
    );
    assert_eq!(
        foreign.get(&("rudder/cmd", intruder.id())),
        Some(&1),
        "{foreign:?}"
    );
    assert_eq!(
        svc.failsafe().state(),
        sailbench_devices::FailsafeState::Waiting,
        "a foreign command fed the failsafe"
    );

    // The controller's command is obeyed, the intruder's of the same step is not.
    bad.publish(ctx(1).now_ns, cmd(0.777)).expect("pub");
    good.publish(ctx(1).now_ns, cmd(0.25)).expect("pub");
    bad.publish(ctx(1).now_ns, cmd(0.777)).expect("pub");
    svc.step(&ctx(2)).expect("step");
    let d = shared.lock().expect("lock").clone();
    assert!(d.motors.armed);
    assert_eq!(d.motors.duty.left, 0.25);
    assert_eq!(
        svc.foreign_commands().get(&("motor/cmd", intruder.id())),
        Some(&5)
    );
}
