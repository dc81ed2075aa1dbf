//! Equations of motion (3-DOF, body frame with added mass) and the RK4 step.
//!
//! `M nu_dot + C(nu) nu = tau` with `M = diag(m11, m22, m33)`,
//! `m11 = m + a_u`, `m22 = m + a_v`, `m33 = Iz + a_r`, and the rigid-body +
//! added-mass Coriolis terms (Munk moment included):
//! `m11 u' = X + m22 v r`, `m22 v' = Y - m11 u r`, `m33 r' = N - (m22 - m11) u v`.
//! Kinematics (heading clockwise from world +y):
//! `x' = u sin psi + v cos psi`, `y' = u cos psi - v sin psi`, `psi' = r`.

use crate::foil::Foil;
use crate::hull::{hull_force, windage_force, windage_load, HullParams};
use crate::motor::{motor_force, thrust, MotorParams};
use crate::params::Params;
use crate::rudder::rudder_chord;
use crate::sail::SailGeometry;
use crate::state::{BoatState, Controls};
use nalgebra::{Vector2, Vector3, Vector6};

/// Everything held constant over one step: the true wind (world frame) and
/// the actuator set-points turned into geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInputs {
    /// True wind velocity, world frame, m/s (direction the air moves).
    pub wind_world: Vector2<f64>,
    /// Sail geometry for the commanded sail angle.
    pub sail: SailGeometry,
    /// Rudder chord direction (body frame).
    pub rudder_chord: Vector2<f64>,
    /// Left motor duty in [0, 1].
    pub duty_left: f64,
    /// Right motor duty in [0, 1].
    pub duty_right: f64,
}

/// Forces on the boat at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Loads {
    /// Total `(X, Y, N)`, body frame (N, N, N*m).
    pub total: Vector3<f64>,
    /// Sail force, body frame, N.
    pub sail_body: Vector2<f64>,
    /// Apparent wind at the sail's centre of effort (air velocity relative
    /// to that point), body frame, m/s.
    pub apparent_ce: Vector2<f64>,
    /// True wind, body frame, m/s.
    pub true_wind_body: Vector2<f64>,
}

/// The parameters in the form the integrator uses (precomputed once).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    sail: Foil,
    rudder: Foil,
    hull: HullParams,
    motor: MotorParams,
    windage: f64,
    /// `[windage_moment]` when enabled: `0.5 rho cd A_side` and the centre's body x.
    windage_side: Option<(f64, f64)>,
    rudder_x: f64,
    rudder_y: f64,
    m11: f64,
    m22: f64,
    inv_m11: f64,
    inv_m22: f64,
    inv_m33: f64,
    sail_max_deg: f64,
    rudder_max_deg: f64,
    sail_params: crate::sail::SailParams,
}

impl Model {
    /// Precomputes the model from validated parameters.
    pub fn new(p: &Params) -> Self {
        let b = &p.boat;
        let fl = &p.env.fluid;
        let m11 = b.mass.mass_kg + b.mass.added_mass_surge_kg;
        let m22 = b.mass.mass_kg + b.mass.added_mass_sway_kg;
        let m33 = b.mass.yaw_inertia_kg_m2 + b.mass.added_yaw_inertia_kg_m2;
        Self {
            sail: Foil::new(&b.sail.aero, b.sail.area_m2, fl.air_density_kg_m3)
                .with_soft(&b.sail.aero, &b.sail.soft),
            rudder: Foil::new(&b.rudder.aero, b.rudder.area_m2, fl.water_density_kg_m3),
            hull: b.hull,
            motor: b.motor,
            windage: 0.5 * fl.air_density_kg_m3 * b.hull.windage_cd * b.hull.windage_area_m2,
            windage_side: b.windage_moment.enabled.then(|| {
                let w = &b.windage_moment;
                (
                    0.5 * fl.air_density_kg_m3 * b.hull.windage_cd * w.side_area_m2,
                    w.centre_x_m,
                )
            }),
            rudder_x: b.rudder.x_m,
            rudder_y: b.rudder.y_m,
            m11,
            m22,
            inv_m11: 1.0 / m11,
            inv_m22: 1.0 / m22,
            inv_m33: 1.0 / m33,
            sail_max_deg: b.sail.max_angle_deg,
            rudder_max_deg: b.rudder.max_angle_deg,
            sail_params: b.sail,
        }
    }

    /// Clamps the controls and turns them into step inputs with `wind_world`.
    pub fn inputs(&self, controls: &Controls, wind_world: Vector2<f64>) -> (Controls, StepInputs) {
        let c = controls.sanitized(self.rudder_max_deg, self.sail_max_deg);
        let inputs = StepInputs {
            wind_world,
            sail: SailGeometry::new(&self.sail_params, c.sail_deg.to_radians()),
            rudder_chord: rudder_chord(c.rudder_deg.to_radians()),
            duty_left: c.motor_left,
            duty_right: c.motor_right,
        };
        (c, inputs)
    }

    /// Motor thrusts `(left, right)`, N, at surge speed `u`.
    pub fn thrusts(&self, inp: &StepInputs, u: f64) -> (f64, f64) {
        (
            thrust(&self.motor, inp.duty_left, u),
            thrust(&self.motor, inp.duty_right, u),
        )
    }

    /// All forces at state `s = (x, y, psi, u, v, r)`.
    #[inline]
    pub fn loads(&self, s: &Vector6<f64>, inp: &StepInputs) -> Loads {
        let (sin_p, cos_p) = s[2].sin_cos();
        self.loads_sc(s, sin_p, cos_p, inp)
    }

    #[inline]
    fn loads_sc(&self, s: &Vector6<f64>, sin_p: f64, cos_p: f64, inp: &StepInputs) -> Loads {
        let (u, v, r) = (s[3], s[4], s[5]);
        let w = inp.wind_world;
        let wind_body = Vector2::new(w.x * sin_p + w.y * cos_p, w.x * cos_p - w.y * sin_p);

        // Sail at its centre of effort; point velocity = (u - r y, v + r x).
        let ce = inp.sail.ce;
        let apparent_ce = wind_body - Vector2::new(u - r * ce.y, v + r * ce.x);
        let sail = self.sail.force(apparent_ce, inp.sail.boom);
        let mut total = Vector3::new(sail.x, sail.y, ce.x * sail.y - ce.y * sail.x);

        match self.windage_side {
            None => {
                let windage = windage_force(self.windage, wind_body - Vector2::new(u, v));
                total.x += windage.x;
                total.y += windage.y;
            }
            Some((side, centre_x)) => {
                total += windage_load(
                    self.windage,
                    side,
                    centre_x,
                    wind_body,
                    &Vector3::new(u, v, r),
                );
            }
        }

        // Two rudders at (rudder_x, +-rudder_y): water flows opposite to the
        // point velocity.
        for y_r in [self.rudder_y, -self.rudder_y] {
            let flow = Vector2::new(-(u - r * y_r), -(v + r * self.rudder_x));
            let f = self.rudder.force(flow, inp.rudder_chord);
            total += Vector3::new(f.x, f.y, self.rudder_x * f.y - y_r * f.x);
        }

        total += motor_force(&self.motor, inp.duty_left, inp.duty_right, u);
        total += hull_force(&self.hull, &Vector3::new(u, v, r));
        Loads {
            total,
            sail_body: sail,
            apparent_ce,
            true_wind_body: wind_body,
        }
    }

    /// Sail force (body frame, N), apparent wind at the sail's centre of
    /// effort and true wind (both body frame, m/s) at state `s`: the part of
    /// [`Model::loads`] a sensor layer needs, without rudders, hull, motors.
    #[inline]
    pub fn sail_loads(&self, s: &BoatState, inp: &StepInputs) -> Loads {
        let (sin_p, cos_p) = s.heading_rad.sin_cos();
        let w = inp.wind_world;
        let wind_body = Vector2::new(w.x * sin_p + w.y * cos_p, w.x * cos_p - w.y * sin_p);
        let ce = inp.sail.ce;
        let apparent_ce = wind_body - Vector2::new(s.u - s.r * ce.y, s.v + s.r * ce.x);
        let sail = self.sail.force(apparent_ce, inp.sail.boom);
        Loads {
            total: Vector3::new(sail.x, sail.y, ce.x * sail.y - ce.y * sail.x),
            sail_body: sail,
            apparent_ce,
            true_wind_body: wind_body,
        }
    }

    /// Time derivative of `s = (x, y, psi, u, v, r)`.
    #[inline]
    pub fn derivative(&self, s: &Vector6<f64>, inp: &StepInputs) -> Vector6<f64> {
        let (sin_p, cos_p) = s[2].sin_cos();
        self.derivative_sc(s, sin_p, cos_p, inp)
    }

    #[inline]
    fn derivative_sc(
        &self,
        s: &Vector6<f64>,
        sin_p: f64,
        cos_p: f64,
        inp: &StepInputs,
    ) -> Vector6<f64> {
        let f = self.loads_sc(s, sin_p, cos_p, inp).total;
        let (u, v, r) = (s[3], s[4], s[5]);
        Vector6::new(
            u * sin_p + v * cos_p,
            u * cos_p - v * sin_p,
            r,
            (f.x + self.m22 * v * r) * self.inv_m11,
            (f.y - self.m11 * u * r) * self.inv_m22,
            (f.z - (self.m22 - self.m11) * u * v) * self.inv_m33,
        )
    }

    /// One classical Runge-Kutta 4 step of `dt` with inputs held constant.
    /// The heading is wrapped to (-pi, pi] afterwards. Walls are not applied.
    #[inline]
    pub fn rk4_step(&self, state: &mut BoatState, inp: &StepInputs, dt: f64) {
        let s = state.to_vector();
        // sin/cos of the heading once; the stages' headings differ from it by
        // a small angle and use the addition formulas.
        let (s0, c0) = s[2].sin_cos();
        let stage = |x: &Vector6<f64>| {
            let (sp, cp) = rotate_small(s0, c0, x[2] - s[2]);
            self.derivative_sc(x, sp, cp, inp)
        };
        let k1 = self.derivative_sc(&s, s0, c0, inp);
        let k2 = stage(&(s + k1 * (0.5 * dt)));
        let k3 = stage(&(s + k2 * (0.5 * dt)));
        let k4 = stage(&(s + k3 * dt));
        let next = s + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0);
        *state = BoatState::from_vector(&next);
        state.heading_rad = sailbench_geometry::angle::wrap_pi(state.heading_rad);
    }
}

/// `(sin, cos)` of `a + d` from `(sin a, cos a)` for a small `d` (Taylor
/// to d^7, error < 1e-13 for |d| <= 0.1 rad); larger `d` uses `sin_cos`.
#[inline]
fn rotate_small(s0: f64, c0: f64, d: f64) -> (f64, f64) {
    if d.abs() > 0.1 {
        let (sd, cd) = d.sin_cos();
        return (s0 * cd + c0 * sd, c0 * cd - s0 * sd);
    }
    let d2 = d * d;
    let sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
    let cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0)));
    (s0 * cd + c0 * sd, c0 * cd - s0 * sd)
}

#[cfg(test)]
mod tests {
    #[test]
    fn rotate_small_matches_sin_cos() {
        for &(a, d) in &[
            (0.3, 0.0),
            (1.0, 0.05),
            (-2.0, -0.1),
            (3.0, 0.099),
            (0.5, 0.7),
        ] {
            let (s, c) = super::rotate_small(f64::sin(a), f64::cos(a), d);
            assert!((s - (a + d).sin()).abs() < 1e-13, "{a} {d}");
            assert!((c - (a + d).cos()).abs() < 1e-13, "{a} {d}");
        }
    }

    use super::*;

    #[test]
    fn boat_at_rest_in_calm_water_stays_at_rest() {
        let m = Model::new(&Params::paper_defaults());
        let (_, inp) = m.inputs(&Controls::default(), Vector2::zeros());
        let mut s = BoatState::at_rest(4.0, 6.0, 30.0);
        let before = s;
        for _ in 0..100 {
            m.rk4_step(&mut s, &inp, 0.01);
        }
        assert_eq!(s, before);
    }

    #[test]
    fn coasting_boat_slows_down() {
        let m = Model::new(&Params::paper_defaults());
        let (_, inp) = m.inputs(&Controls::default(), Vector2::zeros());
        let mut s = BoatState::at_rest(4.0, 6.0, 0.0);
        s.u = 0.7;
        for _ in 0..300 {
            m.rk4_step(&mut s, &inp, 0.01);
        }
        assert!(s.u > 0.0 && s.u < 0.5, "u = {}", s.u);
        assert!(s.y > 6.5);
    }
}
