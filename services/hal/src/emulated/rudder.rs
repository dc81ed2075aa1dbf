//! Emulated rudder servos.

use super::{lock, EmulatedDevices, SharedDevices};
use crate::angle::clip_symmetric;
use crate::{RudderAngles, RudderServos, SetRudderError, RUDDER_LIMIT_DEG};

/// Rudder servos that write [`EmulatedDevices::rudders`]; the position slews there.
#[derive(Debug, Clone)]
pub struct EmulatedRudders {
    shared: SharedDevices,
}

impl EmulatedRudders {
    /// Rudders on `shared`.
    pub fn new(shared: SharedDevices) -> Self {
        Self { shared }
    }

    fn peek<T>(&self, f: impl FnOnce(&EmulatedDevices) -> T) -> T {
        // A poisoned lock still holds the last written state; reading it is harmless.
        let guard = self.shared.lock().unwrap_or_else(|p| p.into_inner());
        f(&guard)
    }
}

impl RudderServos for EmulatedRudders {
    fn set_angles(&mut self, angles: RudderAngles) -> Result<RudderAngles, SetRudderError> {
        for (which, value) in [
            ("left_deg", angles.left_deg),
            ("right_deg", angles.right_deg),
        ] {
            if !value.is_finite() {
                return Err(SetRudderError::NotFinite { which, value });
            }
        }
        let cmd = RudderAngles {
            left_deg: clip_symmetric(angles.left_deg, RUDDER_LIMIT_DEG),
            right_deg: clip_symmetric(angles.right_deg, RUDDER_LIMIT_DEG),
        };
        lock(&self.shared)
            .map_err(SetRudderError::Device)?
            .rudders
            .commanded = cmd;
        Ok(cmd)
    }

    fn commanded(&self) -> RudderAngles {
        self.peek(|d| d.rudders.commanded)
    }

    fn actual(&self) -> RudderAngles {
        self.peek(|d| d.rudders.actual)
    }
}
