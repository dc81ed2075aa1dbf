//! Errors of bringing up the real chips.

use crate::DeviceFault;

/// Configuring the PCA9685 (prescaler, wake-up, outputs off) failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("PCA9685 at {address:#04x}: initialisation failed")]
pub struct Pca9685InitError {
    /// Its I2C address.
    pub address: u8,
    /// What failed.
    #[source]
    pub fault: DeviceFault,
}

/// Resetting or calibrating the INA219 failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("INA219 at {address:#04x}: initialisation failed")]
pub struct Ina219InitError {
    /// Its I2C address.
    pub address: u8,
    /// What failed.
    #[source]
    pub fault: DeviceFault,
}

/// Resetting the compass or switching it to its fusion mode failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("compass at {address:#04x}: initialisation failed")]
pub struct CompassInitError {
    /// Its I2C address.
    pub address: u8,
    /// What failed.
    #[source]
    pub fault: DeviceFault,
}

/// Bringing up a whole real rig failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RealRigInitError {
    /// The PWM board.
    #[error(transparent)]
    Pwm(#[from] Pca9685InitError),
    /// The power monitor.
    #[error(transparent)]
    Power(#[from] Ina219InitError),
    /// The compass.
    #[error(transparent)]
    Compass(#[from] CompassInitError),
    /// The table's INA219 calibration is out of the driver's range (the table was not
    /// validated).
    #[error("INA219 calibration from the pin table is out of range")]
    Calibration,
}
