//! Shared test helpers.
#![allow(dead_code)]

use sailbench_params::ParamsFile;
use sailbench_params::ShippedFile;
use sailbench_sensors::StarParams;

/// The shipped arena with the chosen noise, seam error and drop-outs.
pub fn star(noise_px: f64, seams: bool, dropout: f64) -> StarParams {
    let mut p = StarParams::shipped();
    p.detection.pixel_noise_std_px = noise_px;
    p.detection.dropout_probability = dropout;
    if !seams {
        for c in &mut p.cameras {
            c.calib_offset_x_m = 0.0;
            c.calib_offset_y_m = 0.0;
        }
    }
    p.validate("test").unwrap();
    p
}

/// Sim ns of `s` seconds.
pub fn ns(s: f64) -> u64 {
    (s * 1e9).round() as u64
}
