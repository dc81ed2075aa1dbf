//! A shared handle on the PCA9685 PWM board.

use std::sync::{Arc, Mutex};

use embedded_hal::i2c::I2c;
use pwm_pca9685::{Channel, Pca9685};

use super::Pca9685InitError;
use crate::pulse::PwmTiming;
use crate::DeviceFault;

const DEVICE: &str = "PCA9685";

/// Cloneable handle on one PCA9685; each actuator driver holds one.
pub struct PwmBoard<I2C> {
    chip: Arc<Mutex<Pca9685<I2C>>>,
    timing: PwmTiming,
}

impl<I2C> Clone for PwmBoard<I2C> {
    fn clone(&self) -> Self {
        Self {
            chip: Arc::clone(&self.chip),
            timing: self.timing,
        }
    }
}

fn fault<E: embedded_hal::i2c::Error>(e: pwm_pca9685::Error<E>) -> DeviceFault {
    match e {
        pwm_pca9685::Error::I2C(e) => DeviceFault::i2c(DEVICE, &e),
        pwm_pca9685::Error::InvalidInputData => DeviceFault::Driver {
            device: DEVICE,
            detail: "driver rejected the register values".into(),
        },
    }
}

fn channel(ch: u8) -> Result<Channel, DeviceFault> {
    Channel::try_from(ch).map_err(|()| DeviceFault::Driver {
        device: DEVICE,
        detail: format!("channel {ch} is not in 0..=15"),
    })
}

impl<I2C: I2c> PwmBoard<I2C> {
    /// Sets the prescaler (writes PRE_SCALE while the chip sleeps after power-up),
    /// wakes the oscillator, and turns `channels` fully off so no output moves before
    /// its first command (a restarted Pi would otherwise inherit the old pulses).
    pub fn init(
        i2c: I2C,
        address: u8,
        timing: PwmTiming,
        channels: &[u8],
    ) -> Result<Self, Pca9685InitError> {
        let err = |fault| Pca9685InitError { address, fault };
        let mut chip = Pca9685::new(i2c, address).map_err(|e| err(fault(e)))?;
        chip.set_prescale(timing.prescale)
            .map_err(|e| err(fault(e)))?;
        chip.enable().map_err(|e| err(fault(e)))?;
        for &ch in channels {
            let c = channel(ch).map_err(err)?;
            chip.set_channel_full_off(c).map_err(|e| err(fault(e)))?;
        }
        Ok(Self {
            chip: Arc::new(Mutex::new(chip)),
            timing,
        })
    }

    /// The board's timing.
    pub fn timing(&self) -> PwmTiming {
        self.timing
    }

    /// Outputs a pulse of (the tick nearest to) `pulse_us` on `ch`; returns the ticks.
    pub fn set_pulse_us(&self, ch: u8, pulse_us: f64) -> Result<u16, DeviceFault> {
        let ticks = self.timing.ticks(pulse_us);
        let c = channel(ch)?;
        self.with_chip(|chip| chip.set_channel_on_off(c, 0, ticks))?;
        Ok(ticks)
    }

    /// Stops the pulses on `ch` (output held low).
    pub fn set_off(&self, ch: u8) -> Result<(), DeviceFault> {
        let c = channel(ch)?;
        self.with_chip(|chip| chip.set_channel_full_off(c))
    }

    fn with_chip(
        &self,
        f: impl FnOnce(&mut Pca9685<I2C>) -> Result<(), pwm_pca9685::Error<I2C::Error>>,
    ) -> Result<(), DeviceFault> {
        let mut chip = self
            .chip
            .lock()
            .map_err(|_| DeviceFault::Poisoned { what: DEVICE })?;
        f(&mut chip).map_err(fault)
    }
}
