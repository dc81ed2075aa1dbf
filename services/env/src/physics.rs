use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx};
use sailbench_bus_schema::*;
use sailbench_physics::{BoatState, Controls, ForceSensor, Params, World};

use crate::feedback::Feedback;

/// The wind/pool physics: steps the 3-DOF world with the actuator positions the boat reports,
/// publishes the true pose and wind and the sail force sensor's reading; a wall contact is a
/// `LeftPool` event.
#[derive(Debug)]
pub struct PhysicsService {
    feedback: Feedback,
    pose: Publisher<TruePose>,
    wind: Publisher<TrueWind>,
    events: Publisher<RunEvent>,
    force: Publisher<SailForce>,
    force_sensor: ForceSensor,
    world: World,
    controls: Controls,
    in_contact: bool,
    dt_ns: u64,
    substeps_done: u64,
}

impl PhysicsService {
    /// Physics on `node`, the boat starting at rest at `start`.
    pub fn new(node: &Node, params: Params, seed: u64, start: BoatState) -> Result<Self, BusError> {
        let dt_ns = params.env.sim.dt_ns();
        Ok(Self {
            feedback: Feedback::new(node)?,
            pose: node.publisher(POSE)?,
            wind: node.publisher(WIND)?,
            events: node.publisher(EVENTS)?,
            force: node.publisher(SAIL_FORCE)?,
            force_sensor: ForceSensor::new(&params.boat.force_sensor, seed ^ 0x5a11),
            world: World::with_state(params, seed, start),
            controls: Controls::default(),
            in_contact: false,
            dt_ns: dt_ns.max(1),
            substeps_done: 0,
        })
    }

    /// The same physics with scripted gusts (fault scenarios).
    pub fn with_gusts(mut self, gusts: Vec<sailbench_physics::GustEvent>) -> Self {
        self.world.set_gust_events(gusts);
        self
    }

    /// The world, for reports.
    pub fn world(&self) -> &World {
        &self.world
    }
}

impl Service for PhysicsService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        let feedback = self.feedback.latest(now)?;
        if let Some(r) = feedback.rudder {
            self.controls.rudder_deg = f64::from(r.left_deg + r.right_deg) / 2.0;
        }
        if let Some(s) = feedback.sail {
            self.controls.sail_deg = f64::from(s.angle_deg);
        }
        if let Some(m) = feedback.motor {
            self.controls.motor_left = f64::from(m.left_duty);
            self.controls.motor_right = f64::from(m.right_duty);
        }
        // The physics keeps its own fixed dt; it catches up to the clock's time.
        let target = now / self.dt_ns + 1;
        let mut report = None;
        while self.substeps_done < target {
            report = Some(self.world.step(&self.controls));
            self.substeps_done += 1;
        }
        let Some(rep) = report else {
            return Ok(());
        };
        let s = rep.state;
        self.pose.publish(
            now,
            TruePose {
                header: Header::at(now),
                x_m: s.x,
                y_m: s.y,
                heading_deg: s.heading_deg(),
                surge_m_s: s.u,
                sway_m_s: s.v,
                yaw_rate_deg_s: s.r.to_degrees(),
            },
        )?;
        self.wind.publish(
            now,
            TrueWind {
                header: Header::at(now),
                speed_m_s: rep.sensors.true_wind_speed_m_s as f32,
                from_deg: rep.sensors.true_wind_from_deg() as f32,
            },
        )?;
        let (fx, fy) = self
            .force_sensor
            .measure(rep.sensors.sail_fx_n, rep.sensors.sail_fy_n);
        self.force.publish(
            now,
            SailForce {
                header: Header::at(now),
                fx_n: fx as f32,
                fy_n: fy as f32,
            },
        )?;
        let contact = rep.wall_contact.is_some();
        if contact && !self.in_contact {
            self.events.publish(
                now,
                RunEvent {
                    header: Header::at(now),
                    kind: EventKind::LeftPool.code(),
                    loop_index: 0,
                    tack_index: 0,
                    value: rep.wall_contact.map_or(0.0, |w| w.impact_speed_m_s as f32),
                },
            )?;
        }
        self.in_contact = contact;
        Ok(())
    }
}
