//! The tests of `sailbench-studies`, one test program (`cargo test -p sailbench-studies --test studies`).
//!
//! One program rather than one per file, as the workspace's end-to-end tests are
//! (`tests/integration.rs`): fewer programs to link and run and a smaller target directory.
//! It saved little build time (BENCHMARKS.md, "Fresh build": a test program's time is its own
//! code generation, and linking is cheap). Each file is a module; the tests keep their own
//! temporary directories, so they run side by side on the harness's threads.

mod common;

mod calibrate;
mod explore;
mod fidelity;
mod in_range_damping;
mod optimize;
mod out_of_sample;
mod reference;
