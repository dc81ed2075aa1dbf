//! The per-rig pin / address table: which PCA9685 channel drives which actuator, with
//! what pulses; where the INA219 and the compass sit on the bus.
//!
//! One TOML file per rig under `rigs/`; [`PinTable::load`] parses it with
//! `deny_unknown_fields` and then validates every value.

mod error;
mod table;
mod validate;

pub use error::RigTableError;
pub use table::{
    CompassKind, CompassTable, EscChannel, I2cTable, Ina219Table, Pca9685Table, PinTable,
    ServoChannel,
};
