//! The fix stream: seams, drop-outs, latency and determinism.

use crate::common;
use common::{ns, star};
use sailbench_sensors::{Fix, StarEmulator};

/// Drives the boat along `path(t)` for `secs` at a 100 Hz caller step.
fn run(e: &mut StarEmulator, secs: f64, path: impl Fn(f64) -> (f64, f64)) -> Vec<(Fix, u64)> {
    let mut out = Vec::new();
    let steps = (secs * 100.0) as u64;
    for i in 0..=steps {
        let t = i * 10_000_000;
        let (x, y) = path(t as f64 * 1e-9);
        for f in e.step(t, x, y) {
            out.push((f, t));
        }
    }
    out
}

#[test]
fn track_stays_continuous_across_a_seam() {
    let sigma_px = 1.0;
    let p = star(sigma_px, true, 0.0);
    let mut e = StarEmulator::new(p.clone(), 9);
    let speed = 0.05; // m/s, slowly up the pool from camera 0 into camera 2
    let path = |t: f64| (1.5, 3.4 + speed * t);
    let fixes = run(&mut e, 24.0, path); // y from 3.4 to 4.6 m: the seam is 3.6..4.4
    let cams: std::collections::BTreeSet<u8> = fixes.iter().map(|(f, _)| f.camera).collect();
    assert!(
        cams.contains(&0) && cams.contains(&2),
        "cameras seen {cams:?}"
    );
    let c0 = p.cameras[0];
    let c2 = p.cameras[2];
    let seam = (c0.calib_offset_x_m - c2.calib_offset_x_m)
        .hypot(c0.calib_offset_y_m - c2.calib_offset_y_m);
    let sigma_m = sigma_px * e.cameras()[0].metres_per_px();
    let step_m = speed / p.timing.frame_rate_hz;
    let bound = seam + 5.0 * sigma_m * 2f64.sqrt() + step_m;
    let mut worst: f64 = 0.0;
    for w in fixes.windows(2) {
        let (a, b) = (w[0].0, w[1].0);
        assert_eq!(
            b.frame_id,
            a.frame_id + 1,
            "a frame is missing at y = {}",
            a.y_m
        );
        worst = worst.max((b.x_m - a.x_m).hypot(b.y_m - a.y_m));
    }
    println!("largest jump {worst:.4} m, bound {bound:.4} m (seam {seam:.4} m)");
    assert!(worst < bound, "jump {worst} > {bound}");
}

#[test]
fn seam_error_shows_as_a_step_between_cameras() {
    // Noiseless, no blending: the stitched position jumps by the calibration
    // difference where the boat leaves camera 0's view for camera 2's alone.
    let mut p = star(0.0, true, 0.0);
    p.detection.blend_width_px = 0.0;
    let mut e = StarEmulator::new(p.clone(), 0);
    let fixes = run(&mut e, 40.0, |t| (1.5, 3.0 + 0.05 * t));
    let errs: Vec<f64> = fixes
        .iter()
        .map(|(f, t)| f.y_m - (3.0 + 0.05 * (*t - e.latency_ns()) as f64 * 1e-9))
        .collect();
    let (first, last) = (errs[0], errs[errs.len() - 1]);
    println!("y error in camera 0 {first:.4} m, in camera 2 {last:.4} m");
    assert!((first - p.cameras[0].calib_offset_y_m).abs() < 2e-3);
    assert!((last - p.cameras[2].calib_offset_y_m).abs() < 2e-3);
}

#[test]
fn dropout_rate_matches_the_configured_probability() {
    let prob = 0.1;
    let mut e = StarEmulator::new(star(1.0, true, prob), 5);
    let frames = 20_000u64;
    let mut got = 0u64;
    for k in 0..frames {
        got += e.step(e.frame_time_ns(k) + e.latency_ns(), 4.0, 6.0).len() as u64;
    }
    let rate = 1.0 - got as f64 / frames as f64;
    let sd = (prob * (1.0 - prob) / frames as f64).sqrt();
    println!("drop-out rate {rate:.4} (configured {prob}, 1 sd {sd:.4})");
    assert!((rate - prob).abs() < 4.0 * sd, "rate {rate}");
}

#[test]
fn fixes_carry_capture_time_and_are_released_after_the_latency() {
    let p = star(1.0, true, 0.0);
    let mut e = StarEmulator::new(p.clone(), 2);
    let lat = e.latency_ns();
    assert_eq!(lat, ns(p.timing.latency_ms * 1e-3));
    // Capture frame 0 at t = 0, then step just before and exactly at release.
    assert!(e.step(0, 4.0, 6.0).is_empty());
    assert!(e.step(lat - 1, 4.0, 6.0).is_empty());
    let out = e.step(lat, 4.0, 6.0);
    assert_eq!(out[0].frame_id, 0);
    assert_eq!(out[0].time_ns, 0);
    // Over a run, every fix is released no earlier than its due time and no
    // later than one caller step after it; capture times are the frame clock.
    let fixes = run(&mut e, 10.0, |_| (4.0, 6.0));
    let period = 1e9 / p.timing.frame_rate_hz;
    for (f, released_at) in &fixes {
        assert_eq!(f.time_ns, (f64::from(f.frame_id) * period).round() as u64);
        let due = f.time_ns + lat;
        assert!(*released_at >= due && *released_at < due + 10_000_000);
    }
    assert!(fixes.len() > 290);
}

#[test]
fn same_seed_gives_identical_fixes() {
    let p = star(1.5, true, 0.05);
    let path = |t: f64| (0.5 + 0.3 * t, 0.5 + 0.45 * t);
    let a = run(&mut StarEmulator::new(p.clone(), 77), 20.0, path);
    let b = run(&mut StarEmulator::new(p.clone(), 77), 20.0, path);
    let c = run(&mut StarEmulator::new(p, 78), 20.0, path);
    assert_eq!(a.len(), b.len());
    for ((fa, _), (fb, _)) in a.iter().zip(&b) {
        assert_eq!(fa.x_m.to_bits(), fb.x_m.to_bits());
        assert_eq!(fa.y_m.to_bits(), fb.y_m.to_bits());
        assert_eq!(
            (fa.frame_id, fa.camera, fa.time_ns),
            (fb.frame_id, fb.camera, fb.time_ns)
        );
        assert_eq!(fa.quality.to_bits(), fb.quality.to_bits());
    }
    assert!(a.iter().zip(&c).any(|((fa, _), (fc, _))| fa.x_m != fc.x_m));
}
