//! The `World`: parameters, state, wind field and clock stepped together
//! with a fixed `dt` (the common case; [`Model`] is the lower-level API).

use crate::dynamics::{Model, StepInputs};
use crate::params::Params;
use crate::pool::{enforce_walls, WallContact};
use crate::state::{BoatState, Controls};
use crate::wind::WindField;
use nalgebra::Vector2;
use sailbench_geometry::angle::wrap180;

/// What a sensor layer needs after a step, all at the end-of-step state
/// and the wind that will act during the next step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensors {
    /// True wind at the boat, world frame, m/s (the direction the air moves).
    pub true_wind_world: Vector2<f64>,
    /// True wind speed, m/s.
    pub true_wind_speed_m_s: f64,
    /// Apparent wind at the sail's centre of effort, body frame
    /// (x forward, y starboard), m/s: air velocity relative to that point.
    pub apparent_wind_body: Vector2<f64>,
    /// Apparent wind speed, m/s.
    pub apparent_wind_speed_m_s: f64,
    /// Sail force, sail frame (paper's sensor axes, see [`crate::sail`]), N.
    pub sail_fx_n: f64,
    /// Sail force, sail frame, N.
    pub sail_fy_n: f64,
    /// Sail force, body frame, N.
    pub sail_force_body: Vector2<f64>,
    /// Velocity over ground, world frame, m/s.
    pub velocity_world: Vector2<f64>,
    /// Speed over ground, m/s.
    pub speed_over_ground_m_s: f64,
    /// Heading, degrees (-180, 180], 0 = +y, clockwise.
    pub heading_deg: f64,
    /// Yaw rate, degrees/s, clockwise positive.
    pub yaw_rate_deg_s: f64,
    /// Thrust of the left motor, N.
    pub motor_left_thrust_n: f64,
    /// Thrust of the right motor, N.
    pub motor_right_thrust_n: f64,
}

impl Sensors {
    /// Compass direction the true wind blows FROM, degrees (-180, 180].
    /// (Angles are methods so a step does not pay for unused `atan2`s.)
    pub fn true_wind_from_deg(&self) -> f64 {
        let w = self.true_wind_world;
        wrap180((-w.x).atan2(-w.y).to_degrees())
    }

    /// Direction the apparent wind comes FROM relative to the bow, degrees,
    /// clockwise (+ = from starboard), (-180, 180].
    pub fn apparent_wind_angle_deg(&self) -> f64 {
        let a = self.apparent_wind_body;
        wrap180((-a.y).atan2(-a.x).to_degrees())
    }

    /// Course over ground (compass, degrees, (-180, 180]); the heading when
    /// the boat is still.
    pub fn course_over_ground_deg(&self) -> f64 {
        let v = self.velocity_world;
        if self.speed_over_ground_m_s > 1e-9 {
            wrap180(v.x.atan2(v.y).to_degrees())
        } else {
            self.heading_deg
        }
    }
}

/// Result of one [`World::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Sim time after the step, s.
    pub time_s: f64,
    /// State after the step.
    pub state: BoatState,
    /// Controls as applied (clamped).
    pub applied: Controls,
    /// Wall contact during the step, if any.
    pub wall_contact: Option<WallContact>,
    /// Sensor quantities.
    pub sensors: Sensors,
}

/// The emulated pool with one boat.
#[derive(Debug, Clone)]
pub struct World {
    params: Params,
    model: Model,
    wind: WindField,
    state: BoatState,
    steps: u64,
}

impl World {
    /// A world with the boat at rest at the pool centre, heading +90 deg
    /// (beam reach to the right). `seed` drives the gusts.
    pub fn new(params: Params, seed: u64) -> Self {
        let start = BoatState::at_rest(
            0.5 * params.env.pool.width_m,
            0.5 * params.env.pool.length_m,
            90.0,
        );
        Self::with_state(params, seed, start)
    }

    /// A world starting from `state`.
    pub fn with_state(params: Params, seed: u64, state: BoatState) -> Self {
        let wind = WindField::new(
            &params.env.wind,
            &params.env.pool,
            params.env.sim.dt_s,
            seed,
        );
        Self {
            model: Model::new(&params),
            params,
            wind,
            state,
            steps: 0,
        }
    }

    /// Scripted gusts on top of the random ones (fault scenarios).
    pub fn set_gust_events(&mut self, events: Vec<crate::wind::GustEvent>) {
        self.wind.set_events(events);
    }

    /// Advances by one fixed `dt`: RK4 with wind and controls held, walls,
    /// then the gusts advance.
    pub fn step(&mut self, controls: &Controls) -> StepReport {
        let dt = self.params.env.sim.dt_s;
        let wind = self.wind.velocity_at(self.state.x, self.state.y);
        let (applied, inputs) = self.model.inputs(controls, wind);
        self.model.rk4_step(&mut self.state, &inputs, dt);
        let radius = self.params.boat.hull.collision_radius_m;
        let wall_contact = enforce_walls(&self.params.env.pool, radius, &mut self.state);
        self.wind.advance();
        self.steps += 1;

        let wind = self.wind.velocity_at(self.state.x, self.state.y);
        let inputs = StepInputs {
            wind_world: wind,
            ..inputs
        };
        let loads = self.model.sail_loads(&self.state, &inputs);
        let (sail_fx_n, sail_fy_n) = inputs.sail.to_sail_frame(loads.sail_body);
        let (thrust_l, thrust_r) = self.model.thrusts(&inputs, self.state.u);
        let (vx, vy) = self.state.world_velocity();
        let sog = vx.hypot(vy);
        let app = loads.apparent_ce;
        let sensors = Sensors {
            true_wind_world: wind,
            true_wind_speed_m_s: wind.norm(),
            apparent_wind_body: app,
            apparent_wind_speed_m_s: app.norm(),
            sail_fx_n,
            sail_fy_n,
            sail_force_body: loads.sail_body,
            velocity_world: Vector2::new(vx, vy),
            speed_over_ground_m_s: sog,
            heading_deg: self.state.heading_deg(),
            yaw_rate_deg_s: self.state.r.to_degrees(),
            motor_left_thrust_n: thrust_l,
            motor_right_thrust_n: thrust_r,
        };
        StepReport {
            time_s: self.time_s(),
            state: self.state,
            applied,
            wall_contact,
            sensors,
        }
    }

    /// Current state.
    pub fn state(&self) -> &BoatState {
        &self.state
    }

    /// Replaces the state (e.g. to release the boat somewhere).
    pub fn set_state(&mut self, state: BoatState) {
        self.state = state;
    }

    /// Sim time, s (`steps * dt`, no accumulated rounding).
    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.params.env.sim.dt_s
    }

    /// Number of steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The model (lower-level API).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The wind field.
    pub fn wind(&self) -> &WindField {
        &self.wind
    }
}
