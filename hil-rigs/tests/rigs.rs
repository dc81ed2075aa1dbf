//! The tests of `sailbench-rigs`, one test program (`cargo test -p sailbench-rigs --test rigs`).
//!
//! One program rather than one per file, as the workspace's end-to-end tests are
//! (`tests/integration.rs`): fewer programs to link and run and a smaller target directory.
//! It saved little build time (BENCHMARKS.md, "Fresh build": a test program's time is its own
//! code generation, and linking is cheap). Each file is a module; the tests keep their own
//! temporary directories, so they run side by side on the harness's threads.

mod acl_matching;
mod hostile_rig_files;
