//! The per-step sensor quantities are consistent with the state and wind.

use sailbench_physics::sail::SailGeometry;
use sailbench_physics::{BoatState, Controls, ForceSensor, Params, World};

#[test]
fn step_report_quantities_are_consistent() {
    let p = Params::paper_defaults();
    let mut start = BoatState::at_rest(4.0, 6.0, 90.0);
    start.u = 0.5;
    let mut world = World::with_state(p, 8, start);
    let c = Controls {
        sail_deg: 45.0,
        rudder_deg: 5.0,
        ..Controls::default()
    };
    for _ in 0..200 {
        let r = world.step(&c);
        let s = &r.sensors;
        let st = r.state;
        // Fans' wind: from +y, about 1.3 m/s.
        assert!(
            s.true_wind_from_deg().abs() < 20.0,
            "{}",
            s.true_wind_from_deg()
        );
        assert!((1.0..1.6).contains(&s.true_wind_speed_m_s));
        assert!((s.speed_over_ground_m_s - st.speed_over_ground()).abs() < 1e-12);
        assert!((s.heading_deg - st.heading_deg()).abs() < 1e-12);
        let cog = s.course_over_ground_deg();
        let (vx, vy) = st.world_velocity();
        assert!((cog.to_radians().sin() * s.speed_over_ground_m_s - vx).abs() < 1e-9);
        assert!((cog.to_radians().cos() * s.speed_over_ground_m_s - vy).abs() < 1e-9);
        assert!((s.yaw_rate_deg_s - st.r.to_degrees()).abs() < 1e-12);
        // Apparent = true - velocity of the centre of effort (body frame).
        let g = SailGeometry::new(&p.boat.sail, r.applied.sail_deg.to_radians());
        let (sp, cp) = st.heading_rad.sin_cos();
        let w = s.true_wind_world;
        let wind_body = nalgebra::Vector2::new(w.x * sp + w.y * cp, w.x * cp - w.y * sp);
        let point = nalgebra::Vector2::new(st.u - st.r * g.ce.y, st.v + st.r * g.ce.x);
        assert!((s.apparent_wind_body - (wind_body - point)).norm() < 1e-12);
        // Sail-frame components are the body force rotated.
        let back = g.from_sail_frame(s.sail_fx_n, s.sail_fy_n);
        assert!((back - s.sail_force_body).norm() < 1e-12);
        assert!(s.sail_force_body.norm() > 0.0);
    }
}

#[test]
fn apparent_wind_angle_is_from_port_on_a_right_beam_reach() {
    let p = Params::paper_defaults();
    let mut world = World::with_state(p, 1, BoatState::at_rest(4.0, 6.0, 90.0));
    let r = world.step(&Controls::default());
    // Heading +x with the wind from +y: the wind comes from port, abeam.
    let a = r.sensors.apparent_wind_angle_deg();
    assert!((a + 90.0).abs() < 15.0, "apparent wind angle {a}");
}

#[test]
fn force_sensor_is_seeded_and_deterministic() {
    let p = Params::paper_defaults().boat.force_sensor;
    let mut a = ForceSensor::new(&p, 3);
    let mut b = ForceSensor::new(&p, 3);
    for _ in 0..100 {
        let (ax, ay) = a.measure(0.1, -0.05);
        let (bx, by) = b.measure(0.1, -0.05);
        assert_eq!((ax.to_bits(), ay.to_bits()), (bx.to_bits(), by.to_bits()));
        assert!((ax - 0.1).abs() < 0.02 && (ay + 0.05).abs() < 0.02);
    }
}
