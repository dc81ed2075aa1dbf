//! The calibration recovers powers it did not see: a table made by a campaign with known
//! powers, and a series with a known power law.

use std::io::Write as _;

use crate::common;
use sailbench_params::testing::assert_mentions;
use sailbench_params::ShippedFile;
use sailbench_scenarios::campaign::{parallel_map, sail_one};
use sailbench_scenarios::summary::{theta_key, Summary};
use sailbench_scenarios::Campaign;
use sailbench_studies::calibrate::{fit_series, fit_table, rewrite_electrical};
use sailbench_studies::report::Reference;

#[test]
fn the_table_fit_recovers_the_powers_a_campaign_was_sailed_with() {
    let dir = tempfile::tempdir().expect("tmp");
    let f = dir.path().join("s.toml");
    std::fs::write(&f, "name = \"cal\"\n[runs]\ntheta_deg = [40, 50]\nloops = 1\nseeds = [3]\n[outputs]\nseries = false\n").unwrap();
    let mut c = Campaign::load(&f).expect("scenario");
    // The "measurement": the same runs with powers the fit is not told.
    let (base, motor) = (2.75, 11.5);
    let mut truth = c.runs.to_vec();
    for r in &mut truth {
        r.setup.electrical.load.electronics_w = base;
        r.setup.electrical.load.motor_full_duty_w = motor;
    }
    let results: Vec<_> = parallel_map(&truth, 2, sail_one)
        .into_iter()
        .map(|r| r.expect("run").0)
        .collect();
    let s = Summary::of("truth", &results, &[], false);
    let th = |t: f64| &s.by_theta[&theta_key(t)];
    let text = format!(
        "heading_angle_deg = [40, 50]\ntotal_energy_5_loops_j = [{}, {}]\nenergy_per_loop_j = [{}, {}]\ntacking_energy_j = [{}, {}]\n",
        th(40.0).total_energy_j.mean, th(50.0).total_energy_j.mean,
        th(40.0).energy_per_loop_j.mean, th(50.0).energy_per_loop_j.mean,
        th(40.0).tacking_energy_j.mean, th(50.0).tacking_energy_j.mean,
    );
    let tf = dir.path().join("table.toml");
    std::fs::write(&tf, text).unwrap();
    let table = Reference::load(&tf).expect("table");
    // Start from other powers: the fit must not depend on them.
    c.runs.edit(|r| {
        r.setup.electrical.load.electronics_w = 9.0;
        r.setup.electrical.load.motor_full_duty_w = 1.0;
    });
    let fit = fit_table(&c, &table, &[], 2, &|_| {}).expect("fit");
    assert!(
        (fit.electronics_w - base).abs() < 0.02 * base,
        "base {} vs {base}",
        fit.electronics_w
    );
    assert!(
        (fit.motor_full_duty_w - motor).abs() < 0.03 * motor,
        "motor {} vs {motor}",
        fit.motor_full_duty_w
    );
    assert!(fit.rms_loop < 0.01 && fit.rms_tack < 0.02, "{fit:?}");
    assert_eq!(fit.residuals.len(), 2);
}

#[test]
fn the_series_fit_recovers_a_power_law_and_rejects_bad_rows() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = dir.path().join("series.csv");
    let mut f = std::fs::File::create(&p).unwrap();
    writeln!(f, "t_s,motor_left,motor_right,power_w").unwrap();
    for i in 0..400 {
        let duty = if i % 10 < 3 {
            0.2 + 0.1 * f64::from(i % 7)
        } else {
            0.0
        };
        let (l, r) = if i % 2 == 0 { (duty, 0.0) } else { (0.0, duty) };
        let noise = if i % 3 == 0 { 0.01 } else { -0.005 };
        let power = 3.4 + 9.0 * (l.powf(1.5) + r.powf(1.5)) + noise;
        writeln!(f, "{},{l},{r},{power}", f64::from(i) * 0.1).unwrap();
    }
    drop(f);
    let fit = fit_series(&p, 1.5).expect("fit");
    assert!(
        (fit.electronics_w - 3.4).abs() < 0.01 && (fit.motor_full_duty_w - 9.0).abs() < 0.05,
        "{fit:?}"
    );
    assert_eq!(fit.samples, 400);
    std::fs::write(
        &p,
        "t_s,motor_left,motor_right,power_w\n0,0,0,3.1\n1,0.5,0,abc\n",
    )
    .unwrap();
    let e = fit_series(&p, 1.5).expect_err("bad row").to_string();
    assert_mentions(&e, &["series.csv", "row 3", "power_w", "abc"]);
    std::fs::write(&p, "t,power\n0,1\n").unwrap();
    let e = fit_series(&p, 1.5).expect_err("no columns").to_string();
    assert!(e.contains("motor_left"), "{e}");
}

#[test]
fn the_shipped_electrical_file_is_the_calibrations_output() {
    // The two powers in the shipped file are what `sailbench calibrate` wrote: the file says
    // so, and rewriting it with its own values changes nothing but the note.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap();
    let text =
        std::fs::read_to_string(root.join("services/sensors/params/electrical.toml")).unwrap();
    let first = text.lines().next().unwrap_or("");
    assert!(
        first.starts_with("# calibrated: `sailbench calibrate --table"),
        "{first}"
    );
    let p = sailbench_sensors::ElectricalParams::shipped();
    let entries = sailbench_params::provenance::entries(&text, "electrical.toml").unwrap();
    let source = |key: &str| {
        let a = &entries.iter().find(|e| e.key == key).expect(key).annotation;
        assert_eq!(
            a.kind,
            sailbench_params::provenance::SourceKind::Fitted,
            "{a:?}"
        );
        a.detail.clone()
    };
    let detail = source("load.electronics_w");
    assert_eq!(source("load.motor_full_duty_w"), detail);
    let again = rewrite_electrical(
        &text,
        p.load.electronics_w,
        p.load.motor_full_duty_w,
        "x",
        &detail,
    )
    .unwrap();
    let strip = |t: &str| {
        t.lines()
            .skip(1)
            .map(str::trim_end)
            .collect::<Vec<_>>()
            .join("\n")
    };
    let norm = |t: &str| strip(t).split_whitespace().collect::<Vec<_>>().join(" ");
    assert_eq!(norm(&again), norm(&text));
    // The command the values name reads the table shipped in the repository, so anyone with
    // a clone can run it again.
    for (what, line) in [("note", first), ("source", detail.as_str())] {
        let table = line
            .split("--table ")
            .nth(1)
            .and_then(|rest| rest.split([' ', '`']).next())
            .unwrap_or_else(|| panic!("the {what} names no --table: {line}"));
        assert_eq!(
            table, "scenarios/reference/paper-table1.toml",
            "the {what} names a table outside the repository: {line}"
        );
        assert!(root.join(table).is_file(), "{table}");
    }
}

#[test]
fn a_named_physics_parameter_is_fitted_within_its_bounds() {
    use sailbench_studies::calibrate::FreeParam;
    let dir = tempfile::tempdir().expect("tmp");
    let scenario = "name = \"fit\"\n[runs]\ntheta_deg = [40, 50]\nloops = 1\nseeds = [2]\n[outputs]\nseries = false\nrecord = false\n";
    let f = common::write(dir.path(), "s.toml", scenario);
    let c = Campaign::load(&f).expect("scenario");
    let table = "heading_angle_deg = [40, 50]\ntotal_energy_5_loops_j = [1200, 1400]\nenergy_per_loop_j = [240, 280]\ntacking_energy_j = [12, 15]\n";
    let tf = common::write(dir.path(), "table.toml", table);
    let table = Reference::load(&tf).expect("table");
    let free: FreeParam = "boat.hull.yaw_linear_n_m_s=0.015:0.03".parse().unwrap();
    let evals = std::sync::atomic::AtomicUsize::new(0);
    let fit = fit_table(&c, &table, &[free], 2, &|_| {
        evals.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .expect("fit");
    let (key, v) = &fit.physics[0];
    assert_eq!(key, "boat.hull.yaw_linear_n_m_s");
    assert!((0.015..=0.03).contains(v), "{v}");
    // The boat file written with the fitted value says where the value came from.
    let source = sailbench_studies::calibrate::table_provenance("sailbench calibrate ...", &c);
    assert_eq!(
        source,
        "`sailbench calibrate ...` on fit (theta 40, 50 deg; seeds 2; wind 1.3 m/s; 1 loops) \
         against the table's energy per loop and per tack"
    );
    let boat = sailbench_studies::calibrate::rewrite_physics(
        sailbench_physics::params::BOAT_TOML,
        "boat",
        &fit.physics,
        &source,
    )
    .unwrap();
    let e = sailbench_params::provenance::entries(&boat, "boat.toml").unwrap();
    let yaw = e.iter().find(|e| e.key == "hull.yaw_linear_n_m_s").unwrap();
    assert_eq!(yaw.number, Some((v * 1e6).round() / 1e6));
    assert_eq!(
        yaw.annotation.kind,
        sailbench_params::provenance::SourceKind::Fitted
    );
    assert_eq!(yaw.annotation.detail, source);
    assert_eq!(yaw.annotation.unit, "N*m/(rad/s)");
    assert!(
        evals.into_inner() >= 10,
        "the search evaluates the objective"
    );
    let bad: FreeParam = "boat.hull.no_such_key=0:1".parse().unwrap();
    let e = fit_table(&c, &table, &[bad], 2, &|_| {})
        .expect_err("unknown key")
        .to_string();
    assert!(e.contains("no_such_key"), "{e}");
}
