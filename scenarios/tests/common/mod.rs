//! What the campaign tests of this crate share: the repo root, the paper's table, and sailing
//! a shipped scenario on 2 threads without series.

#![allow(dead_code)] // each test file uses its own part

use std::path::Path;

use sailbench_scenarios::campaign::{parallel_map, sail_one};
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
