use sailbench_bus::{BusError, Node, StepCtx};
use sailbench_bus_schema::*;
use sailbench_control::{MotorConfig, MotorInput, TackAssist};

use crate::codes;
use crate::helm::{HelmRule, HelmService};

/// Tack assist: one bow motor while a tack's heading error is above the bound; off otherwise,
/// and off without a fresh heading or course state.
pub type MotorService = HelmService<TackAssist>;

impl MotorService {
    /// A motor service on `node`.
    pub fn new(node: &Node, cfg: MotorConfig) -> Result<Self, BusError> {
        Self::with_rule(node, TackAssist::new(cfg))
    }
}

impl HelmRule for TackAssist {
    type Command = MotorCommand;
    const TOPIC: Topic<MotorCommand> = MOTOR_CMD;

    fn command(
        &mut self,
        compass: Option<CompassHeading>,
        nav: Option<NavState>,
        ctx: &StepCtx,
    ) -> Option<MotorCommand> {
        let now = ctx.now_ns;
        let out = match nav {
            Some(nav) => self.step(&MotorInput {
                tack: codes::side_from_code(nav.tack_side).filter(|_| nav.tack_in_progress),
                setpoint_deg: f64::from(nav.heading_setpoint_deg),
                heading_deg: compass.map(|c| f64::from(c.heading_deg)),
                heading_age_s: compass.map_or(f64::INFINITY, |c| {
                    now.saturating_sub(c.header.time_ns) as f64 * 1e-9
                }),
                fault: false,
            }),
            None => Default::default(),
        };
        Some(MotorCommand {
            header: Header::at(now),
            left_duty: out.left_duty as f32,
            right_duty: out.right_duty as f32,
        })
    }
}
