//! Hostile inputs: live_put (see tests/hostile/mod.rs).
