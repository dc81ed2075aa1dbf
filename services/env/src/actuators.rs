use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;

/// Servo speeds and ranges of the emulated actuators.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorLimits {
    /// Rudder servo speed, deg/s.
    pub rudder_rate_deg_s: f64,
    /// Rudder range, +- deg.
    pub rudder_max_deg: f64,
    /// Sail servo speed, deg/s.
    pub sail_rate_deg_s: f64,
    /// Sail range, +- deg.
    pub sail_max_deg: f64,
}

impl Default for ActuatorLimits {
    /// Hobby servos: 0.1 s per 60 deg on the rudders, a slower sail winch.
    fn default() -> Self {
        Self {
            rudder_rate_deg_s: 600.0,
            rudder_max_deg: 40.0,
            sail_rate_deg_s: 180.0,
            sail_max_deg: 90.0,
        }
    }
}

/// The boat's actuators, emulated: rate-limited servos for the rudders and the sail, ESCs
/// that apply the commanded duty. Publishes what the hardware would report back.
///
/// The sail force fields of `sail/state` are left at zero here; the sail force sensor is
/// emulated with the other onboard sensors.
pub struct ActuatorService {
    rudder_cmd: Subscriber<RudderCommand>,
    sail_cmd: Subscriber<SailCommand>,
    motor_cmd: Subscriber<MotorCommand>,
    rudder_state: Publisher<RudderFeedback>,
    sail_state: Publisher<SailFeedback>,
    motor_state: Publisher<MotorFeedback>,
    limits: ActuatorLimits,
    target: [f64; 3],
    angle: [f64; 3],
    duty: [f32; 2],
}

impl std::fmt::Debug for ActuatorService {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ActuatorService").finish_non_exhaustive()
    }
}

fn slew(from: f64, to: f64, max_step: f64) -> f64 {
    from + (to - from).clamp(-max_step, max_step)
}

impl ActuatorService {
    /// Actuators on `node`.
    pub fn new(node: &Node, limits: ActuatorLimits) -> Result<Self, BusError> {
        Ok(Self {
            rudder_cmd: node.subscriber(RUDDER_CMD)?,
            sail_cmd: node.subscriber(SAIL_CMD)?,
            motor_cmd: node.subscriber(MOTOR_CMD)?,
            rudder_state: node.publisher(RUDDER_STATE)?,
            sail_state: node.publisher(SAIL_STATE)?,
            motor_state: node.publisher(MOTOR_STATE)?,
            limits,
            target: [0.0; 3],
            angle: [0.0; 3],
            duty: [0.0; 2],
        })
    }
}

impl Service for ActuatorService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        let l = self.limits;
        if let Some(c) = self.rudder_cmd.latest(now)? {
            self.target[0] = f64::from(c.left_deg).clamp(-l.rudder_max_deg, l.rudder_max_deg);
            self.target[1] = f64::from(c.right_deg).clamp(-l.rudder_max_deg, l.rudder_max_deg);
        }
        if let Some(c) = self.sail_cmd.latest(now)? {
            self.target[2] = f64::from(c.angle_deg).clamp(-l.sail_max_deg, l.sail_max_deg);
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
        for i in 0..2 {
            self.angle[i] = slew(self.angle[i], self.target[i], l.rudder_rate_deg_s * dt);
        }
        self.angle[2] = slew(self.angle[2], self.target[2], l.sail_rate_deg_s * dt);
        self.rudder_state.publish(
            now,
            RudderFeedback {
                header: Header::at(now),
                left_deg: self.angle[0] as f32,
                right_deg: self.angle[1] as f32,
            },
        )?;
        self.sail_state.publish(
            now,
            SailFeedback {
                header: Header::at(now),
                angle_deg: self.angle[2] as f32,
                force_x_n: 0.0,
                force_y_n: 0.0,
            },
        )?;
        self.motor_state.publish(
            now,
            MotorFeedback {
                header: Header::at(now),
                left_duty: self.duty[0],
                right_duty: self.duty[1],
                armed: true,
            },
        )?;
        Ok(())
    }
}
