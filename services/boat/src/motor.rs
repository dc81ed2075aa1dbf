use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use sailbench_control::{MotorConfig, MotorInput, TackAssist};

use crate::codes;

/// Tack assist: one bow motor while a tack's heading error is above the bound; off otherwise,
/// and off without a fresh heading or course state.
pub struct MotorService {
    compass: Subscriber<CompassHeading>,
    nav: Subscriber<NavState>,
    cmd: Publisher<MotorCommand>,
    rule: TackAssist,
    heading: Option<(f64, u64)>,
    nav_state: Option<NavState>,
}

impl std::fmt::Debug for MotorService {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MotorService").finish_non_exhaustive()
    }
}

impl MotorService {
    /// A motor service on `node`.
    pub fn new(node: &Node, cfg: MotorConfig) -> Result<Self, BusError> {
        Ok(Self {
            compass: node.subscriber(COMPASS)?,
            nav: node.subscriber(NAV)?,
            cmd: node.publisher(MOTOR_CMD)?,
            rule: TackAssist::new(cfg),
            heading: None,
            nav_state: None,
        })
    }
}

impl Service for MotorService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        if let Some(c) = self.compass.latest(now)? {
            self.heading = Some((f64::from(c.heading_deg), c.header.time_ns));
        }
        if let Some(n) = self.nav.latest(now)? {
            self.nav_state = Some(n);
        }
        let out = match self.nav_state {
            Some(nav) => self.rule.step(&MotorInput {
                tack: codes::side_from_code(nav.tack_side).filter(|_| nav.tack_in_progress),
                setpoint_deg: f64::from(nav.heading_setpoint_deg),
                heading_deg: self.heading.map(|h| h.0),
                heading_age_s: self
                    .heading
                    .map_or(f64::INFINITY, |h| now.saturating_sub(h.1) as f64 * 1e-9),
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
