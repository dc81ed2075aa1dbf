use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use sailbench_control::{CourseConfig, CourseController, CourseEvent, CourseInput, Fix};
use sailbench_geometry::angle::wrap180;

use crate::codes;
use crate::held::Held;

/// The PC program of the paper: the course state machine on the camera fix and the compass.
#[derive(Debug)]
pub struct CourseService {
    fix: Subscriber<CameraFix>,
    compass: Held<CompassHeading>,
    nav: Publisher<NavState>,
    events: Publisher<RunEvent>,
    course: CourseController,
    last_fix: Option<Fix>,
}

impl CourseService {
    /// A course service on `node`.
    pub fn new(node: &Node, cfg: CourseConfig) -> Result<Self, BusError> {
        Ok(Self {
            fix: node.subscriber(CAMERA_FIX)?,
            compass: Held::new(node, COMPASS)?,
            nav: node.publisher(NAV)?,
            events: node.publisher(EVENTS)?,
            course: CourseController::new(cfg),
            last_fix: None,
        })
    }
}

impl Service for CourseService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        // A fix counts for this step only: a boat no camera sees has no fix.
        self.last_fix = None;
        for f in self.fix.drain(now)? {
            self.last_fix = f.valid.then_some(Fix {
                x_m: f64::from(f.x_m),
                y_m: f64::from(f.y_m),
            });
        }
        let heading = self.compass.update(now)?.map(|c| f64::from(c.heading_deg));
        let out = self.course.step(&CourseInput {
            fix: self.last_fix,
            heading_deg: heading,
        });
        for e in &out.events {
            let (kind, tack) = match *e {
                CourseEvent::TackStart { tack_number, .. } => (EventKind::TackStart, tack_number),
                CourseEvent::TackEnd { tack_number, .. } => (EventKind::TackEnd, tack_number),
                CourseEvent::LoopDone { .. } => (EventKind::LoopDone, out.tack_count),
                _ => continue,
            };
            let loop_index = match *e {
                CourseEvent::LoopDone { loop_index, .. } => loop_index,
                _ => out.loop_index,
            };
            self.events.publish(
                now,
                RunEvent {
                    header: Header::at(now),
                    kind: kind.code(),
                    loop_index,
                    tack_index: tack,
                    value: 0.0,
                },
            )?;
        }
        let error = heading.map_or(0.0, |h| wrap180(out.setpoint_deg - h));
        self.nav.publish(
            now,
            NavState {
                header: Header::at(now),
                heading_setpoint_deg: out.setpoint_deg as f32,
                heading_error_deg: error as f32,
                leg: codes::leg(out.leg).code(),
                rudder_base: codes::base_code(out.rudder_base),
                tack_side: codes::side_code(out.assist_side.filter(|_| out.tack_in_progress)),
                tack_in_progress: out.tack_in_progress,
                loop_index: out.loop_index,
                tack_count: out.tack_count,
            },
        )?;
        Ok(())
    }
}
