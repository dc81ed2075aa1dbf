//! The subcommands.

pub mod acl_watch;
pub mod bench;
pub mod bridge;
pub mod bus_args;
pub mod certs;
pub mod demo;
pub mod inspect;
pub mod put;
pub mod rig;
pub mod rig_zenoh;
pub mod rt;
pub mod sail;
pub mod schema;
pub mod star_link;
