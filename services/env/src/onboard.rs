use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use sailbench_sensors::{
    Compass, CompassParams, ElectricalLoad, ElectricalParams, Fix, PowerModule, PowerReading,
    StarEmulator, StarParams,
};

use crate::feedback::Feedback;

/// The ports of an emulated sensor of the boat's true pose: the pose it reads, and where
/// its readings go.
#[derive(Debug)]
pub(crate) struct PoseSensorPorts<M: Message> {
    pub(crate) pose: Subscriber<TruePose>,
    pub(crate) out: Publisher<M>,
}

impl<M: Message> PoseSensorPorts<M> {
    /// The true pose in, readings out on `out`, on `node`.
    pub(crate) fn new(node: &Node, out: Topic<M>) -> Result<Self, BusError> {
        Ok(Self {
            pose: node.subscriber(POSE)?,
            out: node.publisher(out)?,
        })
    }
}

/// The boat's compass, emulated from the true heading.
#[derive(Debug)]
pub struct CompassService {
    ports: PoseSensorPorts<CompassHeading>,
    compass: Compass,
}

impl CompassService {
    /// A compass on `node`.
    pub fn new(node: &Node, params: CompassParams, seed: u64) -> Result<Self, BusError> {
        Ok(Self {
            ports: PoseSensorPorts::new(node, COMPASS)?,
            compass: Compass::new(params, seed),
        })
    }
}

impl Service for CompassService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        if let Some(p) = self.ports.pose.latest(now)? {
            let heading = self.compass.step(now, p.heading_deg);
            self.ports.out.publish(
                now,
                CompassHeading {
                    header: Header::at(now),
                    heading_deg: heading as f32,
                },
            )?;
        }
        Ok(())
    }
}

/// A window in which cameras deliver nothing (a fault: lights, a cable, the STAr PC).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Blackout {
    /// Start, sim ns.
    pub from_ns: u64,
    /// End (excluded), sim ns.
    pub until_ns: u64,
    /// Cameras that go dark (0-5); empty = all of them.
    pub cameras: Vec<u8>,
}

impl Blackout {
    fn hides(&self, now: u64, camera: u8) -> bool {
        (self.from_ns..self.until_ns).contains(&now)
            && (self.cameras.is_empty() || self.cameras.contains(&camera))
    }
}

/// The STAr ceiling cameras, emulated: fixes of the true position, with their noise,
/// seams, latency and drop-outs; nothing while the boat is outside every view.
#[derive(Debug)]
pub struct StarService {
    ports: PoseSensorPorts<CameraFix>,
    star: StarEmulator,
    blackouts: Vec<Blackout>,
    /// This step's fixes (kept from step to step: no allocation a step).
    fixes: Vec<Fix>,
}

impl StarService {
    /// The cameras on `node`.
    pub fn new(node: &Node, params: StarParams, seed: u64) -> Result<Self, BusError> {
        Ok(Self {
            ports: PoseSensorPorts::new(node, CAMERA_FIX)?,
            star: StarEmulator::new(params, seed),
            blackouts: Vec::new(),
            fixes: Vec::new(),
        })
    }

    /// The same cameras going dark in these windows.
    pub fn with_blackouts(mut self, blackouts: Vec<Blackout>) -> Self {
        self.blackouts = blackouts;
        self
    }
}

impl Service for StarService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        let Some(p) = self.ports.pose.latest(now)? else {
            return Ok(());
        };
        self.star.step_into(now, p.x_m, p.y_m, &mut self.fixes);
        for f in &self.fixes {
            if self.blackouts.iter().any(|b| b.hides(now, f.camera)) {
                continue;
            }
            let fix = camera_fix(now, f.x_m, f.y_m, f.quality, f.frame_id, f.camera);
            self.ports.out.publish(now, fix)?;
        }
        Ok(())
    }
}

/// A camera's fix of the boat at `x_m`, `y_m` seen at `now` (sim ns), as `star/fix` carries
/// it: what the emulated cameras and the link to the real STAr PC publish.
pub(crate) fn camera_fix(
    now: u64,
    x_m: f64,
    y_m: f64,
    quality: f64,
    frame_id: u32,
    camera: u8,
) -> CameraFix {
    CameraFix {
        header: Header::at(now),
        x_m: x_m as f32,
        y_m: y_m as f32,
        quality: quality as f32,
        frame_id,
        camera,
        valid: true,
    }
}

/// The current-voltage module, emulated: the electrical load of the servos (by their speed)
/// and motors (by duty) plus the electronics, through the battery and the INA219.
#[derive(Debug)]
pub struct PowerModuleService {
    feedback: Feedback,
    out: Publisher<PowerSample>,
    module: PowerModule,
    last: Option<(u64, [f64; 3])>,
    load: ElectricalLoad,
    /// This step's samples (kept from step to step: no allocation a step).
    readings: Vec<PowerReading>,
}

impl PowerModuleService {
    /// The module on `node`.
    pub fn new(node: &Node, params: &ElectricalParams, seed: u64) -> Result<Self, BusError> {
        Ok(Self {
            feedback: Feedback::new(node)?,
            out: node.publisher(POWER)?,
            module: PowerModule::new(params, seed),
            last: None,
            load: ElectricalLoad::default(),
            readings: Vec::new(),
        })
    }

    /// The module, for reports (true energy drawn).
    pub fn module(&self) -> &PowerModule {
        &self.module
    }
}

impl Service for PowerModuleService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        // The load of the step that just ended, then the new load from this step's inputs.
        self.module.step_into(now, &self.load, &mut self.readings);
        for r in &self.readings {
            self.out.publish(
                r.time_ns,
                PowerSample {
                    header: Header::at(r.time_ns),
                    bus_voltage_v: r.bus_voltage_v as f32,
                    current_a: r.current_a as f32,
                    power_w: r.power_w as f32,
                },
            )?;
        }
        let feedback = self.feedback.latest(now)?;
        if let Some(m) = feedback.motor {
            self.load.motor_left_duty = f64::from(m.left_duty);
            self.load.motor_right_duty = f64::from(m.right_duty);
        }
        if let (Some(r), Some(s)) = (feedback.rudder, feedback.sail) {
            let angles = [
                f64::from(r.left_deg),
                f64::from(r.right_deg),
                f64::from(s.angle_deg),
            ];
            if let Some((t, prev)) = self.last {
                let dt = now.saturating_sub(t) as f64 * 1e-9;
                if dt > 0.0 {
                    self.load.rudder_left_rate_deg_s = (angles[0] - prev[0]).abs() / dt;
                    self.load.rudder_right_rate_deg_s = (angles[1] - prev[1]).abs() / dt;
                    self.load.sail_rate_deg_s = (angles[2] - prev[2]).abs() / dt;
                }
            }
            self.last = Some((now, angles));
        }
        Ok(())
    }
}
