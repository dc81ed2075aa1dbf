use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;

/// Power meter: electronics baseline plus servo power by rudder movement; integrates energy.
pub(crate) struct Power {
    rudder: Subscriber<RudderFeedback>,
    sample: Publisher<PowerSample>,
    energy: Publisher<EnergyTotals>,
    last_angle: f32,
    total_j: f64,
}

impl Power {
    pub(crate) fn new(node: &Node) -> Result<Self, BusError> {
        Ok(Self {
            rudder: node.subscriber(RUDDER_STATE)?,
            sample: node.publisher(POWER)?,
            energy: node.publisher(ENERGY)?,
            last_angle: 0.0,
            total_j: 0.0,
        })
    }
}

impl Service for Power {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let mut moved = 0.0f32;
        for r in self.rudder.drain(ctx.now_ns)? {
            moved += (r.left_deg - self.last_angle).abs();
            self.last_angle = r.left_deg;
        }
        let dt = ctx.dt_s();
        let servo_w = 0.002 * f64::from(moved) / dt;
        let power_w = 4.0 + servo_w;
        let voltage = 8.2f32;
        self.total_j += power_w * dt;
        let now = ctx.now_ns;
        self.sample.publish(
            now,
            PowerSample {
                header: Header::at(now),
                bus_voltage_v: voltage,
                current_a: power_w as f32 / voltage,
                power_w: power_w as f32,
            },
        )?;
        if ctx.step.is_multiple_of(10) {
            self.energy.publish(
                now,
                EnergyTotals {
                    header: Header::at(now),
                    total_j: self.total_j,
                    loop_j: self.total_j,
                    tack_j: 0.0,
                    loop_index: 0,
                    tacks: 0,
                },
            )?;
        }
        Ok(())
    }
}
