//! Writes the forward-force map of the default boat at the reference
//! condition of `params/pool.toml` ([force_map]) in the CSV format of the
//! top-level `CONVENTIONS.md`, then reads it back and prints the best trim per
//! heading.
//!
//! `cargo run --example force_map -- [OUT.csv]`

use sailbench_physics::force_map::{generate, read_csv};
use sailbench_physics::{Params, Tack};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "force_map.csv".to_owned());
    let params = Params::paper_defaults();
    let m = &params.env.force_map;
    let map = generate(&params);
    let comment = format!(
        "sailbench-physics forward-force map, eq. (3)-(4) of the paper\n\
         reference: true wind {} m/s, boat speed {} m/s straight ahead, no gusts",
        m.wind_speed_m_s, m.boat_speed_m_s
    );
    map.write_csv_file(std::path::Path::new(&out), &comment)?;
    let back = read_csv(&std::fs::read_to_string(&out)?)?;
    println!("wrote {out}");
    println!("theta  right: phi sail F(N)        left: phi sail F(N)");
    for theta in [
        30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0, 90.0, 120.0, 150.0, 180.0,
    ] {
        let r = back.right.best(Tack::Right, theta).ok_or("empty row")?;
        let l = back.left.best(Tack::Left, theta).ok_or("empty row")?;
        println!(
            "{theta:5.0}  {:5.0} {:5.0} {:7.4}    {:5.0} {:5.0} {:7.4}",
            r.phi_deg, r.sail_angle_deg, r.f_forward_n, l.phi_deg, l.sail_angle_deg, l.f_forward_n
        );
    }
    Ok(())
}
