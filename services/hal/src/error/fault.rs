//! The underlying fault of a device operation.

use embedded_hal::i2c::ErrorKind;

/// What went wrong below a trait operation.
///
/// The I2C error type of a generic bus need not implement `std::error::Error` (nor be
/// `Send` or `'static`), so the cause is kept as its [`ErrorKind`] plus its `Debug`
/// rendering; that keeps the trait errors concrete and the traits object-safe.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeviceFault {
    /// An I2C transfer failed.
    #[error("{device}: I2C transfer failed ({kind}): {detail}")]
    I2c {
        /// Which chip was addressed ("PCA9685", "INA219", "BNO055").
        device: &'static str,
        /// The bus error class reported by the HAL.
        kind: ErrorKind,
        /// `Debug` rendering of the HAL's error value.
        detail: String,
    },
    /// The driver crate rejected the request or the chip answered nonsense.
    #[error("{device}: {detail}")]
    Driver {
        /// Which chip.
        device: &'static str,
        /// The driver's description.
        detail: String,
    },
    /// An emulated device was switched offline by the environment (fault injection).
    #[error("{device}: emulated device is offline")]
    Offline {
        /// Which emulated device.
        device: &'static str,
    },
    /// A lock around shared device state was poisoned by a panicking thread.
    #[error("{what}: lock poisoned by a panicking thread")]
    Poisoned {
        /// Which shared state.
        what: &'static str,
    },
}

impl DeviceFault {
    /// Wraps a HAL I2C error, keeping its kind and text.
    pub fn i2c<E: embedded_hal::i2c::Error>(device: &'static str, err: &E) -> Self {
        Self::I2c {
            device,
            kind: err.kind(),
            detail: format!("{err:?}"),
        }
    }

    /// A driver-level error, from its `Debug` text.
    pub fn driver(device: &'static str, err: &impl core::fmt::Debug) -> Self {
        Self::Driver {
            device,
            detail: format!("{err:?}"),
        }
    }
}
