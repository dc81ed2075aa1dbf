//! Halving the physics' dt changes a 60 s run's distance and electrical energy by less
//! than 1 %: the world, the servos and the electrical model stepped together.

use sailbench_geometry::angle::wrap180;
use sailbench_physics::{Controls, Params, World};
use sailbench_sensors::ShippedFile;
use sailbench_sensors::{ElectricalLoad, ElectricalParams, LoadModel, SensorsParams, Servo};

/// Beam reach, close-hauled at 45 degrees, then a motor-assisted tack to -45.
fn run(dt: f64) -> (f64, f64) {
    let mut params = Params::paper_defaults();
    params.env.sim.dt_s = dt;
    // Gust sequences depend on the step; keep the wind steady for this comparison.
    params.env.wind.gust_speed_sigma_m_s = 0.0;
    params.env.wind.gust_direction_sigma_deg = 0.0;
    let mut world = World::new(params, 3);
    let sp = SensorsParams::shipped();
    let mut rudder = Servo::new(sp.rudder_left);
    let mut sail = Servo::new(sp.sail);
    let load_model = LoadModel::new(ElectricalParams::shipped().load);
    let steps = (60.0 / dt).round() as usize;
    let (mut x, mut y) = (world.state().x, world.state().y);
    let (mut distance, mut energy) = (0.0, 0.0);
    let mut integral = 0.0;
    for k in 0..steps {
        let t = k as f64 * dt;
        let (setpoint, sail_cmd) = sailbench_physics::testing::reach_then_tack(t);
        let s = *world.state();
        let e = wrap180(setpoint - s.heading_deg());
        integral = (integral + e * dt).clamp(-40.0, 40.0);
        let u = e + 0.3 * integral - 0.3 * s.r.to_degrees();
        let r = rudder.step(dt, (-u).clamp(-40.0, 40.0));
        let sl = sail.step(dt, sail_cmd);
        let motor_right = if t >= 40.0 && e < -30.0 { 1.0 } else { 0.0 };
        world.step(&Controls {
            rudder_deg: r.angle_deg,
            sail_deg: sl.angle_deg,
            motor_left: 0.0,
            motor_right,
        });
        let load = ElectricalLoad {
            rudder_left_rate_deg_s: r.rate_deg_s.abs(),
            rudder_right_rate_deg_s: r.rate_deg_s.abs(),
            sail_rate_deg_s: sl.rate_deg_s.abs(),
            motor_left_duty: 0.0,
            motor_right_duty: motor_right,
        };
        energy += load_model.power(&load).total_w * dt;
        let n = world.state();
        distance += (n.x - x).hypot(n.y - y);
        (x, y) = (n.x, n.y);
    }
    (distance, energy)
}

#[test]
fn halving_dt_changes_distance_and_energy_by_under_one_percent() {
    let (d1, e1) = run(0.02);
    let (d2, e2) = run(0.01);
    assert!(d1 > 10.0 && e1 > 100.0, "{d1} m, {e1} J");
    let dd = (d1 - d2).abs() / d2;
    let de = (e1 - e2).abs() / e2;
    assert!(
        dd < 0.01,
        "distance {d1:.3} vs {d2:.3} m ({:.2} %)",
        dd * 100.0
    );
    assert!(
        de < 0.01,
        "energy {e1:.2} vs {e2:.2} J ({:.2} %)",
        de * 100.0
    );
}
