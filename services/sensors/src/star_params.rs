//! Parameters of the emulated STAr arena (`params/star.toml`).

use crate::camera::{Camera, CameraMount, Intrinsics};
use crate::error::ParamsError;
use sailbench_params::{Check, ParamsFile};
use serde::{Deserialize, Serialize};

/// The shipped `star.toml`.
pub const STAR_TOML: &str = include_str!("../params/star.toml");

/// Pool extent seen by the arena.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoolExtent {
    /// Pool width along world x, m.
    pub width_m: f64,
    /// Pool length along world y, m.
    pub length_m: f64,
}

/// Frame clock and publication delay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StarTiming {
    /// Camera frame rate, Hz (all cameras synchronised).
    pub frame_rate_hz: f64,
    /// Delay from a frame's capture to the publication of its fix, ms.
    pub latency_ms: f64,
}

/// Blob detection and stitching.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Detection {
    /// Standard deviation of the blob centre on each image axis, pixels.
    pub pixel_noise_std_px: f64,
    /// Probability that a frame yields no fix at all.
    pub dropout_probability: f64,
    /// A blob closer than this to an image edge is not detected, pixels.
    pub edge_margin_px: f64,
    /// Width of the blending ramp inside the margin, pixels (0 = a camera
    /// seeing the blob counts fully; overlaps then average equally).
    pub blend_width_px: f64,
}

/// Everything in `star.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StarParams {
    /// Pool extent (the views must cover it).
    pub pool: PoolExtent,
    /// Frame clock.
    pub timing: StarTiming,
    /// Detection and stitching.
    pub detection: Detection,
    /// Lens and sensor of every camera.
    pub intrinsics: Intrinsics,
    /// One entry per ceiling camera (index = camera id in fixes).
    pub cameras: Vec<CameraMount>,
}

impl StarParams {
    /// The cameras built from these parameters.
    pub fn build_cameras(&self) -> Vec<Camera> {
        self.cameras
            .iter()
            .map(|m| Camera::new(self.intrinsics, *m))
            .collect()
    }

    /// Every point of the pool on a 5 cm grid must be detected by a camera.
    fn check_coverage(&self, file: &str) -> Result<(), ParamsError> {
        let cams = self.build_cameras();
        let step = 0.05;
        let nx = (self.pool.width_m / step).ceil() as usize;
        let ny = (self.pool.length_m / step).ceil() as usize;
        for ix in 0..=nx {
            for iy in 0..=ny {
                let x = (ix as f64 * step).min(self.pool.width_m);
                let y = (iy as f64 * step).min(self.pool.length_m);
                let seen = cams.iter().any(|cam| {
                    let (u, v) = cam.world_to_pixel(x, y);
                    cam.detects(u, v, self.detection.edge_margin_px)
                });
                if !seen {
                    return Err(ParamsError::Coverage {
                        file: file.to_owned(),
                        key: "cameras".to_owned(),
                        value: format!("pool point ({x:.2}, {y:.2}) m is seen by no camera"),
                        expected: "the camera views, less detection.edge_margin_px, to cover \
                                   the whole pool"
                            .to_owned(),
                    });
                }
            }
        }
        Ok(())
    }
}

impl ParamsFile for StarParams {
    /// Range checks, then that the views (less the margin) cover the pool.
    fn validate(&self, file: &str) -> Result<(), ParamsError> {
        let c = Check { file };
        c.open("pool.width_m", self.pool.width_m, 0.0, 100.0)?;
        c.open("pool.length_m", self.pool.length_m, 0.0, 100.0)?;
        c.open(
            "timing.frame_rate_hz",
            self.timing.frame_rate_hz,
            0.0,
            1000.0,
        )?;
        c.closed("timing.latency_ms", self.timing.latency_ms, 0.0, 10_000.0)?;
        let d = &self.detection;
        c.closed(
            "detection.pixel_noise_std_px",
            d.pixel_noise_std_px,
            0.0,
            100.0,
        )?;
        c.half_open(
            "detection.dropout_probability",
            d.dropout_probability,
            0.0,
            1.0,
        )?;
        let i = &self.intrinsics;
        c.int("intrinsics.width_px", i.width_px, 16, 20_000)?;
        c.int("intrinsics.height_px", i.height_px, 16, 20_000)?;
        let (w, h) = (f64::from(i.width_px), f64::from(i.height_px));
        c.half_open(
            "detection.edge_margin_px",
            d.edge_margin_px,
            0.0,
            w.min(h) / 2.0,
        )?;
        c.closed("detection.blend_width_px", d.blend_width_px, 0.0, w.max(h))?;
        c.open("intrinsics.focal_px", i.focal_px, 0.0, 100_000.0)?;
        c.closed("intrinsics.principal_u_px", i.principal_u_px, 0.0, w)?;
        c.closed("intrinsics.principal_v_px", i.principal_v_px, 0.0, h)?;
        if self.cameras.is_empty() || self.cameras.len() > usize::from(u8::MAX) {
            return Err(c.out(
                "cameras",
                self.cameras.len() as f64,
                "between 1 and 255 [[cameras]] tables".to_owned(),
            ));
        }
        let (pw, pl) = (self.pool.width_m, self.pool.length_m);
        for (n, m) in self.cameras.iter().enumerate() {
            let k = |name: &str| format!("cameras[{n}].{name}");
            c.closed(&k("x_m"), m.x_m, -pw, 2.0 * pw)?;
            c.closed(&k("y_m"), m.y_m, -pl, 2.0 * pl)?;
            c.open(&k("height_m"), m.height_m, 0.0, 50.0)?;
            c.closed(&k("yaw_deg"), m.yaw_deg, -180.0, 180.0)?;
            c.closed(&k("calib_offset_x_m"), m.calib_offset_x_m, -0.5, 0.5)?;
            c.closed(&k("calib_offset_y_m"), m.calib_offset_y_m, -0.5, 0.5)?;
        }
        self.check_coverage(file)
    }
}

// The shipped `star.toml` (6 cameras over the paper's 8 m x 12 m pool), also the default.
sailbench_params::shipped_file!(StarParams, STAR_TOML, "params/star.toml");
