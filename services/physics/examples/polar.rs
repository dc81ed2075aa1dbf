//! Prints the boat's polar in open water: for each heading off the wind the
//! best sail angle (by velocity made good upwind, or by speed off the wind),
//! the steady surge speed, VMG and leeway.
//!
//! `cargo run --release --example polar`

#[path = "../tests/common/mod.rs"]
mod common;
use sailbench_params::ParamsFile;

fn main() {
    let mut p = common::open_water(std::env::var("POLAR_GUSTS").is_ok());
    // Tuning aid: POLAR_DIR=<dir with boat.toml> uses that boat instead.
    if let Ok(v) = std::env::var("POLAR_DIR_SIGMA") {
        p.env.wind.gust_direction_sigma_deg = v.parse().unwrap_or(0.0);
    }
    if let Ok(v) = std::env::var("POLAR_SPEED_SIGMA") {
        p.env.wind.gust_speed_sigma_m_s = v.parse().unwrap_or(0.0);
    }
    if let Ok(dir) = std::env::var("POLAR_DIR") {
        let path = std::path::Path::new(&dir).join("boat.toml");
        match sailbench_physics::BoatParams::load(&path) {
            Ok(b) => p.boat = b,
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(2);
            }
        }
    }
    let compact = std::env::var("POLAR_COMPACT").is_ok();
    let thetas: &[f64] = if compact {
        &[35.0, 40.0, 45.0, 50.0, 55.0, 60.0, 90.0]
    } else {
        &[
            30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0, 70.0, 90.0, 120.0, 150.0,
        ]
    };
    if compact {
        let mut line = String::new();
        for &theta in thetas {
            let run = if theta < 80.0 {
                common::best_trim(&p, theta, 0.3, 60.0, 30.0, |r| r.vmg)
            } else {
                common::best_trim(&p, theta, 0.3, 60.0, 30.0, |r| r.mean_u)
            };
            let v = if theta < 80.0 { run.vmg } else { run.mean_u };
            line.push_str(&format!("{theta:.0}:{v:.3}/{:.2} ", run.mean_u));
        }
        println!("{line}");
        return;
    }
    println!("theta  sail   u     vmg    leeway  herr  min_u");
    for &theta in thetas {
        let run = if theta < 80.0 {
            common::best_trim(&p, theta, 0.3, 60.0, 30.0, |r| r.vmg)
        } else {
            common::best_trim(&p, theta, 0.3, 60.0, 30.0, |r| r.mean_u)
        };
        println!(
            "{theta:5.0} {:6.1} {:5.3} {:6.3} {:7.2} {:5.2} {:6.3}",
            run.sail_deg,
            run.mean_u,
            run.vmg,
            run.mean_leeway_deg,
            run.mean_abs_heading_err_deg,
            run.min_u
        );
    }
}
