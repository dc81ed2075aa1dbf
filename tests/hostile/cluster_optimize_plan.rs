//! Hostile inputs: cluster_optimize_plan (see tests/hostile/mod.rs).
