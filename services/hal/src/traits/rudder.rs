//! The two rudder servos.

use crate::angle::clip_symmetric;
use crate::error::SetRudderError;

/// Mechanical rudder limit (degrees); commands beyond it are clipped.
pub const RUDDER_LIMIT_DEG: f64 = 40.0;

/// A pair of rudder angles in degrees. Positive turns the bow to PORT
/// (counter-clockwise seen from above), negative to starboard.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RudderAngles {
    /// Left (port) rudder angle, degrees.
    pub left_deg: f64,
    /// Right (starboard) rudder angle, degrees.
    pub right_deg: f64,
}

impl RudderAngles {
    /// Both rudders at the same angle (the usual command).
    pub const fn both(deg: f64) -> Self {
        Self {
            left_deg: deg,
            right_deg: deg,
        }
    }

    /// The command [`RudderServos::set_angles`] applies: each angle clipped to
    /// +-[`RUDDER_LIMIT_DEG`]; a NaN or infinite angle is an error.
    pub fn clipped_command(self) -> Result<Self, SetRudderError> {
        for (which, value) in [("left_deg", self.left_deg), ("right_deg", self.right_deg)] {
            if !value.is_finite() {
                return Err(SetRudderError::NotFinite { which, value });
            }
        }
        Ok(Self {
            left_deg: clip_symmetric(self.left_deg, RUDDER_LIMIT_DEG),
            right_deg: clip_symmetric(self.right_deg, RUDDER_LIMIT_DEG),
        })
    }
}

/// Two rudder servos steered together or apart.
pub trait RudderServos {
    /// Commands both rudders. Each angle is clipped to +-[`RUDDER_LIMIT_DEG`]; the clipped
    /// command is returned. NaN or infinite angles are rejected and nothing is sent.
    fn set_angles(&mut self, angles: RudderAngles) -> Result<RudderAngles, SetRudderError>;

    /// The last accepted (clipped) command; zero before the first command.
    fn commanded(&self) -> RudderAngles;

    /// The angles the rudders are at, as far as this implementation knows: the
    /// emulation's slew-limited position, or for the real servos (which have no
    /// feedback) the angle encoded by the quantised pulse on the wire.
    fn actual(&self) -> RudderAngles;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_is_clipped_per_side_and_non_finite_named() {
        let c = RudderAngles {
            left_deg: 55.0,
            right_deg: -12.5,
        };
        assert_eq!(
            c.clipped_command(),
            Ok(RudderAngles {
                left_deg: 40.0,
                right_deg: -12.5
            })
        );
        let bad = RudderAngles {
            left_deg: 0.0,
            right_deg: f64::NAN,
        };
        assert!(matches!(
            bad.clipped_command(),
            Err(SetRudderError::NotFinite {
                which: "right_deg",
                ..
            })
        ));
    }
}
