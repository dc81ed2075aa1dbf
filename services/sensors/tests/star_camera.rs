//! Camera geometry: projection round trips, noise statistics, coverage.

use crate::common;
use common::star;
use proptest::prelude::*;
use sailbench_sensors::StarEmulator;

#[test]
fn noiseless_seamless_fix_is_exact() {
    let p = star(0.0, false, 0.0);
    let mut worst: f64 = 0.0;
    for ix in 0..=32 {
        for iy in 0..=48 {
            let (x, y) = (0.25 * ix as f64, 0.25 * iy as f64);
            // A fresh arena: frame 0 at t = 0, released after the latency.
            let mut e = StarEmulator::new(p.clone(), 1);
            let fixes = e.step(e.latency_ns(), x, y);
            assert_eq!(fixes.len(), 1, "no fix at ({x}, {y})");
            let f = fixes[0];
            worst = worst.max((f.x_m - x).abs()).max((f.y_m - y).abs());
        }
    }
    println!("worst error {worst:e} m");
    assert!(worst < 1e-9, "worst error {worst}");
}

#[test]
fn pixel_noise_rms_matches_the_configured_sigma() {
    let sigma_px = 2.0;
    let p = star(sigma_px, false, 0.0);
    let mut e = StarEmulator::new(p.clone(), 42);
    // A point seen by camera 3 only (x = 6.6 m is outside the x overlap
    // 2.8..5.2 m, y = 6 m outside the y overlaps): no blending.
    let (x, y) = (6.6, 6.0);
    let m_per_px = e.cameras()[3].metres_per_px();
    let expected_rms = sigma_px * m_per_px * 2f64.sqrt(); // 2-D radial RMS
    let mut sum2 = 0.0;
    let mut count = 0;
    for k in 0..5000u64 {
        for f in e.step(e.frame_time_ns(k) + e.latency_ns(), x, y) {
            assert_eq!(f.camera, 3);
            sum2 += (f.x_m - x).powi(2) + (f.y_m - y).powi(2);
            count += 1;
        }
    }
    let rms = (sum2 / count as f64).sqrt();
    println!("rms {rms:.5} m, expected {expected_rms:.5} m over {count} fixes");
    assert!(count > 4900);
    assert!(rms < 2.0 * expected_rms, "rms {rms} vs {expected_rms}");
    assert!(
        rms > 0.8 * expected_rms,
        "noise not applied: rms {rms} vs {expected_rms}"
    );
}

#[test]
fn boat_outside_every_view_gets_no_fix() {
    let mut e = StarEmulator::new(star(1.0, true, 0.0), 3);
    let mut got = 0;
    for k in 0..300u64 {
        got += e
            .step(e.frame_time_ns(k) + e.latency_ns(), -3.0, 14.0)
            .len();
    }
    assert_eq!(got, 0);
    // Just inside the pool is seen.
    let now = e.frame_time_ns(400);
    let _ = e.step(now, 0.05, 11.95);
    let out = e.step(now + e.latency_ns(), 0.05, 11.95);
    assert!(out.iter().any(|f| f.frame_id == 400), "corner not seen");
}

#[test]
fn edge_margin_hides_the_blob_near_the_image_border() {
    let p = star(0.0, false, 0.0);
    let e = StarEmulator::new(p.clone(), 0);
    let cam = &e.cameras()[0];
    let margin = p.detection.edge_margin_px;
    let (x, y) = cam.pixel_to_world(margin - 1.0, 480.0);
    let (u, v) = cam.world_to_pixel(x, y);
    assert!(!cam.detects(u, v, margin));
    let (x, y) = cam.pixel_to_world(margin + 1.0, 480.0);
    let (u, v) = cam.world_to_pixel(x, y);
    assert!(cam.detects(u, v, margin));
}

proptest! {
    #[test]
    fn world_pixel_world_round_trips_without_calibration_error(
        cam in 0usize..6, x in -1.0f64..9.0, y in -1.0f64..13.0,
    ) {
        let p = star(0.0, false, 0.0);
        let c = p.build_cameras()[cam];
        let (u, v) = c.world_to_pixel(x, y);
        let (bx, by) = c.pixel_to_world(u, v);
        prop_assert!((bx - x).abs() < 1e-9 && (by - y).abs() < 1e-9);
    }

    #[test]
    fn calibration_offset_shifts_the_world_point(cam in 0usize..6, x in 0.0f64..8.0, y in 0.0f64..12.0) {
        let p = star(0.0, true, 0.0);
        let c = p.build_cameras()[cam];
        let (u, v) = c.world_to_pixel(x, y);
        let (bx, by) = c.pixel_to_world(u, v);
        prop_assert!((bx - x - c.mount().calib_offset_x_m).abs() < 1e-9);
        prop_assert!((by - y - c.mount().calib_offset_y_m).abs() < 1e-9);
    }
}
