//! Physics core of sailbench's emulated pool: a 3-DOF (surge, sway, yaw)
//! model of the 601 g Hybrid Sailboat-II catamaran in the 8 m x 12 m STAr
//! pool with the fans' wind, the paper's sail force sensor and its
//! forward-force map (eq. 3-4).
//!
//! Frames and signs follow the top-level `CONVENTIONS.md` (sections "Frames",
//! "Heading and yaw rate", "Wind", "Rudder"): world x across the pool, y
//! along it (the wind blows from +y), heading clockwise from +y, body u
//! forward, v starboard, r clockwise; positive rudder turns the bow to port.
//!
//! ```
//! use sailbench_physics::{Controls, Params, World};
//! let mut world = World::new(Params::paper_defaults(), 7);
//! let controls = Controls { sail_deg: -60.0, ..Controls::default() };
//! for _ in 0..50 {
//!     let report = world.step(&controls);
//!     assert!(report.sensors.true_wind_speed_m_s > 1.0);
//! }
//! assert!((world.time_s() - 50.0 * world.params().env.sim.dt_s).abs() < 1e-12);
//! ```

pub mod dynamics;
pub mod error;
pub mod foil;
pub mod force_map;
pub mod hull;
pub mod motor;
pub mod params;
pub mod pool;
pub mod rudder;
pub mod sail;
pub mod sensor;
pub mod state;
#[doc(hidden)]
pub mod testing;
pub mod wind;
pub mod world;

pub use dynamics::{Loads, Model, StepInputs};
pub use error::{MapError, ParamsError};
pub use force_map::{ForceMap, Tack};
pub use params::{BoatParams, EnvParams, Params};
pub use pool::WallContact;
/// The parameter-file traits `boat.toml` and `pool.toml` implement (`load`, `shipped`, ...).
pub use sailbench_params::{ParamsFile, ShippedFile};
pub use sensor::ForceSensor;
pub use state::{BoatState, Controls};
pub use wind::{GustEvent, WindField};
pub use world::{Sensors, StepReport, World};
