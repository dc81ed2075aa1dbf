//! Errors of the sensor operations.

use super::DeviceFault;

/// [`crate::PowerMonitor::read_power`] failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PowerReadError {
    /// The sensor could not be read.
    #[error("reading the power monitor failed")]
    Device(#[source] DeviceFault),
    /// The INA219 flagged an overflow of its current / power calculation.
    #[error("power monitor flagged a math overflow (current above the calibrated range)")]
    MathOverflow,
    /// A quantity came out NaN or infinite (emulation fed a bad value).
    #[error("power monitor {quantity} = {value} is not finite")]
    NotFinite {
        /// "bus_voltage_v", "current_a" or "power_w".
        quantity: &'static str,
        /// The bad value.
        value: f64,
    },
}

/// [`crate::Compass::heading_deg`] failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HeadingReadError {
    /// The compass could not be read.
    #[error("reading the compass failed")]
    Device(#[source] DeviceFault),
    /// The heading came out NaN or infinite (emulation fed a bad value).
    #[error("compass heading {value} is not finite")]
    NotFinite {
        /// The bad value.
        value: f64,
    },
}

/// [`crate::Compass::set_offset_deg`] failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetCompassOffsetError {
    /// The offset was NaN or infinite; the old offset is kept.
    #[error("compass offset {value} is not finite")]
    NotFinite {
        /// The rejected value.
        value: f64,
    },
}
