use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx};
use sailbench_bus_schema::*;
use sailbench_control::{PidConfig, PidInput, RudderPid};

use crate::codes;
use crate::held::Held;

/// Rudder PID (eq. 1-2) on the compass toward the course controller's setpoint.
#[derive(Debug)]
pub struct RudderService {
    compass: Held<CompassHeading>,
    nav: Held<NavState>,
    cmd: Publisher<RudderCommand>,
    pid: RudderPid,
}

impl RudderService {
    /// A rudder service on `node`.
    pub fn new(node: &Node, cfg: PidConfig) -> Result<Self, BusError> {
        Ok(Self {
            compass: Held::new(node, COMPASS)?,
            nav: Held::new(node, NAV)?,
            cmd: node.publisher(RUDDER_CMD)?,
            pid: RudderPid::new(cfg),
        })
    }
}

impl Service for RudderService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        let (Some(compass), Some(nav)) = (self.compass.update(now)?, self.nav.update(now)?) else {
            return Ok(());
        };
        let out = self.pid.step(
            &PidInput {
                setpoint_deg: f64::from(nav.heading_setpoint_deg),
                heading_deg: f64::from(compass.heading_deg),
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
