//! One motor alone turns the boat in the documented direction.

use sailbench_physics::{BoatState, Controls, Params, World};

fn heading_change_after(params: Params, left: f64, right: f64, seconds: f64) -> f64 {
    let dt = params.env.sim.dt_s;
    let mut world = World::with_state(params, 1, BoatState::at_rest(4.0, 6.0, 0.0));
    let c = Controls {
        motor_left: left,
        motor_right: right,
        ..Controls::default()
    };
    let mut unwrapped = 0.0;
    let mut last = world.state().heading_deg();
    for _ in 0..(seconds / dt).round() as usize {
        let h = world.step(&c).state.heading_deg();
        unwrapped += sailbench_geometry::angle::wrap180(h - last);
        last = h;
    }
    unwrapped
}

fn calm() -> Params {
    let mut p = Params::paper_defaults();
    p.env.wind.mean_speed_m_s = 0.0;
    p.env.wind.gust_speed_sigma_m_s = 0.0;
    p.env.wind.gust_direction_sigma_deg = 0.0;
    p
}

#[test]
fn right_motor_alone_turns_the_bow_to_port() {
    let calm = calm();
    let d = heading_change_after(calm, 0.0, 1.0, 2.0);
    assert!(
        d < -10.0,
        "heading change {d} deg (must be counter-clockwise)"
    );
    // Also against the fans' wind.
    let d = heading_change_after(Params::paper_defaults(), 0.0, 1.0, 2.0);
    assert!(d < -10.0, "heading change {d} deg in wind");
}

#[test]
fn left_motor_alone_turns_the_bow_to_starboard() {
    let calm = calm();
    let d = heading_change_after(calm, 1.0, 0.0, 2.0);
    assert!(d > 10.0, "heading change {d} deg (must be clockwise)");
}

#[test]
fn both_motors_drive_straight_and_thrust_falls_with_speed() {
    let calm = calm();
    let dt = calm.env.sim.dt_s;
    let mut world = World::with_state(calm, 1, BoatState::at_rest(4.0, 1.0, 0.0));
    let c = Controls {
        motor_left: 1.0,
        motor_right: 1.0,
        ..Controls::default()
    };
    let first = world.step(&c);
    for _ in 0..(5.0 / dt) as usize {
        world.step(&c);
    }
    let later = world.step(&c);
    assert!(later.state.heading_deg().abs() < 1e-9, "went off course");
    assert!(later.state.u > 0.3, "u = {}", later.state.u);
    assert!(later.sensors.motor_right_thrust_n < first.sensors.motor_right_thrust_n);
}
