//! Real drivers: a PCA9685 for the servos and ESCs, an INA219 for power, a BNO055
//! compass, all generic over [`embedded_hal::i2c::I2c`].
//!
//! On the Pi each chip gets its own `linux_embedded_hal::I2cdev` on the same bus file
//! (the kernel serialises transfers); in tests each gets an `embedded-hal-mock` I2C.
//! The three PCA9685-backed actuators share one [`PwmBoard`] handle, because the
//! driver caches the MODE1 register and two driver instances would fight over it.

mod compass;
mod init_error;
mod motors;
mod power;
mod pwm_board;
mod rig;
mod rudder;
mod sail;

pub use compass::Bno055Compass;
pub use init_error::{CompassInitError, Ina219InitError, Pca9685InitError, RealRigInitError};
pub use motors::Pca9685Motors;
pub use power::Ina219Power;
pub use pwm_board::PwmBoard;
pub use rig::{RealRig, RigBuses};
pub use rudder::Pca9685Rudders;
pub use sail::Pca9685Sail;
