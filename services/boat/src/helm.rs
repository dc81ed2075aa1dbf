//! The bus adapter the rudder and motor services share: both steer by the newest compass
//! heading and course state and publish one command a step.

use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx};
use sailbench_bus_schema::{CompassHeading, Message, NavState, Topic, COMPASS, NAV};

use crate::held::Held;

/// A pure rule of `sailbench-control` as a helm service runs it.
pub trait HelmRule: std::fmt::Debug + Send {
    /// What the rule commands.
    type Command: Message;
    /// Where the command goes.
    const TOPIC: Topic<Self::Command>;

    /// This step's command from the newest compass heading and course state seen so far;
    /// none to publish nothing this step.
    fn command(
        &mut self,
        compass: Option<CompassHeading>,
        nav: Option<NavState>,
        ctx: &StepCtx,
    ) -> Option<Self::Command>;
}

/// A service on `sensors/compass` and `nav/state` that publishes its rule's command.
#[derive(Debug)]
pub struct HelmService<R: HelmRule> {
    compass: Held<CompassHeading>,
    nav: Held<NavState>,
    cmd: Publisher<R::Command>,
    rule: R,
}

impl<R: HelmRule> HelmService<R> {
    /// `rule` as a service on `node`.
    pub(crate) fn with_rule(node: &Node, rule: R) -> Result<Self, BusError> {
        Ok(Self {
            compass: Held::new(node, COMPASS)?,
            nav: Held::new(node, NAV)?,
            cmd: node.publisher(R::TOPIC)?,
            rule,
        })
    }
}

impl<R: HelmRule> Service for HelmService<R> {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        let (compass, nav) = (self.compass.update(now)?, self.nav.update(now)?);
        if let Some(cmd) = self.rule.command(compass, nav, ctx) {
            self.cmd.publish(now, cmd)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{MotorService, RudderService};
    use sailbench_bus::Bus;
    use sailbench_bus_schema::{Header, MOTOR_CMD, RUDDER_CMD};
    use sailbench_control::{MotorConfig, PidConfig};

    fn ctx(step: u64) -> StepCtx {
        StepCtx {
            step,
            now_ns: step * 50_000_000,
            dt_ns: 50_000_000,
        }
    }

    #[test]
    fn the_rudder_waits_for_heading_and_course_the_motor_only_for_its_step() {
        let bus = Bus::in_process();
        let pc = Node::new(&bus, "course").unwrap();
        let (mut compass, mut nav) = (pc.publisher(COMPASS).unwrap(), pc.publisher(NAV).unwrap());
        let watch = Node::new(&bus, "watch").unwrap();
        let mut rudder_cmd = watch.subscriber(RUDDER_CMD).unwrap();
        let mut motor_cmd = watch.subscriber(MOTOR_CMD).unwrap();
        let node = Node::new(&bus, "boat").unwrap();
        let mut rudder = RudderService::new(&node, PidConfig::default()).unwrap();
        let mut motor = MotorService::new(&node, MotorConfig::default()).unwrap();
        let step = |rudder: &mut RudderService, motor: &mut MotorService, k| {
            rudder.step(&ctx(k)).unwrap();
            motor.step(&ctx(k)).unwrap();
        };
        // A heading, no course state yet: no rudder command; the motors are off.
        let heading = CompassHeading {
            header: Header::at(1),
            heading_deg: 90.0,
        };
        compass.publish(1, heading).unwrap();
        step(&mut rudder, &mut motor, 1);
        assert!(rudder_cmd.try_recv().unwrap().is_none());
        let off = motor_cmd.try_recv().unwrap().expect("a motor command");
        assert_eq!((off.left_duty, off.right_duty), (0.0, 0.0));
        // The course state arrives a step later; the heading is still held.
        let state = NavState {
            header: Header::at(60_000_000),
            heading_setpoint_deg: 90.0,
            ..NavState::default()
        };
        nav.publish(60_000_000, state).unwrap();
        step(&mut rudder, &mut motor, 2);
        let cmd = rudder_cmd.try_recv().unwrap().expect("a rudder command");
        assert_eq!(cmd.header.time_ns, 100_000_000);
        assert_eq!(cmd.left_deg, cmd.right_deg);
        assert!(motor_cmd.try_recv().unwrap().is_some());
    }
}
