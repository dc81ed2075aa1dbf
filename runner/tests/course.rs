//! The fully emulated bench sails the paper's course: every service on the bus, emulated
//! sensors with their noise, the boat services and the course controller.

use sailbench_rigs::{EmulationSetup, RunRecord};
use sailbench_runner::sail;

fn setup(theta: f64, seed: u64) -> EmulationSetup {
    EmulationSetup::generated(theta, seed).expect("generated map")
}

fn run(theta: f64, seed: u64) -> RunRecord {
    sail(&setup(theta, seed), 5, 900.0).expect("run")
}

#[test]
fn five_loops_at_every_paper_angle_without_touching_a_wall() {
    for theta in [35.0, 45.0, 55.0] {
        let r = run(theta, 11);
        assert!(
            r.finished,
            "theta {theta}: {} loops in {} s",
            r.loops.len(),
            r.sim_s
        );
        assert_eq!(r.left_pool, 0, "theta {theta} touched a wall");
        for l in &r.loops {
            assert!((40.0..90.0).contains(&l.time_s), "theta {theta}: {l:?}");
            assert!(l.tacks >= 2, "theta {theta}: {l:?}");
            assert!(l.energy_j > 0.0);
        }
        let sum: f64 = r.loops.iter().map(|l| l.energy_j).sum();
        assert!((sum - r.total_energy_j).abs() < 1e-9);
        assert!(r.tacking_energy_per_tack_j > 0.0);
    }
}

#[test]
fn same_seed_same_run_other_seed_other_run() {
    let a = run(40.0, 5);
    let b = run(40.0, 5);
    assert_eq!(a, b);
    let c = run(40.0, 6);
    assert_ne!(a.total_energy_j.to_bits(), c.total_energy_j.to_bits());
}

#[test]
fn the_course_sails_with_the_devices_behind_the_hardware_traits() {
    // The Pi's device service over the emulated twins of the real drivers replaces the
    // actuator, compass and power-module emulators.
    let layout = sailbench_rigs::Layout::resolve("hal-emulated").expect("shipped rig");
    let r = sailbench_runner::sail_run(
        &layout,
        &setup(40.0, 2),
        &sailbench_rigs::RunPlan::new(2, 400.0),
        &mut sailbench_runner::RunEnv::default(),
    )
    .expect("run")
    .record;
    assert!(r.finished, "{} loops in {} s", r.loops.len(), r.sim_s);
    assert_eq!(r.left_pool, 0);
    for l in &r.loops {
        assert!((40.0..90.0).contains(&l.time_s), "{l:?}");
        assert!(l.energy_j > 100.0, "{l:?}");
    }
    assert!(r.tacking_energy_per_tack_j > 0.0);
}
