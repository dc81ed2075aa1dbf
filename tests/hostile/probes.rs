//! Hostile inputs: probes (see tests/hostile/mod.rs).
