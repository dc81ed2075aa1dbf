//! The two stern rudders, moved together by one servo.
//!
//! Rudder angle convention: positive turns the bow to PORT. Geometrically a
//! positive angle swings the trailing edge to port, so forward flow pushes the
//! stern to starboard.

use crate::foil::FoilParams;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Rudder geometry and hydrodynamics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RudderParams {
    /// Area of ONE rudder blade, m^2.
    pub area_m2: f64,
    /// Body x of the rudders' centre of pressure (m, negative = aft).
    pub x_m: f64,
    /// Lateral offset of each rudder from the centre line, m.
    pub y_m: f64,
    /// Mechanical limit either side, degrees.
    pub max_angle_deg: f64,
    /// Lift/drag coefficients of one blade.
    pub aero: FoilParams,
}

/// Chord direction (leading -> trailing edge, body frame) for a rudder angle.
#[inline]
pub fn rudder_chord(rudder_angle_rad: f64) -> Vector2<f64> {
    let (s, c) = rudder_angle_rad.sin_cos();
    Vector2::new(-c, -s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foil::Foil;

    #[test]
    fn positive_angle_pushes_stern_to_starboard() {
        let foil = Foil::new(
            &FoilParams {
                lift_slope_per_rad: 3.0,
                stall_angle_deg: 18.0,
                stall_width_deg: 8.0,
                cd0: 0.02,
                induced_drag_factor: 0.2,
                cd90: 1.2,
            },
            0.0025,
            998.0,
        );
        // Boat moving forward: water flows aft past the rudder.
        let f = foil.force(Vector2::new(-0.5, 0.0), rudder_chord(10f64.to_radians()));
        assert!(f.y > 0.0, "{f:?}");
        assert!(f.x < 0.0, "rudder drag must slow the boat");
    }
}
