//! What the campaign tests of this crate share, and those of `sailbench-studies` too (its
//! tests/common includes this file): the repo root, writing a file, and sailing a shipped
//! scenario on 2 threads without series.

#![allow(dead_code)] // each test file uses its own part

use std::path::{Path, PathBuf};

use sailbench_scenarios::campaign::{parallel_map, sail_one};
use sailbench_scenarios::summary::RunResult;
use sailbench_scenarios::Campaign;

pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("repo root")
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
