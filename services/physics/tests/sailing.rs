//! Sailing performance that must come out of the physics: beam-reach speed,
//! leeway when beating, and the no-go zone near 35 deg off the wind.
//! The wind is the default fans' wind with its gusts, without walls.

use crate::common;

use common::{best_trim, open_water, SteadyRun};

#[test]
fn beam_reach_speed_is_about_the_papers_0_7_m_s() {
    let p = open_water(true);
    let run = best_trim(&p, 90.0, 0.3, 60.0, 30.0, |r| r.mean_u);
    eprintln!(
        "beam reach: sail {:.1} deg, u = {:.3} m/s, leeway {:.2} deg",
        run.sail_deg, run.mean_u, run.mean_leeway_deg
    );
    assert!((0.5..=0.8).contains(&run.mean_u), "u = {}", run.mean_u);
    assert!(
        run.sail_deg > 20.0 && run.sail_deg < 70.0,
        "odd trim {}",
        run.sail_deg
    );
}

fn close_hauled(theta: f64) -> SteadyRun {
    let p = open_water(true);
    let run = best_trim(&p, theta, 0.3, 90.0, 60.0, |r| r.vmg);
    eprintln!(
        "theta {theta:.0}: sail {:.1} deg, u = {:.3} m/s, VMG = {:.3} m/s, leeway {:.2} deg, min u {:.3}",
        run.sail_deg, run.mean_u, run.vmg, run.mean_leeway_deg, run.min_u
    );
    run
}

#[test]
fn no_go_zone_35_deg_is_clearly_worse_than_40_to_45() {
    let r35 = close_hauled(35.0);
    let r40 = close_hauled(40.0);
    let r45 = close_hauled(45.0);
    let r50 = close_hauled(50.0);
    let r55 = close_hauled(55.0);
    assert!(
        r35.vmg < 0.9 * r40.vmg,
        "VMG 35 {} vs 40 {}",
        r35.vmg,
        r40.vmg
    );
    assert!(
        r35.vmg < 0.9 * r45.vmg,
        "VMG 35 {} vs 45 {}",
        r35.vmg,
        r45.vmg
    );
    assert!(
        r35.mean_u < 0.8 * r45.mean_u,
        "the boat must slow a lot at 35 deg"
    );
    // Progress to windward is positive at every angle of the paper.
    for r in [&r35, &r40, &r45, &r50, &r55] {
        assert!(r.vmg > 0.05, "{r:?}");
    }
}

#[test]
fn boat_drifts_to_leeward_when_beating() {
    let r = close_hauled(45.0);
    // Right tack: wind from port, drift to starboard (v > 0).
    assert!(r.mean_leeway_deg > 1.0, "leeway {}", r.mean_leeway_deg);
    assert!(r.mean_leeway_deg < 15.0, "leeway {}", r.mean_leeway_deg);
}

#[test]
fn head_to_wind_the_boat_cannot_sail() {
    let p = open_water(false);
    let r = best_trim(&p, 0.0, 0.0, 60.0, 30.0, |r| r.vmg);
    assert!(r.vmg <= 0.0, "sailing straight upwind: {r:?}");
}
