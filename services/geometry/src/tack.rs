//! The close-hauled side, shared by the force map of the physics, the sail map and the course
//! controller.

use serde::{Deserialize, Serialize};

/// Which close-hauled leg: the paper's "right tacking" (heading `+theta`, right of the wind's
/// FROM direction) or "left tacking" (heading `-theta`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Tack {
    /// Heading `+theta`: right of the wind.
    Right,
    /// Heading `-theta`: left of the wind.
    Left,
}

impl Tack {
    /// `+1.0` for [`Tack::Right`], `-1.0` for [`Tack::Left`].
    pub fn sign(self) -> f64 {
        match self {
            Tack::Right => 1.0,
            Tack::Left => -1.0,
        }
    }

    /// The tack of a signed heading relative to the wind (`theta_s >= 0` is right).
    pub fn of_theta_s(theta_s_deg: f64) -> Tack {
        if theta_s_deg >= 0.0 {
            Tack::Right
        } else {
            Tack::Left
        }
    }

    /// The name used in the force-map CSV files and in errors: `"right"` or `"left"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Tack::Right => "right",
            Tack::Left => "left",
        }
    }
}

impl std::fmt::Display for Tack {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::Tack;

    #[test]
    fn sides_signs_and_names() {
        assert_eq!(Tack::of_theta_s(40.0), Tack::Right);
        assert_eq!(Tack::of_theta_s(0.0), Tack::Right);
        assert_eq!(Tack::of_theta_s(-40.0), Tack::Left);
        assert_eq!(Tack::Right.sign() * Tack::Left.sign(), -1.0);
        assert_eq!(Tack::Left.to_string(), "left");
        assert_eq!(Tack::Right.as_str(), "right");
    }
}
