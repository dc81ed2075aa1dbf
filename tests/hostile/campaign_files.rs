//! Hostile inputs: campaign_files (see tests/hostile/mod.rs).
