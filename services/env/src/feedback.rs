//! What the boat's actuators report back, as the physics and the current-voltage module
//! read it.

use sailbench_bus::{BusError, Node, Subscriber};
use sailbench_bus_schema::*;

/// The subscribers to the rudders', the sail's and the motors' feedback.
#[derive(Debug)]
pub(crate) struct Feedback {
    rudder: Subscriber<RudderFeedback>,
    sail: Subscriber<SailFeedback>,
    motor: Subscriber<MotorFeedback>,
}

/// The newest feedback of each actuator stamped before a step, if any arrived.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Latest {
    pub(crate) rudder: Option<RudderFeedback>,
    pub(crate) sail: Option<SailFeedback>,
    pub(crate) motor: Option<MotorFeedback>,
}

impl Feedback {
    /// Subscribes `node` to `rudder/state`, `sail/state` and `motor/state`.
    pub(crate) fn new(node: &Node) -> Result<Self, BusError> {
        Ok(Self {
            rudder: node.subscriber(RUDDER_STATE)?,
            sail: node.subscriber(SAIL_STATE)?,
            motor: node.subscriber(MOTOR_STATE)?,
        })
    }

    /// The newest of each actuator's feedback stamped before `now_ns`.
    pub(crate) fn latest(&mut self, now_ns: u64) -> Result<Latest, BusError> {
        Ok(Latest {
            rudder: self.rudder.latest(now_ns)?,
            sail: self.sail.latest(now_ns)?,
            motor: self.motor.latest(now_ns)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_actuator_gives_its_newest_feedback_of_earlier_steps() {
        let bus = sailbench_bus::Bus::in_process();
        let physics = Node::new(&bus, "physics").unwrap();
        let mut feedback = Feedback::new(&physics).unwrap();
        let boat = Node::new(&bus, "actuators").unwrap();
        let mut rudder = boat.publisher(RUDDER_STATE).unwrap();
        let mut sail = boat.publisher(SAIL_STATE).unwrap();
        let rudder_at = |t| RudderFeedback {
            header: Header::at(t),
            left_deg: 1.0,
            right_deg: -1.0,
        };
        let sail_at = |t, angle_deg| SailFeedback {
            header: Header::at(t),
            angle_deg,
        };
        rudder.publish(10, rudder_at(10)).unwrap();
        for (t, deg) in [(10, 5.0), (20, 6.0), (40, 7.0)] {
            sail.publish(t, sail_at(t, deg)).unwrap();
        }
        let l = feedback.latest(30).unwrap();
        let rudder_deg = l.rudder.map(|r| (r.left_deg, r.right_deg));
        assert_eq!(rudder_deg, Some((1.0, -1.0)));
        assert_eq!(l.sail.map(|s| s.angle_deg), Some(6.0));
        assert!(l.motor.is_none());
        // What was taken is not given again; the later one comes at its step.
        let l = feedback.latest(35).unwrap();
        assert!(l.rudder.is_none() && l.sail.is_none());
        let l = feedback.latest(50).unwrap();
        assert_eq!(l.sail.map(|s| s.angle_deg), Some(7.0));
    }
}
