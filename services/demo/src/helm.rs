use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;

/// Tacks between +40 and -40 degrees every 10 s with a PD law on the compass.
pub(crate) struct Helm {
    compass: Subscriber<CompassHeading>,
    rudder: Publisher<RudderCommand>,
    nav: Publisher<NavState>,
    events: Publisher<RunEvent>,
    heading: Option<f64>,
    last_error: f64,
    setpoint: f64,
    tacks: u32,
}

const TACK_EVERY_NS: u64 = 10_000_000_000;

impl Helm {
    pub(crate) fn new(node: &Node) -> Result<Self, BusError> {
        Ok(Self {
            compass: node.subscriber(COMPASS)?,
            rudder: node.publisher(RUDDER_CMD)?,
            nav: node.publisher(NAV)?,
            events: node.publisher(EVENTS)?,
            heading: None,
            last_error: 0.0,
            setpoint: 40.0,
            tacks: 0,
        })
    }
}

impl Service for Helm {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        if let Some(c) = self.compass.latest(ctx.now_ns)? {
            self.heading = Some(f64::from(c.heading_deg));
        }
        let now = ctx.now_ns;
        let want = if (now / TACK_EVERY_NS).is_multiple_of(2) {
            40.0
        } else {
            -40.0
        };
        if want != self.setpoint {
            self.setpoint = want;
            self.tacks += 1;
            self.events.publish(
                now,
                RunEvent {
                    header: Header::at(now),
                    kind: EventKind::TackStart.code(),
                    loop_index: 0,
                    tack_index: self.tacks,
                    value: want as f32,
                },
            )?;
        }
        let Some(heading) = self.heading else {
            return Ok(());
        };
        let error = sailbench_geometry::angle::wrap180(self.setpoint - heading);
        let d = (error - self.last_error) / ctx.dt_s();
        self.last_error = error;
        let u = 0.8 * error + 0.05 * d;
        let angle = (-u).clamp(-40.0, 40.0) as f32;
        self.rudder.publish(
            now,
            RudderCommand {
                header: Header::at(now),
                left_deg: angle,
                right_deg: angle,
            },
        )?;
        self.nav.publish(
            now,
            NavState {
                header: Header::at(now),
                heading_setpoint_deg: self.setpoint as f32,
                heading_error_deg: error as f32,
                leg: if self.setpoint > 0.0 {
                    Leg::CloseHauledRight
                } else {
                    Leg::CloseHauledLeft
                }
                .code(),
                rudder_base: RudderBase::Middle.code(),
                tack_side: 0,
                tack_in_progress: error.abs() > 30.0,
                loop_index: 0,
                tack_count: self.tacks,
            },
        )?;
        Ok(())
    }
}
