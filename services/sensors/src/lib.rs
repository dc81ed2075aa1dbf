//! Emulated sensors of the Hybrid Sailboat-II bench ("sailbench").
//!
//! - [`StarEmulator`]: the STAr arena's six ceiling cameras (pinhole model,
//!   pixel noise, stitching with seam errors, drop-outs, latency) producing
//!   world position [`Fix`]es.
//! - [`Compass`], [`Servo`]: the onboard heading sensor and the rate-limited
//!   rudder and sail servos with position feedback.
//! - [`PowerModule`]: the INA219-like current-voltage module fed by an
//!   electrical model of the boat ([`LoadModel`], [`Battery`]).
//!
//! Every emulator is a plain struct; time comes in (sim ns or dt in s), noise
//! comes from a seed. Parameters live in `params/*.toml`, loaded with
//! unknown keys rejected and every value range-checked.

pub mod battery;
pub mod camera;
pub mod compass;
pub mod electrical_params;
pub mod error;
pub mod ina219;
pub mod load;
pub mod power_module;
mod rng;
pub mod sensors_params;
pub mod servo;
pub mod star;
pub mod star_params;
pub mod wind_vane;

pub use battery::{Battery, BatteryParams, Operating};
pub use camera::{Camera, CameraMount, Intrinsics};
pub use compass::{Compass, CompassParams};
pub use electrical_params::ElectricalParams;
pub use error::ParamsError;
pub use ina219::{Conversion, Ina219, Ina219Params};
pub use load::{ElectricalLoad, LoadModel, LoadParams, PowerBreakdown};
pub use power_module::{PowerModule, PowerReading};
/// The parameter-file traits every file of this crate implements (`load`, `shipped`, ...).
pub use sailbench_params::{ParamsFile, ShippedFile};
pub use sensors_params::SensorsParams;
pub use servo::{Servo, ServoParams, ServoState};
pub use star::{Fix, StarEmulator};
pub use star_params::StarParams;
