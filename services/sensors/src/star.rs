//! The STAr position service: synchronised frames from every camera, blob
//! detection with pixel noise, stitching to world coordinates, drop-outs and
//! publication latency.
//!
//! Frame `k` is captured at `round(k * 1e9 / frame_rate_hz)` ns and its fix
//! is released `latency` later. [`StarEmulator::step`] captures every frame
//! due by `now_ns` at the position given (call it at least at the frame rate
//! for a faithful track) and returns the fixes whose release time has come.

use crate::camera::Camera;
use crate::rng::Noise;
use crate::star_params::StarParams;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// One position fix as STAr publishes it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fix {
    /// Capture time of the frame, sim ns (released `latency` later).
    pub time_ns: u64,
    /// Stitched world x, m.
    pub x_m: f64,
    /// Stitched world y, m.
    pub y_m: f64,
    /// Confidence 0..1: the largest blend weight among the cameras that saw
    /// the blob (1 = well inside some view, small = near an outer edge).
    pub quality: f64,
    /// Frame counter (counts every frame, so gaps show drop-outs).
    pub frame_id: u32,
    /// The camera with the largest blend weight (0-5 by default).
    pub camera: u8,
}

/// The emulated arena.
#[derive(Debug, Clone)]
pub struct StarEmulator {
    params: StarParams,
    cameras: Vec<Camera>,
    noise: Noise,
    next_frame: u64,
    latency_ns: u64,
    pending: VecDeque<Fix>,
}

impl StarEmulator {
    /// An arena from validated parameters and a noise seed.
    pub fn new(params: StarParams, seed: u64) -> Self {
        Self {
            cameras: params.build_cameras(),
            latency_ns: (params.timing.latency_ms * 1e6).round() as u64,
            params,
            noise: Noise::new(seed),
            next_frame: 0,
            pending: VecDeque::new(),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &StarParams {
        &self.params
    }

    /// The cameras (index = camera id).
    pub fn cameras(&self) -> &[Camera] {
        &self.cameras
    }

    /// Capture time of frame `k`, ns.
    pub fn frame_time_ns(&self, k: u64) -> u64 {
        (k as f64 * 1e9 / self.params.timing.frame_rate_hz).round() as u64
    }

    /// Capture-to-release delay, ns.
    pub fn latency_ns(&self) -> u64 {
        self.latency_ns
    }

    /// When `fix` is (or was) released, ns.
    pub fn release_time_ns(&self, fix: &Fix) -> u64 {
        fix.time_ns + self.latency_ns
    }

    /// Captures every frame due by `now_ns` with the boat at the true world
    /// position `(x, y)` (m) and returns the fixes released by `now_ns`, in
    /// capture order. Calls with a `now_ns` earlier than before capture
    /// nothing new.
    pub fn step(&mut self, now_ns: u64, x: f64, y: f64) -> Vec<Fix> {
        let mut out = Vec::new();
        self.step_into(now_ns, x, y, &mut out);
        out
    }

    /// As [`StarEmulator::step`], into `out` (cleared first): a caller that keeps `out`
    /// from step to step allocates nothing (a new vector for each step's fixes was a
    /// fifth of what the emulated sensors cost `bench physics`).
    pub fn step_into(&mut self, now_ns: u64, x: f64, y: f64, out: &mut Vec<Fix>) {
        out.clear();
        while self.frame_time_ns(self.next_frame) <= now_ns {
            let k = self.next_frame;
            self.next_frame += 1;
            if let Some(fix) = self.capture(k, x, y) {
                self.pending.push_back(fix);
            }
        }
        while let Some(front) = self.pending.front() {
            if self.release_time_ns(front) > now_ns {
                break;
            }
            out.extend(self.pending.pop_front());
        }
    }

    /// One frame: drop-out draw, then detection and noise in each camera.
    fn capture(&mut self, k: u64, x: f64, y: f64) -> Option<Fix> {
        let d = self.params.detection;
        if d.dropout_probability > 0.0 && self.noise.uniform() < d.dropout_probability {
            return None;
        }
        let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
        let mut best = (0.0, 0u8);
        for (id, cam) in self.cameras.iter().enumerate() {
            let (u, v) = cam.world_to_pixel(x, y);
            if cam.edge_distance_px(u, v) < d.edge_margin_px - 10.0 * d.pixel_noise_std_px {
                continue; // far outside: no draws, so unseen cameras cost no noise
            }
            let u = u + self.noise.normal(d.pixel_noise_std_px);
            let v = v + self.noise.normal(d.pixel_noise_std_px);
            if !cam.detects(u, v, d.edge_margin_px) {
                continue;
            }
            let w = blend_weight(
                cam.edge_distance_px(u, v) - d.edge_margin_px,
                d.blend_width_px,
            );
            let (wx, wy) = cam.pixel_to_world(u, v);
            sx += w * wx;
            sy += w * wy;
            sw += w;
            if w > best.0 {
                best = (w, id as u8);
            }
        }
        (sw > 0.0).then(|| Fix {
            time_ns: self.frame_time_ns(k),
            x_m: sx / sw,
            y_m: sy / sw,
            quality: best.0,
            frame_id: k as u32,
            camera: best.1,
        })
    }
}

/// Weight of a camera whose blob lies `inside_px` (> 0) beyond the margin.
fn blend_weight(inside_px: f64, blend_width_px: f64) -> f64 {
    if blend_width_px == 0.0 {
        1.0
    } else {
        (inside_px / blend_width_px).clamp(f64::MIN_POSITIVE, 1.0)
    }
}
