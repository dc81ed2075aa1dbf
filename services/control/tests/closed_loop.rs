//! All pieces composed as the bus adapters will compose them: course controller -> rudder PID
//! and tack-assist rule -> a toy boat -> back, with the power fed to the energy integrator and
//! the course events marking loops and tacks. Sim time only (no clock).

use sailbench_control::{
    Boundary, ControllerConfig, CourseController, CourseEvent, CourseInput, EnergyIntegrator, Fix,
    MotorInput, MotorSide, PidInput, RudderPid, TackAssist,
};
use sailbench_geometry::angle::wrap180;

const DT: f64 = 0.05;
const DT_NS: u64 = 50_000_000;
const SPEED: f64 = 0.5; // m/s
const K: f64 = 2.0; // yaw rate per rudder deg per m/s
const TAU: f64 = 0.4; // s
const MOTOR_YAW: f64 = 30.0; // deg/s at full duty
const BASE_W: f64 = 2.0;
const MOTOR_W: f64 = 10.0; // per unit duty

#[test]
fn two_loops_with_energy_per_loop_and_per_tack() {
    let cfg = ControllerConfig::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/params/controller.toml"
    ))
    .unwrap();
    let mut course = CourseController::new(cfg.course.clone());
    let mut pid = RudderPid::new(cfg.pid.clone());
    let assist = TackAssist::new(cfg.motor.clone());
    let mut energy = EnergyIntegrator::new();
    let (mut x, mut y, mut psi, mut r) = (cfg.course.start_x_m, cfg.course.start_y_m, 90.0, 0.0);
    let mut motor_on_steps = 0;
    let mut wrong_side_steps = 0;
    let mut t_ns = 0u64;
    let mut done = 0;
    for _ in 0..(1200.0 / DT) as usize {
        let out = course.step(&CourseInput {
            fix: Some(Fix { x_m: x, y_m: y }),
            heading_deg: Some(psi),
        });
        for e in &out.events {
            let b = match e {
                CourseEvent::LoopStart { .. } => Some(Boundary::LoopStart),
                CourseEvent::LoopDone { .. } => Some(Boundary::LoopEnd),
                CourseEvent::TackStart { .. } => Some(Boundary::TackStart),
                CourseEvent::TackEnd { .. } => Some(Boundary::TackEnd),
                CourseEvent::LegChange { .. } => None,
            };
            if let Some(b) = b {
                energy.mark(t_ns, b).unwrap();
            }
        }
        done = out.loops_completed;
        if done == 2 {
            break;
        }
        let rud = pid.step(&PidInput::following(&out, psi), DT);
        let m = assist.step(&MotorInput {
            tack: out.assist_side,
            setpoint_deg: out.setpoint_deg,
            heading_deg: Some(psi),
            heading_age_s: 0.0,
            fault: false,
        });
        if m.left_duty > 0.0 || m.right_duty > 0.0 {
            motor_on_steps += 1;
            let err = wrap180(out.setpoint_deg - psi);
            let turning_cw = m.left_duty > 0.0;
            if turning_cw != (err > 0.0) {
                wrong_side_steps += 1;
            }
            assert!(out.tack_in_progress);
            assert_eq!(
                out.assist_side,
                Some(if turning_cw {
                    MotorSide::Left
                } else {
                    MotorSide::Right
                })
            );
        }
        energy
            .push_sample(t_ns, BASE_W + MOTOR_W * (m.left_duty + m.right_duty))
            .unwrap();
        // Toy boat: rudder + motors -> yaw rate; constant speed along the heading.
        let motor_yaw = MOTOR_YAW * (m.left_duty - m.right_duty);
        r += DT * (-K * rud.rudder_deg * SPEED + motor_yaw - r) / TAU;
        psi = wrap180(psi + DT * r);
        let h = psi.to_radians();
        x += SPEED * h.sin() * DT;
        y += SPEED * h.cos() * DT;
        t_ns += DT_NS;
    }
    assert_eq!(done, 2, "two loops within 20 min of sim time");
    assert_eq!(wrong_side_steps, 0);
    assert!(motor_on_steps > 0);

    let loops = energy.loops();
    eprintln!("loops {loops:?}\ntacks {:?}", energy.tacks());
    assert_eq!(loops.len(), 2);
    let tacks = energy.tacks();
    assert!(tacks.len() >= 4, "{} tacks", tacks.len());
    for l in loops {
        let secs = (l.end_ns - l.start_ns) as f64 * 1e-9;
        assert!(l.energy_j > BASE_W * secs - 1e-9, "{l:?}");
    }
    // Tacks use the motor: more than the base load over their duration.
    let extra: f64 = tacks
        .iter()
        .map(|t| t.energy_j - BASE_W * (t.end_ns - t.start_ns) as f64 * 1e-9)
        .sum();
    let motor_j = MOTOR_W * cfg.motor.assist_duty * f64::from(motor_on_steps) * DT;
    assert!(
        (extra - motor_j).abs() < 1e-6,
        "extra {extra} vs motor {motor_j}"
    );
    let sum: f64 = loops.iter().map(|l| l.energy_j).sum();
    assert!((sum - energy.total_j()).abs() < 1e-9);
}
