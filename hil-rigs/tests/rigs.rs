//! The tests of `sailbench-rigs`, one test program (`cargo test -p sailbench-rigs --test rigs`).
//!
//! One program rather than one per file, as the workspace's end-to-end tests are
//! (`tests/integration.rs`): each file used to be linked as a program of its own against the
//! whole dependency tree, which took most of a fresh build's link time (BENCHMARKS.md, "Fresh
//! build"). Each file is a module; the tests keep their own temporary directories, so they run
//! side by side on the harness's threads as they did in programs of their own.

mod acl_matching;
mod course;
mod hostile_rig_files;
