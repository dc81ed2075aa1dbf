//! The boat services and the environment services sail the paper's course over the bus.

use sailbench_boat::{build, BoatSetup, SERVICES};
use sailbench_bus::lockstep::{run_in_process, RunSpec};
use sailbench_bus::{Bus, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use sailbench_control::{ControllerConfig, ForceMap, SailChooser};
use sailbench_env::{ActuatorLimits, ActuatorService, PhysicsService};
use sailbench_physics::{force_map, BoatState, Params};

/// Perfect sensors: the true pose as compass and camera fix. Stands in for the sensor
/// emulators so this test sees the bus wiring alone.
struct TruthSensors {
    pose: Subscriber<TruePose>,
    compass: Publisher<CompassHeading>,
    fix: Publisher<CameraFix>,
}

impl Service for TruthSensors {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        if let Some(p) = self.pose.latest(ctx.now_ns)? {
            let now = ctx.now_ns;
            self.compass.publish(
                now,
                CompassHeading {
                    header: Header::at(now),
                    heading_deg: p.heading_deg as f32,
                },
            )?;
            self.fix.publish(
                now,
                CameraFix {
                    header: Header::at(now),
                    x_m: p.x_m as f32,
                    y_m: p.y_m as f32,
                    quality: 1.0,
                    frame_id: ctx.step as u32,
                    camera: 0,
                    valid: true,
                },
            )?;
        }
        Ok(())
    }
}

/// Collects loop and wall events.
struct Watch {
    events: Subscriber<RunEvent>,
    loops: std::sync::Arc<std::sync::Mutex<Vec<(u64, u8)>>>,
}

impl Service for Watch {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let mut l = self.loops.lock().expect("lock");
        for e in self.events.drain(ctx.now_ns)? {
            l.push((e.header.time_ns, e.kind));
        }
        Ok(())
    }
}

fn sail(theta: f64) -> Vec<(u64, u8)> {
    let params = Params::paper_defaults();
    let csv = force_map::generate(&params).to_csv("generated for the test");
    let mut controller = ControllerConfig::default();
    controller.course.theta_deg = theta;
    let setup = BoatSetup {
        controller: controller.clone(),
        sail: SailChooser::new(ForceMap::from_csv_str(&csv, "generated").expect("map")),
    };
    let bus = Bus::in_process();
    let mut members: Vec<(Node, Box<dyn Service>)> = Vec::new();
    let start = BoatState::at_rest(
        controller.course.start_x_m,
        controller.course.start_y_m,
        90.0,
    );
    let n = Node::new(&bus, "physics").expect("node");
    let physics = PhysicsService::new(&n, params, 3, start).expect("physics");
    members.push((n, Box::new(physics)));
    let n = Node::new(&bus, "actuators").expect("node");
    let act = ActuatorService::new(&n, ActuatorLimits::default()).expect("actuators");
    members.push((n, Box::new(act)));
    let n = Node::new(&bus, "sensors").expect("node");
    let sensors = TruthSensors {
        pose: n.subscriber(POSE).expect("sub"),
        compass: n.publisher(COMPASS).expect("pub"),
        fix: n.publisher(CAMERA_FIX).expect("pub"),
    };
    members.push((n, Box::new(sensors)));
    for name in SERVICES {
        let n = Node::new(&bus, name).expect("node");
        let svc = build(name, &n, &setup).expect("service");
        members.push((n, svc));
    }
    let loops = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let n = Node::new(&bus, "watch").expect("node");
    let watch = Watch {
        events: n.subscriber(EVENTS).expect("sub"),
        loops: loops.clone(),
    };
    members.push((n, Box::new(watch)));
    run_in_process(&mut members, &RunSpec::new(20_000_000, 20_000)).expect("run");
    let v = loops.lock().expect("lock").clone();
    v
}

#[test]
fn boat_sails_five_loops_over_the_bus_at_40_degrees() {
    let events = sail(40.0);
    let loop_done: Vec<u64> = events
        .iter()
        .filter(|e| e.1 == EventKind::LoopDone.code())
        .map(|e| e.0)
        .collect();
    let walls = events
        .iter()
        .filter(|e| e.1 == EventKind::LeftPool.code())
        .count();
    assert!(
        loop_done.len() >= 5,
        "only {} loops in 400 s",
        loop_done.len()
    );
    let mut last = 0;
    for t in &loop_done[..5] {
        let secs = (t - last) as f64 * 1e-9;
        assert!((40.0..90.0).contains(&secs), "loop took {secs:.1} s");
        last = *t;
    }
    assert_eq!(walls, 0, "the boat touched a wall");
    let tacks = events
        .iter()
        .filter(|e| e.1 == EventKind::TackStart.code())
        .count();
    assert!(tacks >= 10, "{tacks} tacks in 5+ loops");
}
