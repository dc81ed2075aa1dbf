//! Hostile inputs: lying_pi (see tests/hostile/mod.rs).
