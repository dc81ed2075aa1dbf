use sailbench_bus::{BusError, Node, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use sailbench_hal::emulated::SharedDevices;
use sailbench_sensors::{Battery, ElectricalLoad, ElectricalParams, LoadModel};

/// Keeps the emulated devices in step with the environment: the compass reads the true
/// heading, the servos move at their slew rate with the clock's time, and the power
/// monitor sees the battery under the load of the servos and motors.
///
/// It shares the devices' state with a [`crate::DeviceService`] in the same process, so the
/// two must run in one process, in a fixed order (the runner's).
pub struct EmulatedFeed {
    pose: Subscriber<TruePose>,
    shared: SharedDevices,
    load: LoadModel,
    battery: Battery,
    shunt_ohm: f64,
    last: Option<[f64; 3]>,
}

impl std::fmt::Debug for EmulatedFeed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EmulatedFeed").finish_non_exhaustive()
    }
}

impl EmulatedFeed {
    /// A feed for `shared` on `node`.
    pub fn new(
        node: &Node,
        shared: SharedDevices,
        electrical: &ElectricalParams,
    ) -> Result<Self, BusError> {
        Ok(Self {
            pose: node.subscriber(POSE)?,
            shared,
            load: LoadModel::new(electrical.load),
            battery: Battery::new(electrical.battery),
            shunt_ohm: electrical.ina219.shunt_ohm,
            last: None,
        })
    }
}

impl Service for EmulatedFeed {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let dt = ctx.dt_s();
        let pose = self.pose.latest(ctx.now_ns)?;
        let mut dev = self.shared.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(p) = pose {
            dev.compass_raw_deg = p.heading_deg;
        }
        dev.advance(dt);
        let angles = [
            dev.rudders.actual.left_deg,
            dev.rudders.actual.right_deg,
            dev.sail.actual,
        ];
        let rate = |i: usize| {
            self.last
                .map_or(0.0, |l: [f64; 3]| (angles[i] - l[i]).abs() / dt)
        };
        let load = ElectricalLoad {
            rudder_left_rate_deg_s: rate(0),
            rudder_right_rate_deg_s: rate(1),
            sail_rate_deg_s: rate(2),
            motor_left_duty: dev.motors.duty.left,
            motor_right_duty: dev.motors.duty.right,
        };
        self.last = Some(angles);
        let watts = self.load.power(&load).total_w;
        let op = self.battery.operating(watts, self.shunt_ohm);
        self.battery.draw(op.current_a, dt);
        dev.power.bus_voltage_v = op.bus_v;
        dev.power.current_a = op.current_a;
        Ok(())
    }
}
