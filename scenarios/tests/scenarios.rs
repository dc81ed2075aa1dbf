//! The tests of `sailbench-scenarios`, one test program (`cargo test -p sailbench-scenarios --test scenarios`).
//!
//! One program rather than one per file, as the workspace's end-to-end tests are
//! (`tests/integration.rs`): each file used to be linked as a program of its own against the
//! whole dependency tree, which took most of a fresh build's link time (BENCHMARKS.md, "Fresh
//! build"). Each file is a module; the tests keep their own temporary directories, so they run
//! side by side on the harness's threads as they did in programs of their own.

mod common;

mod calibrate;
mod fidelity;
mod files;
mod hostile_inputs;
mod in_range_damping;
mod optimize;
mod out_of_sample;
mod shards;
