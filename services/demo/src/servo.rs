use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;

/// Rudder servo with a rate limit.
pub(crate) struct Servo {
    cmd: Subscriber<RudderCommand>,
    state: Publisher<RudderFeedback>,
    target: f32,
    angle: f32,
}

const RATE_DEG_S: f32 = 300.0;

impl Servo {
    pub(crate) fn new(node: &Node) -> Result<Self, BusError> {
        Ok(Self {
            cmd: node.subscriber(RUDDER_CMD)?,
            state: node.publisher(RUDDER_STATE)?,
            target: 0.0,
            angle: 0.0,
        })
    }
}

impl Service for Servo {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        if let Some(c) = self.cmd.latest(ctx.now_ns)? {
            self.target = c.left_deg;
        }
        let max = RATE_DEG_S * ctx.dt_s() as f32;
        self.angle += (self.target - self.angle).clamp(-max, max);
        self.state.publish(
            ctx.now_ns,
            RudderFeedback {
                header: Header::at(ctx.now_ns),
                left_deg: self.angle,
                right_deg: self.angle,
            },
        )?;
        Ok(())
    }
}
