//! Experiment campaigns for the Hybrid Sailboat-II bench: the scenario files and the campaigns
//! that sail them (the studies made of their runs are `sailbench-studies`).
//!
//! - [`format`]: the scenario file (course, wind, boat files, theta list, loops, seeds, stop
//!   rules, faults, outputs), typed and validated; [`schema`] gives its JSON schema.
//! - [`build`]: which build of the program runs, part of every campaign's fingerprint.
//! - [`plan`]: a loaded scenario expanded into runs ([`Campaign`], [`RunSpec`]).
//! - [`campaign`]: runs them in parallel, resumably, into a directory of results;
//!   [`lock`] keeps a second process out of it, [`record_check`] checks every record read
//!   back against the plan.
//! - [`shard`]: a campaign split into shards (one per task of a job array), their status,
//!   and their merge into the campaign one machine would have written.
//! - [`cluster`]: the Slurm job-array scripts and Kubernetes Indexed Job manifests that
//!   sail the shards.
//! - [`summary`]: aggregates per theta over seeds.

pub mod build;
pub mod campaign;
pub mod cluster;
pub mod format;
pub mod lock;
pub mod plan;
pub mod record_check;
pub mod shard;
pub mod summary;

pub use format::Scenario;
pub use plan::{Campaign, RunSpec, ScenarioError};

/// The JSON schema of the scenario file, for editors.
pub fn schema() -> String {
    let s = schemars::schema_for!(Scenario);
    serde_json::to_string_pretty(&s).unwrap_or_default()
}
