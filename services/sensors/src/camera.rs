//! One STAr ceiling camera: a pinhole looking straight down at the water.
//!
//! Image axes: with `yaw_deg = 0` the image `u` axis (columns, rightwards)
//! points along world +x and `v` (rows, downwards) along world -y, so the
//! image shows the pool as seen from above with the upper (fan) end at the
//! top. A positive yaw turns the camera clockwise seen from above, the same
//! sense as the boat's heading. Lens distortion is not modelled.
//!
//! Each camera has two poses: its true mount (used to form the image) and
//! the stitcher's calibration of it (used to map pixels back to the world).
//! The calibration differs from the mount by a small offset, which is what
//! makes a seam between two cameras show a step.

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

/// Sensor and lens, shared by all six cameras.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Focal length, pixels.
    pub focal_px: f64,
    /// Principal point, column, pixels.
    pub principal_u_px: f64,
    /// Principal point, row, pixels.
    pub principal_v_px: f64,
}

/// Where one camera hangs and how far the stitcher's calibration is off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraMount {
    /// World x of the optical centre, m.
    pub x_m: f64,
    /// World y of the optical centre, m.
    pub y_m: f64,
    /// Height of the optical centre above the water, m.
    pub height_m: f64,
    /// Yaw of the mount, degrees, clockwise seen from above.
    pub yaw_deg: f64,
    /// Calibration error along world x (stitched x = true x + this), m.
    pub calib_offset_x_m: f64,
    /// Calibration error along world y (stitched y = true y + this), m.
    pub calib_offset_y_m: f64,
}

/// A calibrated camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    intr: Intrinsics,
    mount: CameraMount,
    /// Columns: world directions of the image u and v axes.
    axes: Matrix2<f64>,
}

impl Camera {
    /// A camera from its lens and mount.
    pub fn new(intr: Intrinsics, mount: CameraMount) -> Self {
        let (s, c) = mount.yaw_deg.to_radians().sin_cos();
        let axes = Matrix2::new(c, -s, -s, -c);
        Self { intr, mount, axes }
    }

    /// The lens.
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intr
    }

    /// The mount.
    pub fn mount(&self) -> &CameraMount {
        &self.mount
    }

    /// Metres on the water per pixel.
    pub fn metres_per_px(&self) -> f64 {
        self.mount.height_m / self.intr.focal_px
    }

    /// Where the true camera images the water-plane point `(x, y)` (m):
    /// `(u, v)` in pixels, possibly outside the image.
    pub fn world_to_pixel(&self, x: f64, y: f64) -> (f64, f64) {
        let d = Vector2::new(x - self.mount.x_m, y - self.mount.y_m);
        let uv = self.axes.transpose() * d / self.metres_per_px();
        (
            self.intr.principal_u_px + uv.x,
            self.intr.principal_v_px + uv.y,
        )
    }

    /// The stitcher's world point (m) for pixel `(u, v)`, through the
    /// calibration (mount plus calibration offset): the exact inverse of
    /// [`Camera::world_to_pixel`] when both offsets are zero.
    pub fn pixel_to_world(&self, u: f64, v: f64) -> (f64, f64) {
        let duv = Vector2::new(u - self.intr.principal_u_px, v - self.intr.principal_v_px);
        let d = self.axes * duv * self.metres_per_px();
        (
            self.mount.x_m + self.mount.calib_offset_x_m + d.x,
            self.mount.y_m + self.mount.calib_offset_y_m + d.y,
        )
    }

    /// Distance (pixels) from `(u, v)` to the nearest image edge; negative
    /// outside the image.
    pub fn edge_distance_px(&self, u: f64, v: f64) -> f64 {
        let w = f64::from(self.intr.width_px);
        let h = f64::from(self.intr.height_px);
        u.min(w - u).min(v).min(h - v)
    }

    /// Whether a blob centred at `(u, v)` is detected: inside the image by
    /// more than `margin_px`.
    pub fn detects(&self, u: f64, v: f64, margin_px: f64) -> bool {
        self.edge_distance_px(u, v) > margin_px
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(yaw_deg: f64) -> Camera {
        Camera::new(
            Intrinsics {
                width_px: 1280,
                height_px: 960,
                focal_px: 800.0,
                principal_u_px: 640.0,
                principal_v_px: 480.0,
            },
            CameraMount {
                x_m: 2.0,
                y_m: 2.0,
                height_m: 4.0,
                yaw_deg,
                calib_offset_x_m: 0.0,
                calib_offset_y_m: 0.0,
            },
        )
    }

    #[test]
    fn image_axes_follow_the_convention() {
        let c = cam(0.0);
        let (u, v) = c.world_to_pixel(3.0, 2.0);
        assert!((u - 840.0).abs() < 1e-9 && (v - 480.0).abs() < 1e-9);
        let (u, v) = c.world_to_pixel(2.0, 3.0); // upwind is up in the image
        assert!((u - 640.0).abs() < 1e-9 && (v - 280.0).abs() < 1e-9);
    }

    #[test]
    fn yaw_turns_the_image_clockwise() {
        // Camera turned 90 deg clockwise: its u axis points along world -y.
        let c = cam(90.0);
        let (u, v) = c.world_to_pixel(2.0, 1.0);
        assert!((u - 840.0).abs() < 1e-9 && (v - 480.0).abs() < 1e-9);
    }
}
