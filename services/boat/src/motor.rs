use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx};
use sailbench_bus_schema::*;
use sailbench_control::{MotorConfig, MotorInput, TackAssist};

use crate::codes;
use crate::held::Held;

/// Tack assist: one bow motor while a tack's heading error is above the bound; off otherwise,
/// and off without a fresh heading or course state.
#[derive(Debug)]
pub struct MotorService {
    compass: Held<CompassHeading>,
    nav: Held<NavState>,
    cmd: Publisher<MotorCommand>,
    rule: TackAssist,
}

impl MotorService {
    /// A motor service on `node`.
    pub fn new(node: &Node, cfg: MotorConfig) -> Result<Self, BusError> {
        Ok(Self {
            compass: Held::new(node, COMPASS)?,
            nav: Held::new(node, NAV)?,
            cmd: node.publisher(MOTOR_CMD)?,
            rule: TackAssist::new(cfg),
        })
    }
}

impl Service for MotorService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        let heading = self.compass.update(now)?;
        let out = match self.nav.update(now)? {
            Some(nav) => self.rule.step(&MotorInput {
                tack: codes::side_from_code(nav.tack_side).filter(|_| nav.tack_in_progress),
                setpoint_deg: f64::from(nav.heading_setpoint_deg),
                heading_deg: heading.map(|c| f64::from(c.heading_deg)),
                heading_age_s: heading.map_or(f64::INFINITY, |c| {
                    now.saturating_sub(c.header.time_ns) as f64 * 1e-9
                }),
                fault: false,
            }),
            None => Default::default(),
        };
        self.cmd.publish(
            now,
            MotorCommand {
                header: Header::at(now),
                left_duty: out.left_duty as f32,
                right_duty: out.right_duty as f32,
            },
        )?;
        Ok(())
    }
}
