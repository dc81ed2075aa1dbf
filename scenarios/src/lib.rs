//! Experiment campaigns for the Hybrid Sailboat-II bench.
//!
//! - [`format`]: the scenario file (course, wind, boat files, theta list, loops, seeds, stop
//!   rules, faults, outputs), typed and validated; [`schema`] gives its JSON schema.
//! - [`plan`]: a loaded scenario expanded into runs ([`Campaign`], [`RunSpec`]).
//! - [`campaign`]: runs them in parallel, resumably, into a directory of results;
//!   [`lock`] keeps a second process out of it, [`record_check`] checks every record read
//!   back against the plan.
//! - [`bench`]: the real-time factors of a campaign in one process, recorded and on the
//!   process layouts (`sailbench bench campaign`).
//! - [`shard`]: a campaign split into shards (one per task of a job array), their status,
//!   and their merge into the campaign one machine would have written.
//! - [`cluster`]: the Slurm job-array scripts and Kubernetes Indexed Job manifests that
//!   sail the shards.
//! - [`optimize`]: the theta (and motor duty) of the lowest energy per loop, from few runs.
//! - [`summary`]: aggregates per theta over seeds.
//! - [`report`]: the paper's Table I and figures, the energy-time fits.
//! - [`fidelity`]: a campaign against a measured table: residuals, tacks, the paper's claims
//!   on the order of the energies.
//! - [`polar`]: the boat's steady speed, VMG and leeway at each heading off the wind.
//! - [`sensitivity`]: how the energies and the cheapest angle move with the bars and wind.
//! - [`study`]: the one error of the studies that sail a scenario's runs.
//! - [`calibrate`]: fits the electrical model's two powers (and optionally named physics
//!   parameters) to a measured table or a recorded run.

pub mod bench;
pub mod build;
pub mod calibrate;
pub mod campaign;
mod chart;
pub mod cluster;
pub mod fidelity;
pub mod format;
pub mod lock;
pub mod optimize;
mod optimize_report;
pub mod plan;
pub mod polar;
pub mod record_check;
pub mod report;
mod report_motor;
pub mod sensitivity;
pub mod shard;
pub mod study;
pub mod summary;

pub use format::Scenario;
pub use plan::{Campaign, RunSpec, ScenarioError};

/// The JSON schema of the scenario file, for editors.
pub fn schema() -> String {
    let s = schemars::schema_for!(Scenario);
    serde_json::to_string_pretty(&s).unwrap_or_default()
}
