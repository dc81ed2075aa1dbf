//! `sailbench bench physics`: steps per second of the physics with the emulated sensors,
//! against the physics alone measured in the same run.

use std::io::Write;
use std::time::Instant;

use serde_json::json;

use sailbench_params::ShippedFile;

/// `sailbench bench physics`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct PhysicsBench {
    /// Print one JSON object.
    #[cfg_attr(feature = "clap", arg(long))]
    pub json: bool,
    /// Simulated seconds per measurement.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 300.0))]
    pub sim_s: f64,
    /// Measurements (the best is kept, against the noise of a shared machine).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 5))]
    pub repeats: u32,
}

/// One timed run of `sim_s` simulated seconds; with `sensors` the compass, STAr cameras and
/// power module are stepped too. Returns (steps, wall seconds).
fn physics_run(sim_s: f64, sensors: bool) -> (u64, f64) {
    use sailbench_physics::{BoatState, Controls, Params, World};
    use sailbench_sensors::{
        Compass, ElectricalLoad, ElectricalParams, PowerModule, SensorsParams, StarEmulator,
        StarParams,
    };
    let params = Params::paper_defaults();
    let dt = params.env.sim.dt_s;
    let steps = (sim_s / dt).round() as u64;
    let mut world = World::with_state(params, 1, BoatState::at_rest(2.0, 2.0, 90.0));
    let sp = SensorsParams::shipped();
    let mut compass = Compass::new(sp.compass, 2);
    let mut star = StarEmulator::new(StarParams::shipped(), 3);
    let mut power = PowerModule::new(&ElectricalParams::shipped(), 4);
    let mut sink = 0.0f64;
    let (mut fixes, mut readings) = (Vec::new(), Vec::new());
    let start = Instant::now();
    for k in 0..steps {
        // A slow weave keeps the boat moving through the pool and the sail working.
        let phase = k as f64 * dt * 0.3;
        let controls = Controls {
            rudder_deg: 10.0 * phase.sin(),
            sail_deg: 40.0,
            motor_left: if k % 500 < 50 { 0.6 } else { 0.0 },
            motor_right: 0.0,
        };
        let rep = world.step(&controls);
        sink += rep.state.x;
        if sensors {
            let now = (k as f64 * dt * 1e9) as u64;
            sink += compass.step(now, rep.state.heading_deg());
            let (x, y) = (rep.state.x.clamp(0.0, 8.0), rep.state.y.clamp(0.0, 12.0));
            star.step_into(now, x, y, &mut fixes);
            for f in &fixes {
                sink += f.x_m;
            }
            let load = ElectricalLoad {
                motor_left_duty: controls.motor_left,
                ..ElectricalLoad::default()
            };
            power.step_into(now, &load, &mut readings);
            for r in &readings {
                sink += r.power_w;
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    std::hint::black_box(sink);
    (steps, wall)
}

/// Measures and writes the figures (one JSON object with `json`) to `out`.
pub fn physics_bench(a: &PhysicsBench, out: &mut dyn Write) -> anyhow::Result<()> {
    let best = |sensors: bool| {
        (0..a.repeats.max(1))
            .map(|_| physics_run(a.sim_s, sensors))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .unwrap_or((0, f64::NAN))
    };
    let (steps, wall_base) = best(false);
    let (_, wall) = best(true);
    let steps_per_s = steps as f64 / wall;
    let rtf = a.sim_s / wall;
    let base_rtf = a.sim_s / wall_base;
    if a.json {
        writeln!(
            out,
            "{}",
            json!({
                "steps_per_s": steps_per_s.round(),
                "real_time_factor": rtf.round(),
                "physics_only_real_time_factor": base_rtf.round(),
                "sensors_cost_ratio": (wall / wall_base * 1000.0).round() / 1000.0,
                "sim_s": a.sim_s,
                "steps": steps,
            })
        )?;
        return Ok(());
    }
    writeln!(
            out,
        "physics + sensors: {steps} steps ({:.0} s sim) in {:.4} s: {:.0} steps/s, {:.0}x real time",
        a.sim_s, wall, steps_per_s, rtf
    )?;
    writeln!(
        out,
        "physics alone (baseline, same run): {:.0}x real time; sensors cost {:.2}x",
        base_rtf,
        wall / wall_base
    )?;
    Ok(())
}
