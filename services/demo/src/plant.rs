use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;

/// Toy first-order yaw plant at constant speed; publishes compass, camera fix and pose.
pub(crate) struct Plant {
    rudder: Subscriber<RudderFeedback>,
    compass: Publisher<CompassHeading>,
    fix: Publisher<CameraFix>,
    pose: Publisher<TruePose>,
    rng: u64,
    x: f64,
    y: f64,
    heading: f64,
    rate: f64,
    rudder_deg: f64,
    frame: u32,
}

const SPEED: f64 = 0.7;
const YAW_GAIN: f64 = 2.0; // deg/s of yaw rate per deg of rudder at 1 m/s
const YAW_LAG_S: f64 = 0.4;

impl Plant {
    pub(crate) fn new(node: &Node, seed: u64) -> Result<Self, BusError> {
        Ok(Self {
            rudder: node.subscriber(RUDDER_STATE)?,
            compass: node.publisher(COMPASS)?,
            fix: node.publisher(CAMERA_FIX)?,
            pose: node.publisher(POSE)?,
            rng: seed ^ 0x9e37_79b9_7f4a_7c15,
            x: 2.0,
            y: 2.0,
            heading: 90.0,
            rate: 0.0,
            rudder_deg: 0.0,
            frame: 0,
        })
    }

    /// xorshift64*, uniform in [-1, 1): a few lines that keep the demo free of extra crates.
    fn noise(&mut self) -> f64 {
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        let v = self.rng.wrapping_mul(0x2545_f491_4f6c_dd1d);
        (v >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

impl Service for Plant {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        if let Some(r) = self.rudder.latest(ctx.now_ns)? {
            self.rudder_deg = f64::from(r.left_deg + r.right_deg) / 2.0;
        }
        let dt = ctx.dt_s();
        // Positive rudder turns the bow to port (counter-clockwise): negative yaw rate.
        let target = -YAW_GAIN * self.rudder_deg * SPEED;
        self.rate += (target - self.rate) * dt / YAW_LAG_S;
        self.heading += self.rate * dt;
        if self.heading > 180.0 {
            self.heading -= 360.0;
        } else if self.heading <= -180.0 {
            self.heading += 360.0;
        }
        let (s, c) = self.heading.to_radians().sin_cos();
        self.x = (self.x + SPEED * s * dt).clamp(0.0, 8.0);
        self.y = (self.y + SPEED * c * dt).clamp(0.0, 12.0);

        let now = ctx.now_ns;
        let noise = self.noise();
        self.compass.publish(
            now,
            CompassHeading {
                header: Header::at(now),
                heading_deg: (self.heading + 0.5 * noise) as f32,
            },
        )?;
        if ctx.step.is_multiple_of(3) {
            self.frame += 1;
            self.fix.publish(
                now,
                CameraFix {
                    header: Header::at(now),
                    x_m: self.x as f32,
                    y_m: self.y as f32,
                    quality: 1.0,
                    frame_id: self.frame,
                    camera: ((self.x / 4.0) as u8).min(1) * 3 + ((self.y / 4.0) as u8).min(2),
                    valid: true,
                },
            )?;
        }
        self.pose.publish(
            now,
            TruePose {
                header: Header::at(now),
                x_m: self.x,
                y_m: self.y,
                heading_deg: self.heading,
                surge_m_s: SPEED,
                sway_m_s: 0.0,
                yaw_rate_deg_s: self.rate,
            },
        )?;
        Ok(())
    }
}
