//! The tests of `sailbench-physics`, one test program (`cargo test -p sailbench-physics --test physics`).
//!
//! One program rather than one per file, as the workspace's end-to-end tests are
//! (`tests/integration.rs`): each file used to be linked as a program of its own against the
//! whole dependency tree, which took most of a fresh build's link time (BENCHMARKS.md, "Fresh
//! build"). Each file is a module; the tests keep their own temporary directories, so they run
//! side by side on the harness's threads as they did in programs of their own.

mod common;

mod determinism;
mod dt_halving;
mod force_map;
mod motors;
mod params_files;
mod sailing;
mod sensors;
mod walls;
