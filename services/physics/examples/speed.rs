//! Runs `REPEATS` x 300 s of simulated sailing (physics, sensor quantities
//! and the emulated force sensor) at the default dt and prints the number of
//! steps and sim seconds. It reads no clock: `scripts/speed.sh` times it from the
//! outside and prints steps/s and the real-time factor.
//!
//! `cargo run --release --example speed -- [REPEATS]`

use sailbench_physics::{Controls, ForceSensor, Params, World};

fn main() {
    let repeats: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(20);
    let params = Params::paper_defaults();
    let dt = params.env.sim.dt_s;
    let steps_per_run = (300.0 / dt).round() as u64;
    let mut checksum = 0.0;
    let mut contacts = 0u64;
    for seed in 0..repeats {
        let mut world = World::new(params, seed);
        let mut sensor = ForceSensor::new(&params.boat.force_sensor, seed);
        for k in 0..steps_per_run {
            // A cheap varying command so nothing is constant-folded.
            let phase = (k % 2000) as f64 / 2000.0;
            let c = Controls {
                rudder_deg: 20.0 * (phase - 0.5),
                sail_deg: 50.0,
                motor_left: if phase < 0.1 { 1.0 } else { 0.0 },
                motor_right: 0.0,
            };
            let r = world.step(&c);
            let (fx, fy) = sensor.measure(r.sensors.sail_fx_n, r.sensors.sail_fy_n);
            checksum += fx + fy + r.sensors.speed_over_ground_m_s;
            contacts += u64::from(r.wall_contact.is_some());
        }
    }
    let steps = repeats * steps_per_run;
    println!(
        "steps={steps} sim_s={:.0} dt_s={dt} wall_contact_steps={contacts} checksum={checksum:.6}",
        steps as f64 * dt
    );
}
