//! The paper's eq. (3)-(4), the map generator and its CSV round trip.

use proptest::prelude::*;
use sailbench_physics::force_map::{
    eq4_theta_rad, forward_force_from_sensor, generate, paper_forward_force, read_csv,
    reference_sail_force, sail_angle_from_phi,
};
use sailbench_physics::sail::SailGeometry;
use sailbench_physics::{MapError, Params, Tack};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Eq. (3)-(4) on sail-frame (Fx, Fy) equals the projection of the sail
    /// force on the heading, for any heading, boom direction and force.
    #[test]
    fn eq4_equals_the_projection_on_the_heading(
        theta_s in -180.0f64..180.0,
        phi in 0.0f64..360.0,
        f_fwd in -1.0f64..1.0,
        f_stbd in -1.0f64..1.0,
    ) {
        let p = Params::paper_defaults();
        let sail = sail_angle_from_phi(phi, theta_s);
        let g = SailGeometry::new(&p.boat.sail, sail.to_radians());
        let f_body = nalgebra::Vector2::new(f_fwd, f_stbd);
        let (fx, fy) = g.to_sail_frame(f_body);
        let eq = forward_force_from_sensor(theta_s, phi, fx, fy);
        // The body x axis is the heading.
        prop_assert!((eq - f_fwd).abs() < 1e-12, "eq {} vs projection {}", eq, f_fwd);
    }

    /// The same with the model's own sail force at the reference condition.
    #[test]
    fn reference_force_projection_matches(theta_s in -180.0f64..180.0, phi in 0.0f64..360.0) {
        let p = Params::paper_defaults();
        let (fx, fy) = reference_sail_force(&p, theta_s, phi);
        let sail = sail_angle_from_phi(phi, theta_s);
        let g = SailGeometry::new(&p.boat.sail, sail.to_radians());
        let f_body = g.from_sail_frame(fx, fy);
        let eq = paper_forward_force(eq4_theta_rad(theta_s), phi.to_radians(), fx, fy);
        prop_assert!((eq - f_body.x).abs() < 1e-12);
    }
}

#[test]
fn eq4_with_clockwise_theta_is_not_a_projection() {
    // Documented limitation: fed the clockwise theta_s directly, eq. (4)
    // depends on theta + Phi while the projection depends on theta - Phi.
    let p = Params::paper_defaults();
    let (theta_s, phi) = (10.0f64, 190.0f64);
    let g = SailGeometry::new(&p.boat.sail, sail_angle_from_phi(phi, theta_s).to_radians());
    let f_body = nalgebra::Vector2::new(0.5, 0.0);
    let (fx, fy) = g.to_sail_frame(f_body);
    let naive = paper_forward_force(theta_s.to_radians(), phi.to_radians(), fx, fy);
    assert!((naive - 0.5).abs() > 0.01, "naive {naive}");
    assert!((forward_force_from_sensor(theta_s, phi, fx, fy) - 0.5).abs() < 1e-12);
}

#[test]
fn generated_map_parses_back_rectangular_and_equal() {
    let p = Params::paper_defaults();
    let map = generate(&p);
    let csv = map.to_csv("sailbench-physics forward-force map\nreference: defaults");
    assert!(csv.starts_with("# "));
    let back = read_csv(&csv).unwrap();
    for tack in [Tack::Right, Tack::Left] {
        let (a, b) = (map.tack(tack), back.tack(tack));
        assert_eq!(a.theta_deg, b.theta_deg);
        assert_eq!(a.phi_deg, b.phi_deg);
        assert_eq!(b.f_forward_n.len(), b.theta_deg.len() * b.phi_deg.len());
        assert_eq!(b.theta_deg.first(), Some(&0.0));
        assert_eq!(b.theta_deg.last(), Some(&180.0));
        assert!(b.phi_deg.iter().all(|&x| (0.0..360.0).contains(&x)));
        for (x, y) in a.f_forward_n.iter().zip(&b.f_forward_n) {
            assert!((x - y).abs() <= 5e-7, "{x} vs {y}");
        }
    }
}

#[test]
fn best_phi_at_beam_reach_gives_a_plausible_sail_angle() {
    let map = generate(&Params::paper_defaults());
    for tack in [Tack::Right, Tack::Left] {
        let best = map.tack(tack).best(tack, 90.0).unwrap();
        eprintln!("{tack:?} theta 90: best {best:?}");
        assert_eq!(best.theta_deg, 90.0);
        assert!(
            (40.0..=90.0).contains(&best.sail_angle_deg.abs()),
            "sail {} deg",
            best.sail_angle_deg
        );
        // Boom to leeward: right tack has the wind from port.
        assert_eq!(best.sail_angle_deg > 0.0, tack == Tack::Right);
        assert!(best.f_forward_n > 0.0);
    }
    // Close-hauled the best trim is much closer in.
    let best = map.right.best(Tack::Right, 40.0).unwrap();
    assert!(best.sail_angle_deg.abs() < 35.0, "{best:?}");
}

#[test]
fn tacks_mirror_each_other() {
    let map = generate(&Params::paper_defaults());
    let r = map.right.best(Tack::Right, 45.0).unwrap();
    let l = map.left.best(Tack::Left, 45.0).unwrap();
    assert!((r.f_forward_n - l.f_forward_n).abs() < 1e-9);
    assert!((r.sail_angle_deg + l.sail_angle_deg).abs() < 1e-9);
}

const GOOD: &str = "# c\ntack,theta_deg,phi_deg,f_forward_n\n\
right,0,0,0.1\nright,0,180,0.2\nright,90,0,0.3\nright,90,180,0.4\n\
left,45,90,0.5\n";

#[test]
fn reader_accepts_a_small_map_in_any_row_order() {
    let shuffled = "tack,theta_deg,phi_deg,f_forward_n\nleft,45,90,0.5\n\
right,90,180,0.4\nright,0,0,0.1\nright,90,0,0.3\nright,0,180,0.2\n";
    assert_eq!(read_csv(GOOD).unwrap(), read_csv(shuffled).unwrap());
    assert_eq!(read_csv(GOOD).unwrap().right.get(1, 1), 0.4);
}

#[test]
fn reader_rejects_malformed_maps() {
    type IsExpected = fn(&MapError) -> bool;
    let cases: [(&str, IsExpected); 8] = [
        ("tack,theta,phi,f\nright,0,0,1\n", |e| {
            matches!(e, MapError::Header { .. })
        }),
        ("", |e| matches!(e, MapError::Header { .. })),
        ("tack,theta_deg,phi_deg,f_forward_n\nright,0,0\n", |e| {
            matches!(e, MapError::FieldCount { .. })
        }),
        ("tack,theta_deg,phi_deg,f_forward_n\nup,0,0,1\n", |e| {
            matches!(e, MapError::Tack { .. })
        }),
        (
            "tack,theta_deg,phi_deg,f_forward_n\nright,0,360,1\nleft,0,0,1\n",
            |e| {
                matches!(
                    e,
                    MapError::Value {
                        column: "phi_deg",
                        ..
                    }
                )
            },
        ),
        (
            "tack,theta_deg,phi_deg,f_forward_n\nright,0,0,NaN\nleft,0,0,1\n",
            |e| {
                matches!(
                    e,
                    MapError::Value {
                        column: "f_forward_n",
                        ..
                    }
                )
            },
        ),
        (
            "tack,theta_deg,phi_deg,f_forward_n\nright,0,0,1\nright,0,0,2\nleft,0,0,1\n",
            |e| matches!(e, MapError::Duplicate { .. }),
        ),
        (
            "tack,theta_deg,phi_deg,f_forward_n\nright,0,0,1\nright,5,10,1\nleft,0,0,1\n",
            |e| matches!(e, MapError::NotRectangular { .. }),
        ),
    ];
    for (text, ok) in cases {
        let e = read_csv(text).unwrap_err();
        assert!(ok(&e), "{text:?} -> {e:?}");
    }
    let e = read_csv("tack,theta_deg,phi_deg,f_forward_n\nright,0,0,1\n").unwrap_err();
    assert_eq!(e, MapError::EmptyTack { tack: "left" });
}

/// The map's reference boat speed may be 0 (a boat held in the wind, as a map measured on a
/// fixed force sensor would be): the apparent wind is then the true wind itself, so a boom
/// feathered along it feels the profile drag of the full true wind and nothing else.
#[test]
fn a_map_referenced_to_a_held_boat_sees_the_true_wind() {
    let mut p = Params::paper_defaults();
    p.env.force_map.boat_speed_m_s = 0.0;
    p.validate().unwrap();
    let sail = &p.boat.sail;
    let w = p.env.force_map.wind_speed_m_s;
    let q = 0.5 * p.env.fluid.air_density_kg_m3 * sail.area_m2 * w * w;
    // Head to wind (theta 0), boom straight aft (Phi 180): alpha 0.
    let (fx, fy) = reference_sail_force(&p, 0.0, 180.0);
    assert!(fx.abs() < 1e-12, "no lift at alpha 0, fx {fx}");
    assert!(
        (fy - q * sail.aero.cd0).abs() < 1e-12,
        "fy {fy} vs {}",
        q * sail.aero.cd0
    );
    // Moving at the shipped 0.5 m/s the same boom meets a faster apparent wind.
    let (_, fy_moving) = reference_sail_force(&Params::paper_defaults(), 0.0, 180.0);
    assert!(fy_moving > fy * 1.5, "{fy_moving} vs {fy}");
}

/// Held, the apparent wind at a close-hauled heading is freer than under way, so the map's
/// best trim eases the boom further out, and the slower the reference the further.
#[test]
fn a_slower_reference_eases_the_close_hauled_trim() {
    let trim = |u: f64| {
        let mut p = Params::paper_defaults();
        p.env.force_map.boat_speed_m_s = u;
        let best = generate(&p).right.best(Tack::Right, 35.0).unwrap();
        best.sail_angle_deg
    };
    let (held, slow, shipped) = (trim(0.0), trim(0.3), trim(0.5));
    assert!(
        held > slow && slow > shipped,
        "sail angle at theta 35: held {held}, 0.3 m/s {slow}, 0.5 m/s {shipped}"
    );
}

#[test]
fn a_negative_reference_speed_is_refused_by_file_key_and_value() {
    use sailbench_params::testing::{assert_mentions, rejection, replace_key};
    use sailbench_physics::params::POOL_TOML;
    let text = replace_key(
        POOL_TOML,
        "[force_map]",
        "boat_speed_m_s",
        "boat_speed_m_s = -0.1",
    );
    let e = rejection::<sailbench_physics::EnvParams>(&text);
    assert_mentions(
        &e.to_string(),
        &[
            "params/pool.toml",
            "force_map.boat_speed_m_s",
            "-0.1",
            "[0, 5]",
        ],
    );
}
