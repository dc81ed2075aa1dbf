//! The hostile-input regression suite: one test per defect an attacker's or a careless
//! operator's probe found, and one per probe that held, so each stays fixed. Every test
//! isolates its files, ports and iceoryx2 prefix (`crate::common`) and bounds every wait.

mod campaign_files;
mod cluster_optimize_plan;
mod link_faults;
mod live_put;
mod lying_pi;
mod peers_shm;
mod probes;
