use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;

/// Reports a tack end when the heading error of a tack drops under 30 degrees.
pub(crate) struct Monitor {
    nav: Subscriber<NavState>,
    events: Publisher<RunEvent>,
    in_tack: bool,
}

impl Monitor {
    pub(crate) fn new(node: &Node) -> Result<Self, BusError> {
        Ok(Self {
            nav: node.subscriber(NAV)?,
            events: node.publisher(EVENTS)?,
            in_tack: false,
        })
    }
}

impl Service for Monitor {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let mut ended = None;
        for n in self.nav.drain(ctx.now_ns)? {
            if n.tack_in_progress {
                self.in_tack = true;
            } else if self.in_tack {
                self.in_tack = false;
                ended = Some(*n);
            }
        }
        if let Some(n) = ended {
            self.events.publish(
                ctx.now_ns,
                RunEvent {
                    header: Header::at(ctx.now_ns),
                    kind: EventKind::TackEnd.code(),
                    loop_index: n.loop_index,
                    tack_index: n.tack_count,
                    value: n.heading_error_deg,
                },
            )?;
        }
        Ok(())
    }
}
