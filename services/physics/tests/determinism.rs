//! Same seed, same scene -> bit-identical trajectories (rapier-style).

use crate::common;

use sailbench_physics::{Controls, Params, World};

/// Every state component of every step of a 60 s run, as bits.
fn trajectory(seed: u64) -> Vec<[u64; 6]> {
    let params = Params::paper_defaults();
    let dt = params.env.sim.dt_s;
    let mut world = World::new(params, seed);
    let mut hold = common::HeadingHold::new(45.0);
    let steps = (60.0 / dt).round() as usize;
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * dt;
        if t >= 30.0 {
            hold.setpoint_deg = -45.0;
        }
        let c = Controls {
            rudder_deg: hold.rudder(world.state(), dt),
            sail_deg: if t < 30.0 { 12.5 } else { -12.5 },
            motor_left: 0.0,
            motor_right: if (30.0..33.0).contains(&t) { 1.0 } else { 0.0 },
        };
        let s = world.step(&c).state;
        out.push([
            s.x.to_bits(),
            s.y.to_bits(),
            s.heading_rad.to_bits(),
            s.u.to_bits(),
            s.v.to_bits(),
            s.r.to_bits(),
        ]);
    }
    out
}

#[test]
fn same_seed_gives_bit_identical_60_s_trajectories() {
    let a = trajectory(11);
    let b = trajectory(11);
    assert_eq!(a.len(), b.len());
    for (k, (sa, sb)) in a.iter().zip(&b).enumerate() {
        assert_eq!(sa, sb, "trajectories diverge at step {k}");
    }
}

#[test]
fn different_seed_gives_a_different_trajectory() {
    assert_ne!(
        trajectory(11),
        trajectory(12),
        "the seed must drive the gusts"
    );
}
