//! The calibrated model on runs its fit never saw. `sailbench calibrate` fitted the two
//! electrical powers on the paper campaign (the seeds and wind its annotation in
//! electrical.toml names); here the shipped model sails other seeds at that wind, and the
//! whole fan band of the paper (1.2 and 1.4 m/s), and is held to the paper's Table I:
//! - unseen seeds: energy per loop within 5 % at every angle, 40 deg cheapest;
//! - each wind of the band: 40 deg cheapest, 35 dearer than 40, rising from 40 to 55.
//! - each angle left out of the fit (the powers fitted on the other four): its energy per
//!   loop predicted within 5 %.

use crate::common;

use common::{reference, root, sail};
use sailbench_params::provenance::{entries, SourceKind};
use sailbench_scenarios::Campaign;
use sailbench_studies::fidelity::{self, argmin, energies, order_failures, table_best, Residuals};

/// The seeds and the wind the shipped powers were fitted on, from their annotation.
fn fitted_on() -> (Vec<u64>, String) {
    let text = std::fs::read_to_string(root().join("services/sensors/params/electrical.toml"))
        .expect("electrical.toml");
    let e = entries(&text, "electrical.toml").expect("annotated");
    let fit = e
        .iter()
        .find(|e| e.key == "load.electronics_w")
        .expect("electronics_w");
    assert_eq!(
        fit.annotation.kind,
        SourceKind::Fitted,
        "{:?}",
        fit.annotation
    );
    let d = &fit.annotation.detail;
    let field = |name: &str| {
        d.split(name)
            .nth(1)
            .and_then(|s| s.split(';').next())
            .unwrap_or_else(|| panic!("no `{name}` in {d}"))
            .trim()
            .to_owned()
    };
    let seeds = field("seeds ");
    let seeds = match seeds.split_once('-') {
        Some((a, b)) => (a.parse().expect("seed")..=b.parse().expect("seed")).collect(),
        None => seeds
            .split(',')
            .map(|s| s.trim().parse().expect("seed"))
            .collect(),
    };
    (seeds, field("wind "))
}

#[test]
fn the_calibrated_model_holds_on_runs_the_fit_never_saw() {
    let reference = reference();
    let best = table_best(&reference).expect("table");
    let (fit_seeds, fit_wind) = fitted_on();
    let mut failures = Vec::new();

    let (c, results) = sail("scenarios/holdout-seeds.toml");
    let unseen = c.scenario.seeds();
    assert!(
        unseen.iter().all(|s| !fit_seeds.contains(s)),
        "seeds {unseen:?} must be unseen by the fit (seeds {fit_seeds:?})"
    );
    let per_wind = fidelity::by_wind(&results, &reference);
    assert_eq!(per_wind.len(), 1, "one wind");
    assert_eq!(format!("{} m/s", per_wind[0].0), fit_wind, "the fit's wind");
    let rows = &per_wind[0].1;
    let report = format!("unseen seeds {unseen:?}:\n{}", fidelity::text(rows));
    println!("{report}");
    for r in rows {
        if r.loop_residual().abs() > 0.05 {
            failures.push(format!(
                "unseen seeds: energy per loop at {} deg off by {:+.1} %",
                r.theta_deg,
                100.0 * r.loop_residual()
            ));
        }
    }
    if argmin(&energies(rows)) != Some(best) {
        failures.push(format!(
            "unseen seeds: argmin {:?}",
            argmin(&energies(rows))
        ));
    }

    let (_, results) = sail("scenarios/fan-band.toml");
    let per_wind = fidelity::by_wind(&results, &reference);
    let winds: Vec<f64> = per_wind.iter().map(|w| w.0).collect();
    assert_eq!(winds, [1.2, 1.4], "the paper's fan band, Section IV");
    let mut band = String::new();
    for (wind, rows) in &per_wind {
        band.push_str(&format!("wind {wind} m/s:\n{}", fidelity::text(rows)));
        for f in order_failures(&energies(rows), best) {
            failures.push(format!("wind {wind} m/s: {f}"));
        }
    }
    println!("{band}");
    assert!(failures.is_empty(), "{failures:#?}\n{report}\n{band}");
}

#[test]
fn each_angle_left_out_of_the_fit_is_predicted_within_five_percent() {
    // The two powers fitted on four angles of the paper campaign predict the fifth's energy
    // per loop (the leave-one-theta-out check), at every angle.
    let reference = reference();
    let mut c = Campaign::load(&root().join("scenarios/paper-theta-sweep.toml")).expect("scenario");
    c.runs.edit(|r| r.plan.report.series_every_steps = None);
    let fit =
        sailbench_studies::calibrate::fit_table(&c, &reference, &[], 2, &|_| {}).expect("fit");
    assert_eq!(fit.leave_one_out.len(), reference.heading_angle_deg.len());
    let off: Vec<String> = fit
        .leave_one_out
        .iter()
        .filter(|r| r.loop_residual().abs() > 0.05)
        .map(|r| format!("{r:?}"))
        .collect();
    assert!(
        off.is_empty(),
        "left out and off by more than 5 %: {off:#?}"
    );
}
