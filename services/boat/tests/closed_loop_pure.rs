//! The pure algorithms sail the paper's course in the physics, without the bus.

use sailbench_control::{
    CourseConfig, CourseController, CourseEvent, CourseInput, Fix, ForceMap as CtlMap, MotorConfig,
    MotorInput, PidConfig, PidInput, RudderPid, SailChooser, TackAssist,
};
use sailbench_physics::{force_map, BoatState, Controls, Params, World};

fn run(theta: f64, seed: u64, loops: u32) -> (Vec<f64>, u32, u32, f64) {
    let params = Params::paper_defaults();
    let map = force_map::generate(&params);
    let csv = map.to_csv("test");
    let chooser = SailChooser::new(CtlMap::from_csv_str(&csv, "generated").expect("map"));
    let course_cfg = CourseConfig {
        theta_deg: theta,
        ..CourseConfig::default()
    };
    let mut course = CourseController::new(course_cfg.clone());
    let mut pid = RudderPid::new(PidConfig::default());
    let motors = TackAssist::new(MotorConfig::default());
    let start = BoatState::at_rest(course_cfg.start_x_m, course_cfg.start_y_m, 90.0);
    let mut world = World::with_state(params, seed, start);
    let dt = params.env.sim.dt_s;
    let mut loop_times = Vec::new();
    let mut last_loop_t = 0.0;
    let mut walls = 0;
    let mut controls = Controls::default();
    let mut motor_on_s = 0.0;
    let steps = (600.0 / dt) as usize;
    for _ in 0..steps {
        let s = *world.state();
        let heading = s.heading_rad.to_degrees();
        let out = course.step(&CourseInput {
            fix: Some(Fix { x_m: s.x, y_m: s.y }),
            heading_deg: Some(heading),
        });
        for e in &out.events {
            if let CourseEvent::LoopDone { .. } = e {
                loop_times.push(world.time_s() - last_loop_t);
                last_loop_t = world.time_s();
            }
        }
        if out.loops_completed >= loops {
            break;
        }
        let p = pid.step(&PidInput::following(&out, heading), dt);
        let theta_s = sailbench_geometry::angle::wrap180(heading - course_cfg.wind_from_deg);
        let sail = chooser
            .choose_for_heading(theta_s)
            .map(|c| c.sail_angle_deg)
            .unwrap_or(controls.sail_deg);
        let m = motors.step(&MotorInput {
            tack: out.assist_side.filter(|_| out.tack_in_progress),
            setpoint_deg: out.setpoint_deg,
            heading_deg: Some(heading),
            heading_age_s: 0.0,
            fault: false,
        });
        if m.left_duty + m.right_duty > 0.0 {
            motor_on_s += dt;
        }
        controls = Controls {
            rudder_deg: p.rudder_deg,
            sail_deg: sail,
            motor_left: m.left_duty,
            motor_right: m.right_duty,
        };
        let rep = world.step(&controls);
        if rep.wall_contact.is_some() {
            walls += 1;
        }
    }
    (
        loop_times,
        course.step(&CourseInput::default()).tack_count,
        walls,
        motor_on_s,
    )
}

#[test]
#[ignore = "exploration: prints what the course looks like"]
fn explore() {
    for theta in [35.0, 40.0, 45.0, 50.0, 55.0] {
        let (lt, tacks, walls, mot) = run(theta, 1, 5);
        println!(
            "theta {theta}: loops {:?} tacks {tacks} wall-steps {walls} motor-on {mot:.1}s",
            lt.iter()
                .map(|t| (t * 10.0).round() / 10.0)
                .collect::<Vec<_>>()
        );
    }
}
