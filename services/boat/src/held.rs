//! A subscriber whose newest message a service holds on to from step to step.

use sailbench_bus::{BusError, Node, Subscriber};
use sailbench_bus_schema::{Message, Topic};

/// The newest message of one topic seen so far: what the rudder, motor and course services
/// steer by between the steps on which a new compass heading or course state arrives.
#[derive(Debug)]
pub(crate) struct Held<M: Message> {
    sub: Subscriber<M>,
    last: Option<M>,
}

impl<M: Message> Held<M> {
    /// Subscribes `node` to `topic`; nothing is held until a message arrives.
    pub(crate) fn new(node: &Node, topic: Topic<M>) -> Result<Self, BusError> {
        Ok(Self {
            sub: node.subscriber(topic)?,
            last: None,
        })
    }

    /// Takes what was stamped before `now` and returns the newest message seen so far
    /// (this step's or an earlier one's).
    pub(crate) fn update(&mut self, now_ns: u64) -> Result<Option<M>, BusError> {
        if let Some(m) = self.sub.latest(now_ns)? {
            self.last = Some(m);
        }
        Ok(self.last)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_bus::Bus;
    use sailbench_bus_schema::{CompassHeading, Header, COMPASS};

    #[test]
    fn the_newest_message_is_held_until_a_newer_one_arrives() {
        let bus = Bus::in_process();
        let sender = Node::new(&bus, "compass").unwrap();
        let node = Node::new(&bus, "rudder").unwrap();
        let mut out = sender.publisher(COMPASS).unwrap();
        let mut held = Held::new(&node, COMPASS).unwrap();
        let heading = |held: Option<CompassHeading>| held.map(|c| c.heading_deg);
        assert_eq!(heading(held.update(10).unwrap()), None);
        for (t, deg) in [(10, 1.0), (20, 2.0)] {
            let msg = CompassHeading {
                header: Header::at(t),
                heading_deg: deg,
            };
            out.publish(t, msg).unwrap();
        }
        // Only what was stamped before the step counts; the newest of it is held.
        assert_eq!(heading(held.update(15).unwrap()), Some(1.0));
        assert_eq!(heading(held.update(30).unwrap()), Some(2.0));
        assert_eq!(heading(held.update(40).unwrap()), Some(2.0));
    }
}
