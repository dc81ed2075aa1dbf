//! The workspace's end-to-end tests, one test program (`cargo test --test integration`).
//!
//! One program rather than one per file: the tests of every file then run side by side on
//! the harness's threads (the real-time runs of `camera_real` and `two_hosts` wait on the
//! clock most of the time, and no longer hold the whole suite while they do), and the bus
//! and its generics are compiled and linked once instead of twenty times (BENCHMARKS.md,
//! "Both README commands on a fresh clone"). Every test keeps its own iceoryx2 prefix and
//! root, its own ports (`common::free_port`: one counter for the whole program, outside the
//! kernel's ephemeral range) and its own rig names, as it did when the files ran as programs
//! of their own.

mod common;

mod bad_input;
mod bridge;
mod camera_real;
mod campaign;
mod cli;
mod cli_exits;
mod docs_commands;
mod hostile;
mod links;
mod lockstep_backends;
mod lockstep_routes;
mod realtime_clock;
mod recording;
mod replay_live;
mod rig_processes;
mod rig_up;
mod scenario_rigs;
mod shards;
mod slurm;
mod star_link;
mod two_hosts;
mod two_processes;
