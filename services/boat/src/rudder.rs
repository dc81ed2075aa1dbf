use sailbench_bus::{BusError, Node, StepCtx};
use sailbench_bus_schema::*;
use sailbench_control::{PidConfig, PidInput, RudderPid};

use crate::codes;
use crate::helm::{HelmRule, HelmService};

/// Rudder PID (eq. 1-2) on the compass toward the course controller's setpoint.
pub type RudderService = HelmService<RudderPid>;

impl RudderService {
    /// A rudder service on `node`.
    pub fn new(node: &Node, cfg: PidConfig) -> Result<Self, BusError> {
        Self::with_rule(node, RudderPid::new(cfg))
    }
}

impl HelmRule for RudderPid {
    type Command = RudderCommand;
    const TOPIC: Topic<RudderCommand> = RUDDER_CMD;

    /// Nothing until both a heading and a course state have arrived.
    fn command(
        &mut self,
        compass: Option<CompassHeading>,
        nav: Option<NavState>,
        ctx: &StepCtx,
    ) -> Option<RudderCommand> {
        let (compass, nav) = (compass?, nav?);
        let out = self.step(
            &PidInput {
                setpoint_deg: f64::from(nav.heading_setpoint_deg),
                heading_deg: f64::from(compass.heading_deg),
                base: codes::base_from_code(nav.rudder_base),
            },
            ctx.dt_s(),
        );
        let angle = out.rudder_deg as f32;
        Some(RudderCommand {
            header: Header::at(ctx.now_ns),
            left_deg: angle,
            right_deg: angle,
        })
    }
}
