//! What the campaign tests of this crate share: the repo root, the paper's table, and sailing
//! a shipped scenario on 2 threads without series.

#![allow(dead_code)] // each test file uses its own part

use std::path::{Path, PathBuf};

use sailbench_scenarios::campaign::{parallel_map, sail_one};
use sailbench_scenarios::fidelity::Row;
use sailbench_scenarios::report::Reference;
use sailbench_scenarios::summary::RunResult;
use sailbench_scenarios::Campaign;

pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("repo root")
}

/// The paper's Table I as shipped in scenarios/reference.
pub fn reference() -> Reference {
    Reference::load(&root().join("scenarios/reference/paper-table1.toml"))
        .expect("the paper's table shipped in scenarios/reference")
}

/// Loads `file` (relative to the repo root) and sails every run of it.
pub fn sail(file: &str) -> (Campaign, Vec<RunResult>) {
    let mut c = Campaign::load(&root().join(file)).expect("scenario");
    c.runs.edit(|r| r.plan.report.series_every_steps = None);
    let results = parallel_map(&c.runs.to_vec(), 2, sail_one)
        .into_iter()
        .map(|r| r.expect("run").0)
        .collect();
    (c, results)
}

/// Writes `text` to `dir/name`; the file's path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let f = dir.join(name);
    std::fs::write(&f, text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
    f
}

/// The checks every angle of a campaign meant to sail as the paper's boat passes: tacks per
/// loop within 1 of the table's, no wall met, every run's loops sailed (`report` is the
/// fidelity table, shown on a failure).
pub fn assert_sails_like_the_paper(r: &Row, report: &str) {
    let paper = r
        .table_tacks_per_loop
        .expect("the table gives tacks per loop");
    assert!(
        (f64::from(r.tacks_per_loop) - paper).abs() <= 1.0,
        "tacks per loop at {} deg more than 1 from the paper's:\n{report}",
        r.theta_deg
    );
    assert_eq!(r.left_pool, 0, "a run met the walls:\n{report}");
    assert_eq!(r.finished, r.runs, "every run sails its loops:\n{report}");
}
