use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use sailbench_control::SailChooser;
use sailbench_geometry::angle::wrap180;

/// Sets the sail from the forward-force map for the heading relative to the wind.
#[derive(Debug)]
pub struct SailService {
    compass: Subscriber<CompassHeading>,
    cmd: Publisher<SailCommand>,
    chooser: SailChooser,
    wind_from_deg: f64,
    last: Option<f32>,
}

impl SailService {
    /// A sail service on `node`; `wind_from_deg` is the fans' direction in the pool frame.
    pub fn new(node: &Node, chooser: SailChooser, wind_from_deg: f64) -> Result<Self, BusError> {
        Ok(Self {
            compass: node.subscriber(COMPASS)?,
            cmd: node.publisher(SAIL_CMD)?,
            chooser,
            wind_from_deg,
            last: None,
        })
    }
}

impl Service for SailService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        let Some(c) = self.compass.latest(now)? else {
            return Ok(());
        };
        let theta_s = wrap180(f64::from(c.heading_deg) - self.wind_from_deg);
        // Head to wind the map has no reachable cell: hold the last setting.
        let angle = match self.chooser.choose_for_heading(theta_s) {
            Ok(choice) => choice.sail_angle_deg as f32,
            Err(_) => match self.last {
                Some(a) => a,
                None => return Ok(()),
            },
        };
        self.last = Some(angle);
        self.cmd.publish(
            now,
            SailCommand {
                header: Header::at(now),
                angle_deg: angle,
            },
        )?;
        Ok(())
    }
}
