//! The paper's PID test (section II-B, Fig. 3) against a first-order yaw model: the boat is
//! released at 0.7 m/s with its heading 90 deg off the setpoint. The paper reports the heading
//! reaching ~80 deg of the change quickly, then the rest slowly and smoothly.
//!
//! Model (inside the test, not part of the crate): yaw rate r (deg/s, clockwise) follows
//! `tau * dr/dt = -k * rudder * speed + wind - r`, `dpsi/dt = r`. The rudder sign is the
//! conventions' (positive turns the bow to port, hence the minus). `wind` is a constant yaw
//! disturbance against the turn, the wind torque the paper says P and D alone cannot beat.

use sailbench_control::{PidConfig, PidInput, RudderBase, RudderPid};

const DT: f64 = 0.05;
const SPEED: f64 = 0.7;
const K: f64 = 2.0; // deg/s of yaw rate per deg of rudder per m/s
const TAU: f64 = 0.4; // s
const WIND: f64 = -10.0; // deg/s, against the clockwise turn

struct Run {
    t: Vec<f64>,
    heading: Vec<f64>,
    rudder: Vec<f64>,
}

fn simulate(cfg: PidConfig, seconds: f64) -> Run {
    let mut pid = RudderPid::new(cfg);
    let (setpoint, mut psi, mut r) = (90.0, 0.0, 0.0);
    let mut run = Run {
        t: vec![],
        heading: vec![],
        rudder: vec![],
    };
    let n = (seconds / DT) as usize;
    for i in 0..n {
        let out = pid.step(
            &PidInput {
                setpoint_deg: setpoint,
                heading_deg: psi,
                base: RudderBase::Middle,
            },
            DT,
        );
        run.t.push(i as f64 * DT);
        run.heading.push(psi);
        run.rudder.push(out.rudder_deg);
        r += DT * (-K * out.rudder_deg * SPEED + WIND - r) / TAU;
        psi += DT * r;
    }
    run
}

fn first_time(run: &Run, pred: impl Fn(f64) -> bool) -> Option<f64> {
    run.t
        .iter()
        .zip(&run.heading)
        .find(|(_, &h)| pred(h))
        .map(|(&t, _)| t)
}

#[test]
fn released_90_off_reaches_80_quickly_then_settles_smoothly() {
    let run = simulate(PidConfig::default(), 60.0);
    let t80 = first_time(&run, |h| h >= 80.0 * 0.9).expect("never reached 72 deg");
    let t_fast = first_time(&run, |h| h >= 78.0).expect("never reached 78 deg");
    let t_settle = first_time(&run, |h| (h - 90.0).abs() <= 1.0).expect("never within 1 deg");
    let max = run.heading.iter().cloned().fold(f64::MIN, f64::max);
    let last = *run.heading.last().unwrap();
    eprintln!("t72={t80:.2} t78={t_fast:.2} t89={t_settle:.2} max={max:.2} last={last:.3}");

    // ~80 deg of the change quickly.
    assert!(t_fast < 5.0, "78 deg only after {t_fast} s");
    // The rest slowly: the last 11 deg take longer than the first 78.
    assert!(
        t_settle - t_fast > t_fast,
        "settled too fast: {t_fast} then {t_settle}"
    );
    // No overshoot beyond a few degrees.
    assert!(max < 93.0, "overshoot to {max}");
    // Converges (the integral beats the wind torque).
    assert!((last - 90.0).abs() < 0.5, "final heading {last}");
    // Smooth: once past 78 deg the heading never falls back below 75.
    let i78 = run.heading.iter().position(|&h| h >= 78.0).unwrap();
    assert!(run.heading[i78..].iter().all(|&h| h > 75.0));
    // The rudder stays within the 40 deg limit and uses it at the start.
    assert!(run.rudder.iter().all(|r| r.abs() <= 40.0));
    assert_eq!(run.rudder[0], -40.0);
}

#[test]
fn without_integral_the_wind_leaves_a_steady_error() {
    // Guards the meaning of the test above: P and D alone stop short of the setpoint.
    let run = simulate(
        PidConfig {
            ki: 0.0,
            ..PidConfig::default()
        },
        60.0,
    );
    let last = *run.heading.last().unwrap();
    assert!(last < 88.0 && last > 75.0, "final heading {last}");
}
