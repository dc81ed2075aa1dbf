use std::path::PathBuf;
use std::sync::atomic::Ordering;

use sailbench_boat::BoatSetup;
use sailbench_bus::lockstep::RunError;
use sailbench_bus::{Bus, BusError, Node, Service, StepCtx};
use sailbench_env::{
    ActuatorService, CompassService, PhysicsService, PowerModuleService, StarService,
};
use sailbench_physics::{BoatState, Params};
use sailbench_sensors::{ElectricalParams, SensorsParams, StarParams};

use crate::report::{ReportService, RunRecord};

/// The services of a bench with their nodes, in stepping order.
pub type Members = Vec<(Node, Box<dyn Service>)>;

/// Everything the fully emulated rig is built from.
#[derive(Debug, Clone)]
pub struct EmulationSetup {
    /// Boat and pool physics.
    pub physics: Params,
    /// Compass and servos.
    pub sensors: SensorsParams,
    /// STAr cameras.
    pub star: StarParams,
    /// Electrical model, battery, INA219.
    pub electrical: ElectricalParams,
    /// Controller settings and the force map.
    pub boat: BoatSetup,
    /// Seed of every noise source (each service derives its own).
    pub seed: u64,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum SailError {
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// A service failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A boat service could not be built.
    #[error(transparent)]
    Build(#[from] sailbench_boat::BuildError),
    /// The service name is unknown.
    #[error("unknown service '{0}': expected one of {list}", list = RIG_SERVICES.join(", "))]
    Unknown(String),
}

/// Every service of the emulated bench, in the order an in-process runner steps them
/// (any order gives the same run: steps see only earlier steps' messages).
pub const RIG_SERVICES: &[&str] = &[
    "physics",
    "actuators",
    "compass",
    "star",
    "power-module",
    "course",
    "rudder",
    "sail",
    "motor",
    "power",
];

/// Builds one service of the emulated bench on `node`.
pub fn build_service(
    name: &str,
    node: &Node,
    setup: &EmulationSetup,
) -> Result<Box<dyn Service>, SailError> {
    let s = setup.seed;
    Ok(match name {
        "physics" => {
            let c = &setup.boat.controller.course;
            let start = BoatState::at_rest(c.start_x_m, c.start_y_m, c.wind_from_deg + 90.0);
            Box::new(PhysicsService::new(node, setup.physics, s, start)?)
        }
        "actuators" => Box::new(ActuatorService::new(node, &setup.sensors)?),
        "compass" => Box::new(CompassService::new(
            node,
            setup.sensors.compass,
            s.wrapping_add(1),
        )?),
        "star" => Box::new(StarService::new(
            node,
            setup.star.clone(),
            s.wrapping_add(2),
        )?),
        "power-module" => Box::new(PowerModuleService::new(
            node,
            &setup.electrical,
            s.wrapping_add(3),
        )?),
        "devices" => Box::new(crate::devices::emulated_devices(
            node,
            setup,
            sailbench_devices::DEFAULT_COMMAND_TIMEOUT_NS,
        )?),
        n if sailbench_boat::SERVICES.contains(&n) => sailbench_boat::build(n, node, &setup.boat)?,
        other => return Err(SailError::Unknown(other.to_string())),
    })
}

/// The bench with the boat's devices behind the hardware traits: the Pi's device service
/// over the emulated twins of the real drivers, fed by the environment, in place of the
/// actuator, compass and power-module emulators.
pub fn hal_emulation(bus: &Bus, setup: &EmulationSetup) -> Result<Members, SailError> {
    use sailbench_devices::{DeviceService, Devices, EmulatedFeed};
    use sailbench_hal::emulated::EmulatedRig;
    let rig = EmulatedRig::new();
    let mut members: Vec<(Node, Box<dyn Service>)> = Vec::new();
    let node = Node::new(bus, "physics")?;
    let svc = build_service("physics", &node, setup)?;
    members.push((node, svc));
    let node = Node::new(bus, "device-feed")?;
    let feed = EmulatedFeed::new(&node, rig.shared.clone(), &setup.electrical)?;
    members.push((node, Box::new(feed)));
    let node = Node::new(bus, "devices")?;
    let devices = Devices {
        rudders: rig.rudders,
        sail: rig.sail,
        motors: rig.motors,
        power: rig.power,
        compass: rig.compass,
    };
    // The INA219 is read at 10 Hz, as on the boat.
    let dt = setup.physics.env.sim.dt_s;
    let every = ((0.1 / dt).round() as u64).max(1);
    let svc = DeviceService::new(&node, devices, every)?;
    members.push((node, Box::new(svc)));
    for name in ["star", "course", "rudder", "sail", "motor", "power"] {
        let node = Node::new(bus, name)?;
        let svc = build_service(name, &node, setup)?;
        members.push((node, svc));
    }
    Ok(members)
}

/// Every service of the bench on `bus`.
pub fn full_emulation(bus: &Bus, setup: &EmulationSetup) -> Result<Members, SailError> {
    let mut members = Vec::new();
    for name in RIG_SERVICES {
        let node = Node::new(bus, name)?;
        let svc = build_service(name, &node, setup)?;
        members.push((node, svc));
    }
    Ok(members)
}

/// The report service of a run (a participant like the others when services run as
/// processes).
pub fn report_service(
    node: &Node,
    setup: &EmulationSetup,
    loops: u32,
    out: Option<PathBuf>,
) -> Result<ReportService, BusError> {
    ReportService::new(
        node,
        loops,
        setup.boat.controller.course.theta_deg,
        setup.seed,
        out,
    )
}

/// Sails `loops` loops (at most `time_limit_s`) fully emulated in this process; stops after
/// the step in which the last loop ended.
pub fn sail(setup: &EmulationSetup, loops: u32, time_limit_s: f64) -> Result<RunRecord, SailError> {
    sail_with(setup, loops, time_limit_s, false)
}

/// As [`sail`]; with `hal` the boat's devices sit behind the hardware traits
/// ([`hal_emulation`]).
pub fn sail_with(
    setup: &EmulationSetup,
    loops: u32,
    time_limit_s: f64,
    hal: bool,
) -> Result<RunRecord, SailError> {
    let bus = Bus::in_process();
    let members = if hal {
        hal_emulation(&bus, setup)?
    } else {
        full_emulation(&bus, setup)?
    };
    run_members(&bus, members, setup, loops, time_limit_s)
}

/// As [`sail`] with the services `names` (rig-file names; `devices` is the Pi's device
/// service over the emulated twins, with its failsafe) in this process, in that order.
pub fn sail_named(
    setup: &EmulationSetup,
    names: &[&str],
    loops: u32,
    time_limit_s: f64,
) -> Result<RunRecord, SailError> {
    let bus = Bus::in_process();
    let mut members: Members = Vec::new();
    for name in names {
        let node = Node::new(&bus, name)?;
        let svc = build_service(name, &node, setup)?;
        members.push((node, svc));
    }
    run_members(&bus, members, setup, loops, time_limit_s)
}

fn run_members(
    bus: &Bus,
    mut members: Members,
    setup: &EmulationSetup,
    loops: u32,
    time_limit_s: f64,
) -> Result<RunRecord, SailError> {
    let node = Node::new(bus, "report")?;
    let report = report_service(&node, setup, loops, None)?;
    let done = report.done_handle();
    let record = report.record_handle();
    members.push((node, Box::new(report)));

    let dt_ns = (setup.physics.env.sim.dt_s * 1e9).round() as u64;
    let max_steps = (time_limit_s * 1e9 / dt_ns as f64).ceil() as u64;
    let fail = |node: &Node, step: u64| {
        let service = node.name().to_string();
        move |source| RunError::Service {
            service,
            step,
            source,
        }
    };
    let mut step = 0;
    while step < max_steps {
        let ctx = StepCtx {
            step,
            now_ns: step * dt_ns,
            dt_ns,
        };
        for (node, svc) in members.iter_mut() {
            svc.step(&ctx).map_err(fail(node, step))?;
        }
        step += 1;
        if done.load(Ordering::Relaxed) {
            break;
        }
    }
    for (node, svc) in members.iter_mut() {
        svc.finish().map_err(fail(node, step))?;
    }
    let r = record.lock().unwrap_or_else(|p| p.into_inner()).take();
    r.ok_or_else(|| SailError::Unknown("report".into()))
}
