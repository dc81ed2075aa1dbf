//! Hostile inputs: peers_shm (see tests/hostile/mod.rs).
