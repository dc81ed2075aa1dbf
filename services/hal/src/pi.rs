//! The real rig on a Raspberry Pi (feature `linux`).

use std::path::Path;

use linux_embedded_hal::Delay;
pub use linux_embedded_hal::I2cdev;

use crate::real::{RealRig, RealRigInitError, RigBuses};
use crate::rig::PinTable;

/// Opening the Pi's rig failed.
#[derive(Debug, thiserror::Error)]
pub enum PiRigOpenError {
    /// The I2C bus file could not be opened.
    #[error("cannot open I2C bus {bus} for the {chip}")]
    Bus {
        /// The bus file.
        bus: String,
        /// Which chip's handle was being opened.
        chip: &'static str,
        /// The OS error.
        #[source]
        source: linux_embedded_hal::i2cdev::linux::LinuxI2CError,
    },
    /// A chip did not come up.
    #[error("bringing up the rig on {bus} failed")]
    Init {
        /// The bus file.
        bus: String,
        /// Which chip and why.
        #[source]
        source: RealRigInitError,
    },
}

/// The real rig over `/dev/i2c-N`.
pub type PiRig = RealRig<I2cdev>;

impl RealRig<I2cdev> {
    /// Opens `bus_path` once per chip and brings the rig up per `table`. The BNO055's
    /// reset wait uses `linux_embedded_hal::Delay` (a blocking sleep inside that crate:
    /// chip bring-up, not control timing).
    pub fn open(bus_path: impl AsRef<Path>, table: &PinTable) -> Result<Self, PiRigOpenError> {
        let bus = bus_path.as_ref().display().to_string();
        let open = |chip| {
            I2cdev::new(bus_path.as_ref()).map_err(|source| PiRigOpenError::Bus {
                bus: bus.clone(),
                chip,
                source,
            })
        };
        let buses = RigBuses {
            pwm: open("PCA9685")?,
            power: open("INA219")?,
            compass: open("compass")?,
        };
        RealRig::init(buses, table, &mut Delay)
            .map_err(|source| PiRigOpenError::Init { bus, source })
    }
}
