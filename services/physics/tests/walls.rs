//! The pool walls: contact is reported, the boat stays inside, nothing panics.

use proptest::prelude::*;
use sailbench_physics::{BoatState, Controls, Params, World};

#[test]
fn driving_into_the_right_wall_reports_contact_and_stays_inside() {
    let p = Params::paper_defaults();
    let dt = p.env.sim.dt_s;
    let radius = p.boat.hull.collision_radius_m;
    let mut world = World::with_state(p, 2, BoatState::at_rest(6.0, 6.0, 90.0));
    let c = Controls {
        motor_left: 1.0,
        motor_right: 1.0,
        sail_deg: 45.0,
        ..Controls::default()
    };
    let mut first_contact = None;
    for k in 0..(20.0 / dt) as usize {
        let r = world.step(&c);
        let s = r.state;
        assert!(
            s.x >= radius - 1e-12 && s.x <= 8.0 - radius + 1e-12,
            "x = {}",
            s.x
        );
        assert!(
            s.y >= radius - 1e-12 && s.y <= 12.0 - radius + 1e-12,
            "y = {}",
            s.y
        );
        if let Some(contact) = r.wall_contact {
            if first_contact.is_none() {
                assert!(contact.right, "{contact:?}");
                assert!(contact.impact_speed_m_s > 0.1, "{contact:?}");
                // The velocity into the wall is gone.
                assert!(s.world_velocity().0 <= 1e-12);
                first_contact = Some(k);
            }
        }
    }
    assert!(first_contact.is_some(), "never touched the wall");
}

#[test]
fn wind_pushes_a_drifting_boat_onto_the_far_wall() {
    let p = Params::paper_defaults();
    let dt = p.env.sim.dt_s;
    let mut world = World::with_state(p, 4, BoatState::at_rest(4.0, 2.0, 90.0));
    // Sail eased right out, drifting downwind toward y = 0.
    let c = Controls {
        sail_deg: 90.0,
        ..Controls::default()
    };
    let touched = (0..(120.0 / dt) as usize)
        .filter_map(|_| world.step(&c).wall_contact)
        .any(|c| c.bottom);
    assert!(touched, "never reached the far wall");
    assert!(world.state().y >= p.boat.hull.collision_radius_m - 1e-12);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn any_controls_any_start_never_panic_and_stay_inside(
        x in -5.0f64..15.0,
        y in -5.0f64..20.0,
        heading in -400.0f64..400.0,
        u in -3.0f64..3.0,
        v in -3.0f64..3.0,
        r in -5.0f64..5.0,
        commands in proptest::collection::vec(
            (-100.0f64..100.0, -200.0f64..200.0, -0.5f64..1.5, -0.5f64..1.5), 1..8),
        seed in any::<u64>(),
    ) {
        let p = Params::paper_defaults();
        let radius = p.boat.hull.collision_radius_m;
        let start = BoatState { x, y, heading_rad: heading.to_radians(), u, v, r };
        let mut world = World::with_state(p, seed, start);
        for (rudder, sail, l, rt) in commands {
            let c = Controls { rudder_deg: rudder, sail_deg: sail, motor_left: l, motor_right: rt };
            for _ in 0..50 {
                let rep = world.step(&c);
                let s = rep.state;
                prop_assert!(s.x.is_finite() && s.y.is_finite() && s.u.is_finite());
                prop_assert!(s.x >= radius - 1e-9 && s.x <= 8.0 - radius + 1e-9);
                prop_assert!(s.y >= radius - 1e-9 && s.y <= 12.0 - radius + 1e-9);
                prop_assert!(s.heading_rad > -core::f64::consts::PI - 1e-12);
                prop_assert!(s.heading_rad <= core::f64::consts::PI + 1e-12);
                prop_assert!(rep.applied.rudder_deg.abs() <= 40.0);
                prop_assert!(rep.applied.sail_deg.abs() <= 90.0);
            }
        }
    }
}
