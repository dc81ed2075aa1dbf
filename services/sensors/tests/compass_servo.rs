//! Compass noise and bias; servo rate limit and end stops.

use crate::common;
use common::ns;
use sailbench_params::ShippedFile;
use sailbench_sensors::{Compass, CompassParams, SensorsParams, Servo};

fn compass(noise: f64, bias: f64, step: f64, at_s: f64) -> Compass {
    Compass::new(
        CompassParams {
            noise_std_deg: noise,
            bias_deg: bias,
            bias_step_deg: step,
            bias_step_at_s: at_s,
        },
        11,
    )
}

#[test]
fn compass_noise_has_the_configured_mean_and_sigma() {
    let mut c = compass(2.0, 1.0, 0.0, 0.0);
    let n = 50_000;
    let errs: Vec<f64> = (0..n)
        .map(|i| c.step(ns(0.01 * i as f64), 30.0) - 30.0)
        .collect();
    let mean = errs.iter().sum::<f64>() / n as f64;
    let sd = (errs.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    println!("compass mean error {mean:.4} deg, sd {sd:.4} deg");
    assert!((mean - 1.0).abs() < 0.05, "mean {mean}");
    assert!((sd - 2.0).abs() < 0.05, "sd {sd}");
}

#[test]
fn compass_bias_steps_at_the_configured_time() {
    let mut c = compass(0.0, 0.5, 10.0, 20.0);
    assert_eq!(c.step(ns(19.99), 0.0), 0.5);
    assert_eq!(c.step(ns(20.0), 0.0), 10.5);
    assert_eq!(c.step(ns(100.0), 0.0), 10.5);
}

#[test]
fn compass_output_is_wrapped() {
    let mut c = compass(3.0, 0.0, 0.0, 0.0);
    for i in 0..10_000 {
        let h = c.step(ns(0.01 * i as f64), 179.0 + (i % 7) as f64 - 3.0 + 360.0);
        assert!(h > -180.0 && h <= 180.0, "{h}");
    }
    let mut c = compass(0.0, 5.0, 0.0, 0.0);
    assert_eq!(c.step(0, 178.0), -177.0);
}

#[test]
fn servo_slews_at_the_rate_limit_and_stops_at_the_command() {
    let p = SensorsParams::shipped().rudder_left;
    let mut s = Servo::new(p);
    let dt = 0.01;
    let mut t = 0.0;
    while s.state().angle_deg < 30.0 - 1e-9 {
        let st = s.step(dt, 30.0);
        assert!(st.rate_deg_s <= p.max_rate_deg_s + 1e-9);
        t += dt;
        assert!(t < 10.0, "never arrived");
    }
    let expected = 30.0 / p.max_rate_deg_s;
    println!("0 -> 30 deg in {t:.3} s (expected {expected:.3} s)");
    assert!((t - expected).abs() <= dt + 1e-9);
    let st = s.step(dt, 30.0);
    assert_eq!((st.angle_deg, st.rate_deg_s), (30.0, 0.0));
}

#[test]
fn servo_commands_are_clipped_to_the_end_stops() {
    let sp = SensorsParams::shipped();
    let mut r = Servo::new(sp.rudder_right);
    let mut s = Servo::new(sp.sail);
    for _ in 0..1000 {
        r.step(0.01, 75.0);
        s.step(0.01, -200.0);
    }
    assert_eq!(r.state().angle_deg, 40.0);
    assert_eq!(s.state().angle_deg, -90.0);
    for _ in 0..1000 {
        r.step(0.01, -75.0);
    }
    assert_eq!(r.state().angle_deg, -40.0);
    // A bad dt leaves the shaft still.
    assert_eq!(r.step(0.0, 10.0).angle_deg, -40.0);
    assert_eq!(r.step(f64::NAN, 10.0).rate_deg_s, 0.0);
}
