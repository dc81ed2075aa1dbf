//! `optimize` on the emulated bench against the grid `campaign` sails on the same seeds, in
//! the same test (no energy value is written here: a change of a model parameter moves
//! both alike).

use std::path::{Path, PathBuf};

use sailbench_scenarios::campaign::{self, Options};
use sailbench_scenarios::summary::Summary;
use sailbench_scenarios::Campaign;
use sailbench_studies::optimize::{optimize, Request, StopReason};

/// A small campaign: few seeds and one loop, no series or recording (they change nothing
/// the search reads).
fn scenario(dir: &Path, name: &str, runs: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    let body = format!(
        "name = \"{name}\"\n[runs]\n{runs}\nloops = 1\nseeds = [1, 2, 3]\n\
         [outputs]\nseries = false\nrecord = false\n"
    );
    std::fs::write(&p, body).expect("write scenario");
    p
}

fn request(file: PathBuf, out: PathBuf) -> Request {
    Request {
        file,
        rig: None,
        out,
        campaign: Options {
            jobs: 2,
            ..Options::default()
        },
        theta_step: 1.0,
        duty_step: 0.05,
        first_seeds: 2,
        max_runs: None,
        tolerance_deg: None,
        duty_tolerance: None,
    }
}

fn grid(file: &Path, out: &Path) -> (Summary, usize) {
    let c = Campaign::load(file).expect("grid scenario");
    let o = campaign::run(
        &c,
        out,
        Options {
            jobs: 2,
            ..Options::default()
        },
    )
    .expect("grid campaign");
    assert!(o.errors.is_empty(), "{:?}", o.errors);
    (o.summary, c.runs.len())
}

/// The key of `by` with the lowest mean energy per loop.
fn lowest<'a>(
    by: impl Iterator<Item = (&'a String, &'a sailbench_scenarios::summary::ThetaSummary)>,
) -> (String, f64) {
    by.filter(|(_, s)| s.energy_per_loop_j.n > 0)
        .map(|(k, s)| (k.clone(), s.energy_per_loop_j.mean))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("a point with energy")
}

#[test]
fn optimize_finds_the_grids_theta_minimum_in_a_third_of_its_runs_and_resumes() {
    let tmp = tempfile::tempdir().expect("tmp");
    let thetas: Vec<String> = (32..=52).map(|t| t.to_string()).collect();
    let g = scenario(
        tmp.path(),
        "grid",
        &format!("theta_deg = [{}]", thetas.join(", ")),
    );
    let t0 = std::time::Instant::now();
    let (summary, grid_runs) = grid(&g, &tmp.path().join("grid"));
    let grid_wall = t0.elapsed().as_secs_f64();
    let (want, want_e) = lowest(summary.by_theta.iter());

    let s = scenario(tmp.path(), "search", "theta_deg = [32, 52]");
    let out = tmp.path().join("search");
    let mut lines = Vec::new();
    let r = optimize(&request(s.clone(), out.clone()), &[], &mut |l: &str| {
        lines.push(l.to_string())
    })
    .expect("optimize")
    .remove(0);
    let o = &r.outcome;
    // For BENCHMARKS.md (printed, never asserted).
    eprintln!(
        "grid: {grid_runs} runs in {grid_wall:.2} s; search: {} runs in {:.2} s, stop {:?}",
        o.runs,
        t0.elapsed().as_secs_f64() - grid_wall,
        o.stop
    );
    let best = o.best.expect("an optimum");
    assert_eq!(o.grid_runs, grid_runs);
    assert_eq!(
        best.theta_deg.to_string(),
        want,
        "grid minimum {want} ({want_e:.1} J); search: {lines:#?}\n{o:#?}"
    );
    // The same seeds give the same runs: the optimum's energy is the grid's.
    assert!((best.energy_j - want_e).abs() < 1e-9 * want_e);
    assert!(
        o.runs * 3 <= grid_runs,
        "{} runs, more than a third of the grid's {grid_runs}: {lines:#?}",
        o.runs
    );
    assert_eq!(o.stop, StopReason::Converged, "{lines:#?}");
    assert!(o.theta_interval.0 <= best.theta_deg && best.theta_deg <= o.theta_interval.1);
    assert!(best.energy_ci_j.0 <= best.energy_j && best.energy_j <= best.energy_ci_j.1);
    for f in [
        "optimize.json",
        "optimize.md",
        "optimize.svg",
        "optimize.png",
        "summary.json",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // The directory is a campaign's: the report reads it.
    let (meta, results, _) = sailbench_studies::report::load_dir(&out).expect("campaign dir");
    assert_eq!((meta.runs.len(), results.len()), (o.runs, o.runs));

    // Again into the same directory: every run is read back, none sailed, same answer.
    let again = optimize(&request(s, out), &[], &mut |_| {})
        .expect("resume")
        .remove(0);
    assert_eq!((again.sailed, again.kept), (0, o.runs));
    assert_eq!(again.outcome.best, o.best);
}

#[test]
fn a_search_over_theta_and_duty_does_no_worse_than_the_papers_best_point() {
    let tmp = tempfile::tempdir().expect("tmp");
    // The paper's best point, theta 40 at the controller's duty, on the same seeds.
    let paper = scenario(tmp.path(), "paper", "theta_deg = [40]");
    let (summary, _) = grid(&paper, &tmp.path().join("paper"));
    let (_, paper_e) = lowest(summary.by_theta.iter());

    let s = scenario(
        tmp.path(),
        "search2d",
        "theta_deg = [34, 50]\nmotor_duty = [0.3, 1.0]",
    );
    let mut req = request(s, tmp.path().join("search2d"));
    req.duty_step = 0.1;
    let mut lines = Vec::new();
    let r = optimize(&req, &[], &mut |l: &str| lines.push(l.to_string()))
        .expect("optimize")
        .remove(0);
    let o = &r.outcome;
    let best = o.best.expect("an optimum");
    assert!(best.motor_duty.is_some());
    assert!(
        best.energy_j <= paper_e,
        "search optimum {best:?} above the paper's point {paper_e:.1} J: {lines:#?}"
    );
    assert!(o.runs < o.grid_runs / 2, "{} of {}", o.runs, o.grid_runs);
}

#[test]
fn searches_at_several_gust_strengths_sail_different_winds_and_report_how_the_optimum_moves() {
    let tmp = tempfile::tempdir().expect("tmp");
    let s = scenario(tmp.path(), "gusts", "theta_deg = [34, 46]");
    let out = tmp.path().join("gusts");
    let mut req = request(s, out.clone());
    req.max_runs = Some(12);
    let reports = optimize(&req, &[0.0, 3.0], &mut |_| {}).expect("optimize");
    assert_eq!(reports.len(), 2);
    let (calm, gusty) = (&reports[0], &reports[1]);
    assert_eq!((calm.gust_scale, gusty.gust_scale), (0.0, 3.0));
    assert_eq!(calm.gust_sigma, (0.0, 0.0));
    assert!(gusty.gust_sigma.0 > 0.0 && gusty.gust_sigma.1 > 0.0);
    for r in &reports {
        assert_eq!(r.dir, out.join(format!("gusts-x{}", r.gust_scale)));
        assert!(r.dir.join("optimize.json").is_file());
        assert!(r.outcome.best.is_some());
    }
    // The same point on the same seed sails another wind under other gusts.
    let energy = |r: &sailbench_studies::optimize::Report, theta: f64| {
        r.outcome
            .samples
            .iter()
            .find(|s| s.theta_deg == theta)
            .and_then(|s| s.energies_j.first().and_then(|e| e.1))
    };
    // theta 40 is a first point of both searches (the middle of 34-46).
    let (a, b) = (energy(calm, 40.0), energy(gusty, 40.0));
    assert!(a.is_some() && b.is_some() && a != b, "{a:?} {b:?}");
    let md = std::fs::read_to_string(out.join("robustness.md")).expect("robustness.md");
    for r in &reports {
        let best = r.outcome.best.expect("best");
        let row = format!("| x{} | {:.3} |", r.gust_scale, r.gust_sigma.0);
        let line = md.lines().find(|l| l.starts_with(&row)).expect(&row);
        assert!(line.contains(&format!("| {} |", best.theta_deg)), "{line}");
    }
    for f in ["robustness.svg", "robustness.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
}
