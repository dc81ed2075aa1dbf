//! Hostile inputs: link_faults (see tests/hostile/mod.rs).
