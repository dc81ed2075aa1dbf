use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use sailbench_sensors::{SensorsParams, Servo};

/// The boat's actuators, emulated: rate-limited servos for the two rudders and the sail
/// (`sailbench-sensors`' servo model), ESCs that apply the commanded duty. Publishes what the
/// hardware reports back.
#[derive(Debug)]
pub struct ActuatorService {
    rudder_cmd: Subscriber<RudderCommand>,
    sail_cmd: Subscriber<SailCommand>,
    motor_cmd: Subscriber<MotorCommand>,
    rudder_state: Publisher<RudderFeedback>,
    sail_state: Publisher<SailFeedback>,
    motor_state: Publisher<MotorFeedback>,
    servos: [Servo; 3],
    target: [f64; 3],
    duty: [f32; 2],
}

impl ActuatorService {
    /// Actuators on `node` with the servo parameters of `params`.
    pub fn new(node: &Node, params: &SensorsParams) -> Result<Self, BusError> {
        Ok(Self {
            rudder_cmd: node.subscriber(RUDDER_CMD)?,
            sail_cmd: node.subscriber(SAIL_CMD)?,
            motor_cmd: node.subscriber(MOTOR_CMD)?,
            rudder_state: node.publisher(RUDDER_STATE)?,
            sail_state: node.publisher(SAIL_STATE)?,
            motor_state: node.publisher(MOTOR_STATE)?,
            servos: [
                Servo::new(params.rudder_left),
                Servo::new(params.rudder_right),
                Servo::new(params.sail),
            ],
            target: [0.0; 3],
            duty: [0.0; 2],
        })
    }
}

impl Service for ActuatorService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        if let Some(c) = self.rudder_cmd.latest(now)? {
            self.target[0] = f64::from(c.left_deg);
            self.target[1] = f64::from(c.right_deg);
        }
        if let Some(c) = self.sail_cmd.latest(now)? {
            self.target[2] = f64::from(c.angle_deg);
        }
        if let Some(c) = self.motor_cmd.latest(now)? {
            let ok = |d: f32| {
                if d.is_finite() {
                    d.clamp(0.0, 1.0)
                } else {
                    0.0
                }
            };
            self.duty = [ok(c.left_duty), ok(c.right_duty)];
        }
        let dt = ctx.dt_s();
        let mut angle = [0.0f64; 3];
        for (i, servo) in self.servos.iter_mut().enumerate() {
            angle[i] = servo.step(dt, self.target[i]).angle_deg;
        }
        let rudder = RudderFeedback::at(now, angle[0] as f32, angle[1] as f32);
        self.rudder_state.publish(now, rudder)?;
        let sail = SailFeedback::at(now, angle[2] as f32);
        self.sail_state.publish(now, sail)?;
        let motor = MotorFeedback::at(now, self.duty[0], self.duty[1], true);
        self.motor_state.publish(now, motor)?;
        Ok(())
    }
}
