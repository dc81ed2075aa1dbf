use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use sailbench_control::{PidConfig, PidInput, RudderPid};

use crate::codes;

/// Rudder PID (eq. 1-2) on the compass toward the course controller's setpoint.
pub struct RudderService {
    compass: Subscriber<CompassHeading>,
    nav: Subscriber<NavState>,
    cmd: Publisher<RudderCommand>,
    pid: RudderPid,
    heading: Option<f64>,
    nav_state: Option<NavState>,
}

impl std::fmt::Debug for RudderService {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RudderService").finish_non_exhaustive()
    }
}

impl RudderService {
    /// A rudder service on `node`.
    pub fn new(node: &Node, cfg: PidConfig) -> Result<Self, BusError> {
        Ok(Self {
            compass: node.subscriber(COMPASS)?,
            nav: node.subscriber(NAV)?,
            cmd: node.publisher(RUDDER_CMD)?,
            pid: RudderPid::new(cfg),
            heading: None,
            nav_state: None,
        })
    }
}

impl Service for RudderService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        if let Some(c) = self.compass.latest(now)? {
            self.heading = Some(f64::from(c.heading_deg));
        }
        if let Some(n) = self.nav.latest(now)? {
            self.nav_state = Some(n);
        }
        let (Some(heading), Some(nav)) = (self.heading, self.nav_state) else {
            return Ok(());
        };
        let out = self.pid.step(
            &PidInput {
                setpoint_deg: f64::from(nav.heading_setpoint_deg),
                heading_deg: heading,
                base: codes::base_from_code(nav.rudder_base),
            },
            ctx.dt_s(),
        );
        let angle = out.rudder_deg as f32;
        self.cmd.publish(
            now,
            RudderCommand {
                header: Header::at(now),
                left_deg: angle,
                right_deg: angle,
            },
        )?;
        Ok(())
    }
}
