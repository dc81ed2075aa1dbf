//! Studies of the Hybrid Sailboat-II bench: what is done with a scenario's runs (the scenario
//! files and the campaigns that sail them are `sailbench-scenarios`).
//!
//! - [`report`]: the paper's Table I and figures, the energy-time fits.
//! - [`fidelity`]: a campaign against a measured table: residuals, tacks, the paper's claims
//!   on the order of the energies.
//! - [`optimize`]: the theta (and motor duty) of the lowest energy per loop, from few runs.
//! - [`calibrate`]: fits the electrical model's two powers (and optionally named physics
//!   parameters) to a measured table or a recorded run.
//! - [`polar`]: the boat's steady speed, VMG and leeway at each heading off the wind.
//! - [`explore`]: draws named values inside their plausible ranges and sails the sweep for
//!   each draw, resumably (`sailbench explore`).
//! - [`sensitivity`]: how the energies and the cheapest angle move with the bars and wind.
//! - [`bench`]: the real-time factors of a campaign in one process, recorded and on the
//!   process layouts (`sailbench bench campaign`).
//! - [`study`]: the one error of the studies that sail a scenario's runs.

pub mod bench;
pub mod calibrate;
mod chart;
pub mod explore;
pub mod fidelity;
pub mod optimize;
mod optimize_report;
pub mod polar;
pub mod report;
mod report_motor;
pub mod sensitivity;
pub mod study;
