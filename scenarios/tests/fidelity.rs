//! The emulated paper campaign against the paper's Table I (../shared/reference): the model
//! never reads that table; this test only compares with it.

use std::path::Path;

use sailbench_scenarios::campaign::{parallel_map, sail_one};
use sailbench_scenarios::report::Reference;
use sailbench_scenarios::summary::{theta_key, Summary};
use sailbench_scenarios::Campaign;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("repo root")
}

#[test]
fn the_emulated_theta_sweep_reproduces_table_one() {
    let reference = Reference::load(&root().join("scenarios/reference/paper-table1.toml"))
        .expect("the paper's table shipped in scenarios/reference");
    let mut c = Campaign::load(&root().join("scenarios/paper-theta-sweep.toml")).expect("scenario");
    assert!(c.scenario.seeds().len() >= 8, "at least 8 seeds");
    c.runs.edit(|r| r.plan.report.series_every_steps = None);
    let results: Vec<_> = parallel_map(&c.runs.to_vec(), 2, sail_one)
        .into_iter()
        .map(|r| r.expect("run").0)
        .collect();
    let s = Summary::of("fidelity", &results, &[], false);

    let mut rel_sq = 0.0;
    let mut lines = Vec::new();
    let mut e = Vec::new();
    let mut tack = Vec::new();
    let mut stall = Vec::new();
    for (i, theta) in reference.heading_angle_deg.iter().enumerate() {
        let th = &s.by_theta[&theta_key(*theta)];
        let (pl, pt) = (
            reference.energy_per_loop_j[i],
            reference.tacking_energy_j[i],
        );
        let dl = (th.energy_per_loop_j.mean - pl) / pl;
        let dt = (th.tacking_energy_j.mean - pt) / pt;
        rel_sq += dl * dl;
        lines.push(format!(
            "theta {theta}: J/loop {:.1} (paper {pl}, {:+.1} %), tack J {:.2} (paper {pt}, {:+.1} %), \
             tacks/loop {} (paper {}), loop {:.1} s, stall {:.2} s, walls {}, finished {}/{}",
            th.energy_per_loop_j.mean,
            100.0 * dl,
            th.tacking_energy_j.mean,
            100.0 * dt,
            th.tacks_per_loop_mode,
            reference.tacks_per_loop.get(i).copied().unwrap_or(f64::NAN),
            th.loop_time_s.mean,
            th.stall_time_s.mean,
            th.left_pool,
            th.finished,
            th.runs
        ));
        e.push(th.energy_per_loop_j.mean);
        tack.push(th.tacking_energy_j.mean);
        stall.push(th.stall_time_s.mean);
    }
    let report = lines.join("\n");
    println!("{report}");
    let rms = (rel_sq / e.len() as f64).sqrt();
    println!("rms of energy per loop: {:.2} %", 100.0 * rms);
    let argmin = reference.heading_angle_deg[e
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, _)| i)
        .unwrap()];
    println!(
        "argmin of energy per loop: {argmin} deg (paper: 40); E35 > E40: {}",
        e[0] > e[1]
    );

    for (i, theta) in reference.heading_angle_deg.iter().enumerate() {
        let th = &s.by_theta[&theta_key(*theta)];
        let pl = reference.energy_per_loop_j[i];
        let pt = reference.tacking_energy_j[i];
        assert!(
            (th.energy_per_loop_j.mean - pl).abs() <= 0.10 * pl,
            "energy per loop off by more than 10 %:\n{report}"
        );
        assert!(
            (th.tacking_energy_j.mean - pt).abs() <= 0.10 * pt,
            "tacking energy off by more than 10 %:\n{report}"
        );
        if let Some(paper_tacks) = reference.tacks_per_loop.get(i) {
            assert!(
                (f64::from(th.tacks_per_loop_mode) - paper_tacks).abs() <= 1.0,
                "tacks per loop:\n{report}"
            );
        }
        assert!(
            th.loop_time_s.mean >= 50.0 && th.loop_time_s.mean <= 75.0,
            "loop time:\n{report}"
        );
        assert_eq!(th.left_pool, 0, "a run left the pool:\n{report}");
        assert_eq!(th.finished, th.runs, "every run sails its loops:\n{report}");
    }
    assert!(
        rms <= 0.06,
        "rms {rms} of energy per loop above 6 %:\n{report}"
    );
    assert!(
        tack.windows(2).all(|w| w[1] > w[0]),
        "tacking energy must rise with theta:\n{report}"
    );
    assert!(
        e[1] <= e[2].min(e[3]).min(e[4]),
        "E(40) must not exceed E(45..55):\n{report}"
    );
    assert!(
        stall[0] > stall[1],
        "35 deg must stall more than 40 deg:\n{report}"
    );
}
