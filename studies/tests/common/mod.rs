//! What the tests of this crate share: the helpers of the scenarios' tests (the repo root,
//! writing a file, sailing a shipped scenario: scenarios/tests/common, included here, not
//! copied), the paper's table, and the checks of an angle sailed as the paper's boat.

#![allow(dead_code)] // each test file uses its own part

use sailbench_studies::fidelity::Row;
use sailbench_studies::report::Reference;

#[path = "../../../scenarios/tests/common/mod.rs"]
mod scenarios;

pub use scenarios::{root, sail, write};

/// The paper's Table I as shipped in scenarios/reference.
pub fn reference() -> Reference {
    Reference::load(&root().join("scenarios/reference/paper-table1.toml"))
        .expect("the paper's table shipped in scenarios/reference")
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
