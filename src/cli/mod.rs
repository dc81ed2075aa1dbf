//! The subcommands.

pub mod acl_watch;
pub mod bench;
pub mod bench_campaign;
pub mod bench_links;
pub mod bench_record;
pub mod bridge;
pub mod bus_args;
pub mod calibrate;
pub mod campaign;
pub mod certs;
pub mod cluster;
pub mod demo;
pub mod inspect;
pub mod live;
pub mod log;
pub mod optimize;
pub mod put;
pub mod replay;
pub mod rig;

pub mod rt;
pub mod sail;
pub mod schema;
pub mod star_link;
