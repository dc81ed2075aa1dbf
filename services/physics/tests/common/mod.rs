//! Helpers shared by the integration tests and examples: open-water
//! parameters, a simple heading-hold rudder law and steady-state runs.
#![allow(dead_code)]

use sailbench_geometry::angle::wrap180;
use sailbench_physics::{BoatState, Controls, Params, World};

/// The paper's parameters in open water (a 2 km pool, uniform wind), with
/// or without gusts.
pub fn open_water(gusts: bool) -> Params {
    let mut p = Params::paper_defaults();
    p.env.pool.width_m = 2000.0;
    p.env.pool.length_m = 2000.0;
    p.env.wind.cross_variation = 0.0;
    p.env.wind.along_variation = 0.0;
    if !gusts {
        p.env.wind.gust_speed_sigma_m_s = 0.0;
        p.env.wind.gust_direction_sigma_deg = 0.0;
    }
    p.validate().expect("open-water params valid");
    p
}

/// PI-D heading hold; positive rudder turns the bow to port.
#[derive(Debug, Clone, Copy)]
pub struct HeadingHold {
    pub setpoint_deg: f64,
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    integral: f64,
}

impl HeadingHold {
    pub fn new(setpoint_deg: f64) -> Self {
        Self {
            setpoint_deg,
            kp: 1.0,
            ki: 0.3,
            kd: 0.3,
            integral: 0.0,
        }
    }

    /// Rudder angle (deg) for the current state.
    pub fn rudder(&mut self, s: &BoatState, dt: f64) -> f64 {
        let e = wrap180(self.setpoint_deg - s.heading_deg());
        self.integral = (self.integral + e * dt).clamp(-40.0, 40.0);
        let u = self.kp * e + self.ki * self.integral - self.kd * s.r.to_degrees();
        (-u).clamp(-40.0, 40.0)
    }
}

/// Averages over the tail of a run with fixed sail angle and heading hold.
#[derive(Debug, Clone, Copy)]
pub struct SteadyRun {
    pub sail_deg: f64,
    pub mean_u: f64,
    /// Velocity made good toward +y (upwind), m/s.
    pub vmg: f64,
    pub mean_leeway_deg: f64,
    pub mean_abs_heading_err_deg: f64,
    pub min_u: f64,
}

/// Runs `duration_s` at heading `heading_deg` (world = wind-relative: the
/// wind is from +y) with `sail_deg`, released at `u0`; averages over the
/// last `average_s`.
pub fn steady_run(
    params: &Params,
    heading_deg: f64,
    sail_deg: f64,
    u0: f64,
    duration_s: f64,
    average_s: f64,
    seed: u64,
) -> SteadyRun {
    let dt = params.env.sim.dt_s;
    let mut start = BoatState::at_rest(
        0.5 * params.env.pool.width_m,
        0.5 * params.env.pool.length_m,
        heading_deg,
    );
    start.u = u0;
    let mut world = World::with_state(*params, seed, start);
    let mut hold = HeadingHold::new(heading_deg);
    let steps = (duration_s / dt).round() as u64;
    let avg_from = ((duration_s - average_s) / dt).round() as u64;
    let (mut n, mut su, mut sleeway, mut serr) = (0.0, 0.0, 0.0, 0.0);
    let mut min_u = f64::INFINITY;
    let mut y0 = 0.0;
    for k in 0..steps {
        if k == avg_from {
            y0 = world.state().y;
        }
        let rudder = hold.rudder(world.state(), dt);
        let c = Controls {
            rudder_deg: rudder,
            sail_deg,
            ..Controls::default()
        };
        let rep = world.step(&c);
        if k >= avg_from {
            let s = rep.state;
            n += 1.0;
            su += s.u;
            sleeway += s.v.atan2(s.u.abs().max(1e-6)).to_degrees();
            serr += wrap180(heading_deg - s.heading_deg()).abs();
            min_u = min_u.min(s.u);
        }
    }
    SteadyRun {
        sail_deg,
        mean_u: su / n,
        vmg: (world.state().y - y0) / average_s,
        mean_leeway_deg: sleeway / n,
        mean_abs_heading_err_deg: serr / n,
        min_u,
    }
}

/// Best sail angle (by `score`) over the leeward side's range.
pub fn best_trim(
    params: &Params,
    heading_deg: f64,
    u0: f64,
    duration_s: f64,
    average_s: f64,
    score: impl Fn(&SteadyRun) -> f64,
) -> SteadyRun {
    // Heading right of the wind (0..180): wind from port, boom to starboard.
    let side = if heading_deg >= 0.0 { 1.0 } else { -1.0 };
    let mut best: Option<SteadyRun> = None;
    let mut sail = 0.0;
    while sail <= 90.0 {
        let run = steady_run(
            params,
            heading_deg,
            side * sail,
            u0,
            duration_s,
            average_s,
            1,
        );
        if best.as_ref().is_none_or(|b| score(&run) > score(b)) {
            best = Some(run);
        }
        sail += 2.5;
    }
    best.expect("at least one trim")
}
