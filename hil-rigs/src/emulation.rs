use std::sync::{Arc, Mutex};

use sailbench_boat::{BoatSetup, PowerService};
use sailbench_bus::lockstep::RunSpec;
use sailbench_bus::{Bus, BusError, Node, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use sailbench_env::{
    ActuatorService, CompassService, PhysicsService, PowerModuleService, StarService,
};
use sailbench_physics::{BoatState, Params};
use sailbench_sensors::{ElectricalParams, SensorsParams, StarParams};

use crate::report::{LoopRecord, RunRecord};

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
    Run(#[from] sailbench_bus::lockstep::RunError),
    /// A boat service could not be built.
    #[error(transparent)]
    Build(#[from] sailbench_boat::BuildError),
}

/// Every service of the bench on `bus`, in the order an in-process runner steps them.
pub fn full_emulation(
    bus: &Bus,
    setup: &EmulationSetup,
) -> Result<Vec<(Node, Box<dyn Service>)>, SailError> {
    let mut members: Vec<(Node, Box<dyn Service>)> = Vec::new();
    let c = &setup.boat.controller.course;
    let start = BoatState::at_rest(c.start_x_m, c.start_y_m, c.wind_from_deg + 90.0);
    let s = setup.seed;
    let node = Node::new(bus, "physics")?;
    let svc = PhysicsService::new(&node, setup.physics, s, start)?;
    members.push((node, Box::new(svc)));
    let node = Node::new(bus, "actuators")?;
    let svc = ActuatorService::new(&node, &setup.sensors)?;
    members.push((node, Box::new(svc)));
    let node = Node::new(bus, "compass")?;
    let svc = CompassService::new(&node, setup.sensors.compass, s.wrapping_add(1))?;
    members.push((node, Box::new(svc)));
    let node = Node::new(bus, "star")?;
    let svc = StarService::new(&node, setup.star.clone(), s.wrapping_add(2))?;
    members.push((node, Box::new(svc)));
    let node = Node::new(bus, "power-module")?;
    let svc = PowerModuleService::new(&node, &setup.electrical, s.wrapping_add(3))?;
    members.push((node, Box::new(svc)));
    for name in sailbench_boat::SERVICES {
        let node = Node::new(bus, name)?;
        let svc = sailbench_boat::build(name, &node, &setup.boat)?;
        members.push((node, svc));
    }
    Ok(members)
}

#[derive(Debug, Default)]
struct Tally {
    loop_done: Vec<(u64, u32)>,
    tack_starts: Vec<u64>,
    walls: u32,
    energy: Vec<(u64, EnergyTotals)>,
    done: bool,
}

/// Watches events and energy totals; tells the runner when the loops are done.
struct Watch {
    events: Subscriber<RunEvent>,
    energy: Subscriber<EnergyTotals>,
    tally: Arc<Mutex<Tally>>,
    loops: u32,
}

impl Service for Watch {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let mut t = self.tally.lock().unwrap_or_else(|p| p.into_inner());
        for e in self.events.drain(ctx.now_ns)? {
            match EventKind::from_code(e.kind) {
                Some(EventKind::LoopDone) => t.loop_done.push((e.header.time_ns, e.tack_index)),
                Some(EventKind::TackStart) => t.tack_starts.push(e.header.time_ns),
                Some(EventKind::LeftPool) => t.walls += 1,
                _ => {}
            }
        }
        for e in self.energy.drain(ctx.now_ns)? {
            t.energy.push((e.header.time_ns, *e));
        }
        if t.loop_done.len() as u32 >= self.loops {
            t.done = true;
        }
        Ok(())
    }
}

/// Sails `loops` loops (at most `time_limit_s`) fully emulated in this process.
pub fn sail(setup: &EmulationSetup, loops: u32, time_limit_s: f64) -> Result<RunRecord, SailError> {
    let bus = Bus::in_process();
    let mut members = full_emulation(&bus, setup)?;
    let tally = Arc::new(Mutex::new(Tally::default()));
    let node = Node::new(&bus, "watch")?;
    let watch = Watch {
        events: node.subscriber(EVENTS)?,
        energy: node.subscriber(ENERGY)?,
        tally: Arc::clone(&tally),
        loops,
    };
    // The power service's integrator holds the per-loop and per-tack split.
    let power_node = Node::new(&bus, "power-report")?;
    let mut power = PowerService::new(&power_node)?;
    members.push((node, Box::new(watch)));

    let dt_ns = (setup.physics.env.sim.dt_s * 1e9).round() as u64;
    let max_steps = (time_limit_s * 1e9 / dt_ns as f64).ceil() as u64;
    let spec = RunSpec::new(dt_ns, max_steps);
    let mut step = 0;
    // Step by step so the run stops when the loops are done.
    while step < spec.steps {
        let ctx = StepCtx {
            step,
            now_ns: step * dt_ns,
            dt_ns,
        };
        for (node, svc) in members.iter_mut() {
            svc.step(&ctx)
                .map_err(|source| sailbench_bus::lockstep::RunError::Service {
                    service: node.name().to_string(),
                    step,
                    source,
                })?;
        }
        power
            .step(&ctx)
            .map_err(|source| sailbench_bus::lockstep::RunError::Service {
                service: "power-report".into(),
                step,
                source,
            })?;
        step += 1;
        if tally.lock().unwrap_or_else(|p| p.into_inner()).done {
            break;
        }
    }
    let t = tally.lock().unwrap_or_else(|p| p.into_inner());
    let integ = power.integrator();
    let mut records = Vec::new();
    let mut last_t = 0u64;
    let mut last_tacks = 0u32;
    for (i, (time, tacks)) in t.loop_done.iter().enumerate() {
        let energy_j = integ.loops().get(i).map_or(0.0, |s| s.energy_j);
        records.push(LoopRecord {
            index: i as u32,
            time_s: (time - last_t) as f64 * 1e-9,
            energy_j,
            tacks: tacks - last_tacks,
        });
        last_t = *time;
        last_tacks = *tacks;
    }
    let tacks = integ.tacks();
    let tack_j = if tacks.is_empty() {
        0.0
    } else {
        tacks.iter().map(|s| s.energy_j).sum::<f64>() / tacks.len() as f64
    };
    Ok(RunRecord {
        theta_deg: setup.boat.controller.course.theta_deg,
        seed: setup.seed,
        total_energy_j: records.iter().map(|r| r.energy_j).sum(),
        finished: records.len() as u32 >= loops,
        loops: records,
        tacking_energy_per_tack_j: tack_j,
        tacks_completed: tacks.len() as u32,
        left_pool: t.walls,
        sim_s: step as f64 * dt_ns as f64 * 1e-9,
    })
}
