//! The subcommands.

pub mod acl_watch;
pub mod bench;
pub mod bench_campaign;
pub mod bridge;
pub mod bus_args;
pub mod calibrate;
pub mod campaign;
pub mod certs;
pub mod cluster;
pub mod demo;
pub mod explore;
pub mod inspect;
pub mod link_proxy;
pub mod live;
pub mod log;
pub mod optimize;
pub mod params;
pub mod polar;
pub mod put;
pub mod replay;
pub mod rig;

pub mod sail;
pub mod schema;
pub mod sensitivity;
pub mod star_link;

/// The wall clock now, ns since the Unix epoch: the one place a command reads it for a run's
/// start (recordings note it in their metadata; runs themselves go by sim time).
pub fn wall_clock_unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}
