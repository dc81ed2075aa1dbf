//! The sail: geometry from the servo angle, aerodynamic force at the apparent
//! wind, and the sail frame of the paper's force sensor.
//!
//! Sail frame (sensor axes, rotating with the boom): origin at the mast,
//! `+y_s` along the boom from mast to clew, `+x_s` perpendicular to the boom,
//! 90 degrees CLOCKWISE from `+y_s` seen from above (boom along the centre
//! line pointing aft: `+x_s` points to port). With these axes the compass
//! direction of the sail force is `Phi + atan2(Fx, Fy)`, which is what makes
//! the paper's eq. (4) a projection (see `force_map`).

use crate::foil::{FoilParams, SoftSailParams};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Sail geometry and aerodynamics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SailParams {
    /// Sail area, m^2.
    pub area_m2: f64,
    /// Body x of the mast (m, forward of the centre of gravity = +).
    pub mast_x_m: f64,
    /// Distance from the mast to the centre of effort along the boom, m.
    pub ce_along_boom_m: f64,
    /// Largest servo angle of the boom either side, degrees.
    pub max_angle_deg: f64,
    /// Lift/drag coefficients of the sail.
    pub aero: FoilParams,
    /// The soft-sail regime (an option, off in the shipped file; a file without the table
    /// has it off).
    #[serde(default)]
    pub soft: SoftSailParams,
}

/// Where the sail is for a given servo angle, in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SailGeometry {
    /// Unit vector mast -> clew (body frame, x forward, y starboard).
    pub boom: Vector2<f64>,
    /// Centre of effort (body frame, m).
    pub ce: Vector2<f64>,
}

impl SailGeometry {
    /// Geometry for `sail_angle_rad` relative to the hull: boom measured
    /// from the stern-ward centre line, positive = boom out to starboard.
    #[inline]
    pub fn new(p: &SailParams, sail_angle_rad: f64) -> Self {
        let (s, c) = sail_angle_rad.sin_cos();
        let boom = Vector2::new(-c, s);
        let ce = Vector2::new(p.mast_x_m, 0.0) + boom * p.ce_along_boom_m;
        Self { boom, ce }
    }

    /// Sensor x axis (`+x_s`) in the body frame.
    #[inline]
    pub fn sensor_x(&self) -> Vector2<f64> {
        // 90 deg clockwise seen from above; in body coordinates (x fwd, y
        // starboard) that is the algebraic +90 rotation.
        Vector2::new(-self.boom.y, self.boom.x)
    }

    /// Components `(Fx, Fy)` in the sail frame of a body-frame force.
    #[inline]
    pub fn to_sail_frame(&self, f_body: Vector2<f64>) -> (f64, f64) {
        (f_body.dot(&self.sensor_x()), f_body.dot(&self.boom))
    }

    /// Body-frame force from sail-frame components `(Fx, Fy)`.
    #[inline]
    pub fn from_sail_frame(&self, fx: f64, fy: f64) -> Vector2<f64> {
        self.sensor_x() * fx + self.boom * fy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> SailParams {
        SailParams {
            area_m2: 0.08,
            mast_x_m: 0.06,
            ce_along_boom_m: 0.08,
            max_angle_deg: 90.0,
            aero: crate::foil::sail_like_params(),
            soft: SoftSailParams::default(),
        }
    }

    #[test]
    fn boom_out_to_starboard_for_positive_angle() {
        let g = SailGeometry::new(&params(), 45f64.to_radians());
        assert!(g.boom.x < 0.0 && g.boom.y > 0.0);
        assert!(g.ce.y > 0.0);
    }

    #[test]
    fn sensor_x_points_to_port_with_boom_aft() {
        let g = SailGeometry::new(&params(), 0.0);
        let x = g.sensor_x();
        assert!(x.x.abs() < 1e-12 && (x.y + 1.0).abs() < 1e-12);
    }

    #[test]
    fn sail_frame_round_trip() {
        let g = SailGeometry::new(&params(), -0.7);
        let f = Vector2::new(0.3, -0.2);
        let (fx, fy) = g.to_sail_frame(f);
        assert!((g.from_sail_frame(fx, fy) - f).norm() < 1e-14);
    }
}
