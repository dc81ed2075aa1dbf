//! The per-rig pin / address table: which PCA9685 channel drives which actuator, with
//! what pulses; where the INA219 and the compass sit on the bus.
//!
//! One TOML file per rig under `rigs/`; [`PinTable::load`] parses it with
//! `deny_unknown_fields` and then validates every value: a parameter file like every other
//! ([`sailbench_params::ParamsFile`]), so its errors are [`ParamsError`]s naming the file,
//! the key, the value and what was expected.

mod table;
mod validate;

pub use sailbench_params::ParamsError;
pub use table::{
    CompassKind, CompassTable, EscChannel, I2cTable, Ina219Table, Pca9685Table, PinTable,
    ServoChannel,
};
