//! The sailbench bus: one publish/subscribe API that service code is written against, over
//! three transports chosen at start-up (in-process, iceoryx2, zenoh: [`transport`]), the
//! lockstep clock that makes runs bit-identical on all of them, and the iceoryx2 <-> zenoh
//! bridge.
//!
//! ```
//! use sailbench_bus::{Bus, Node};
//! use sailbench_bus_schema::{CompassHeading, Header, COMPASS};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let bus = Bus::in_process();
//! let node = Node::new(&bus, "compass")?;
//! let mut publisher = node.publisher(COMPASS)?;
//! let mut subscriber = node.subscriber(COMPASS)?;
//! publisher.publish(1_000, CompassHeading { header: Header::default(), heading_deg: 42.0 })?;
//! let seen = subscriber.drain(2_000)?;
//! assert_eq!(seen[0].heading_deg, 42.0);
//! assert_eq!(seen[0].header.time_ns, 1_000);
//! # Ok(())
//! # }
//! ```

mod bridge;
mod bus;
pub mod config;
mod error;
mod fault;
pub mod fault_link;
mod inproc;
pub mod inspect;
mod iox;
pub mod link;
pub mod lockstep;
mod node;
mod port;
mod service;
pub mod stats;
pub mod transport;
pub mod unfinished;
mod zenoh_backend;

pub use bridge::{Bridge, BridgeCounts};
pub use bus::{AnySubscriber, Bus};
pub use config::{BackendKind, BusConfig, IceoryxSettings, ZenohMode, ZenohSettings};
pub use error::BusError;
pub use fault::LinkLoss;
pub use iox::iceoryx_config;
pub use node::{heartbeat_name, node_id, Node};
pub use port::{Publisher, Subscriber};
pub use service::{Service, ServiceError, StepCtx};
pub use stats::{BusStats, DropReason};
pub use zenoh_backend::prefer_one_zenoh_thread;
pub use zenoh_backend::RawMessage;
