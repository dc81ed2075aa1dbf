//! The fixed step is small enough: halving dt changes the distance sailed in
//! 60 s by less than 1 %.

use crate::common;

use sailbench_physics::{Controls, Params, World};

/// Beam reach, close-hauled at 45 deg, then a motor-assisted tack to -45 deg.
fn distance_sailed(mut params: Params, dt: f64) -> f64 {
    params.env.sim.dt_s = dt;
    let mut world = World::new(params, 3);
    let mut hold = common::HeadingHold::new(90.0);
    let steps = (60.0 / dt).round() as usize;
    let (mut x, mut y) = (world.state().x, world.state().y);
    let mut distance = 0.0;
    for k in 0..steps {
        let t = k as f64 * dt;
        let (setpoint, sail) = sailbench_physics::testing::reach_then_tack(t);
        hold.setpoint_deg = setpoint;
        let err = sailbench_geometry::angle::wrap180(setpoint - world.state().heading_deg());
        let c = Controls {
            rudder_deg: hold.rudder(world.state(), dt),
            sail_deg: sail,
            // Tack assist: the right motor turns the bow to port until the
            // error is within the paper's 30 deg bound.
            motor_right: if t >= 40.0 && err < -30.0 { 1.0 } else { 0.0 },
            motor_left: 0.0,
        };
        let s = world.step(&c).state;
        distance += (s.x - x).hypot(s.y - y);
        (x, y) = (s.x, s.y);
    }
    distance
}

/// The distance sailed at the parameters' dt and at half of it, and their relative
/// difference.
fn at_dt_and_half(params: Params) -> (f64, f64, f64) {
    let dt = params.env.sim.dt_s;
    let d1 = distance_sailed(params, dt);
    let d2 = distance_sailed(params, dt / 2.0);
    (d1, d2, (d1 - d2).abs() / d2)
}

#[test]
fn halving_dt_changes_60_s_distance_by_less_than_one_percent() {
    // Gusts off: their random sequence depends on dt by construction.
    let params = common::open_water(false);
    let dt = params.env.sim.dt_s;
    let (d1, d2, rel) = at_dt_and_half(params);
    eprintln!(
        "dt={dt}: {d1:.4} m, dt={}: {d2:.4} m, difference {:.4} %",
        dt / 2.0,
        rel * 100.0
    );
    assert!(d2 > 20.0, "the boat barely moved: {d2} m");
    assert!(rel < 0.01, "difference {:.3} %", rel * 100.0);
}

#[test]
fn halving_dt_in_the_pool_with_walls_stays_close() {
    // The real pool: walls make the run non-smooth, so only a loose bound.
    let mut params = Params::paper_defaults();
    params.env.wind.gust_speed_sigma_m_s = 0.0;
    params.env.wind.gust_direction_sigma_deg = 0.0;
    let dt = params.env.sim.dt_s;
    let (d1, d2, rel) = at_dt_and_half(params);
    eprintln!(
        "pool: dt={dt}: {d1:.4} m, dt/2: {d2:.4} m, difference {:.4} %",
        rel * 100.0
    );
    assert!(rel < 0.05, "difference {:.3} %", rel * 100.0);
}
