//! Scripted tracks walking the paper's course (section III) through the course controller.
//!
//! The script is built from the bar geometry alone (corners computed here, independent of the
//! controller), densified to 5 cm steps, with the boat turning on the spot at each corner.

use sailbench_control::{
    CourseConfig, CourseController, CourseEvent, CourseInput, Fix, Leg, LoopEnd, MotorSide,
    RudderBase, Tack,
};
use sailbench_geometry::angle::{bearing_deg, wrap180};

type Pt = (f64, f64, f64); // x, y, heading

const STEP: f64 = 0.05;
const OVER: f64 = 0.05; // how far the script goes past each bar

fn unit(h: f64) -> (f64, f64) {
    let r = h.to_radians();
    (r.sin(), r.cos())
}

/// Straight run from `p` along heading `h` until `stop(x, y)` holds; returns the points.
fn run(track: &mut Vec<Pt>, h: f64, stop: impl Fn(f64, f64) -> bool) {
    let (mut x, mut y, _) = *track.last().unwrap();
    let (ux, uy) = unit(h);
    for _ in 0..10_000 {
        x += ux * STEP;
        y += uy * STEP;
        track.push((x, y, h));
        if stop(x, y) {
            return;
        }
    }
    panic!("run never stopped");
}

/// Turning on the spot from the current heading to `to`, the short way, 10 deg per point.
fn turn(track: &mut Vec<Pt>, to: f64) {
    let (x, y, h) = *track.last().unwrap();
    let d = wrap180(to - h);
    let n = (d.abs() / 10.0).ceil().max(1.0) as usize;
    for i in 1..=n {
        track.push((x, y, wrap180(h + d * i as f64 / n as f64)));
    }
}

/// Inserts fix noise across the line just crossed: `jitter(x, y)` -> the points to insert.
fn jitter(track: &mut Vec<Pt>, offsets: &[(f64, f64)]) {
    let (x, y, h) = *track.last().unwrap();
    for &(dx, dy) in offsets {
        track.push((x + dx, y + dy, h));
    }
    track.push((x, y, h));
}

/// The script plus the events a correct controller must emit, derived from the geometry.
struct Script {
    track: Vec<Pt>,
    expect: Vec<CourseEvent>,
    tacks: u32,
    loops: u32,
    /// The return bearing of a turn at the upper bar through the wind, until it is turned.
    upper_tack: Option<f64>,
    /// Turns at the upper bar through the wind (assisted, not counted as tacks).
    through_the_wind: u32,
}

impl Script {
    fn new(c: &CourseConfig) -> Self {
        Self {
            track: vec![(c.start_x_m, c.start_y_m, 90.0)],
            expect: vec![CourseEvent::LoopStart { loop_index: 0 }],
            tacks: 0,
            loops: 0,
            upper_tack: None,
            through_the_wind: 0,
        }
    }

    fn leg(&mut self, from: Leg, to: Leg) {
        self.expect.push(CourseEvent::LegChange { from, to });
    }

    fn tack(&mut self, from: Leg, to: Tack) {
        let (leg, side) = match to {
            Tack::Left => (Leg::CloseHauledLeft, MotorSide::Right),
            Tack::Right => (Leg::CloseHauledRight, MotorSide::Left),
        };
        self.leg(from, leg);
        self.tacks += 1;
        self.expect.push(CourseEvent::TackStart {
            tack_number: self.tacks,
            to,
            side,
        });
    }

    fn tack_done(&mut self) {
        self.expect.push(CourseEvent::TackEnd {
            tack_number: self.tacks,
            completed: true,
        });
    }
}

/// One loop of the course from the start point; `noisy` adds fix jitter at every bar.
/// The geometry these scripted tracks were drawn for (bars at x 1, 4, 7 and y 1, 11, start
/// at (2, 2)); the course logic is the same for any geometry.
fn track_course() -> CourseConfig {
    CourseConfig {
        left_bar_x_m: 1.0,
        middle_bar_x_m: 4.0,
        right_bar_x_m: 7.0,
        upper_bar_y_m: 11.0,
        lower_bar_y_m: 1.0,
        start_x_m: 2.0,
        start_y_m: 2.0,
        ..CourseConfig::default()
    }
}

fn one_loop(c: &CourseConfig, s: &mut Script, noisy: bool) {
    let th = c.theta_deg;
    let xj: &[(f64, f64)] = if noisy {
        &[
            (-0.08, 0.0),
            (0.03, 0.0),
            (-0.1, 0.0),
            (0.06, 0.0),
            (-0.07, 0.0),
        ]
    } else {
        &[]
    };
    let yj: &[(f64, f64)] = if noisy {
        &[(0.0, -0.08), (0.0, 0.03), (0.0, -0.1), (0.0, 0.06)]
    } else {
        &[]
    };
    // Beam reach to the right bar.
    turn(&mut s.track, 90.0);
    run(&mut s.track, 90.0, |x, _| x >= c.right_bar_x_m + OVER);
    jitter(&mut s.track, xj);
    s.tack(Leg::BeamReach, Tack::Left);
    // Tacking up between the right and middle bars until the upper bar.
    let top = c.upper_bar_y_m + OVER;
    let mut heading = -th;
    loop {
        turn(&mut s.track, heading);
        s.tack_done(); // the on-the-spot turn ends well within 30 deg of the setpoint
        let here = if heading < 0.0 {
            run(&mut s.track, heading, |x, y| {
                x <= c.middle_bar_x_m - OVER || y >= top
            });
            Leg::CloseHauledLeft
        } else {
            run(&mut s.track, heading, |x, y| {
                x >= c.right_bar_x_m + OVER || y >= top
            });
            Leg::CloseHauledRight
        };
        let (_, y, _) = *s.track.last().unwrap();
        if y >= top {
            // The fix the controller acts on: the first one on or past the upper bar.
            let at = s.track.len()
                - s.track
                    .iter()
                    .rev()
                    .take_while(|p| p.1 >= c.upper_bar_y_m)
                    .count();
            let (x, y, _) = s.track[at];
            let mid = (c.left_bar_x_m, 0.5 * (c.lower_bar_y_m + c.upper_bar_y_m));
            let a1 = bearing_deg((x, y), mid);
            jitter(&mut s.track, yj);
            s.leg(here, Leg::ReturnToLeftBar);
            // The short way onto a1 through the wind (from 0): clockwise from a negative
            // heading or counter-clockwise from a positive one, by more than the heading.
            let d = wrap180(a1 - heading);
            if d * heading < 0.0 && d.abs() > heading.abs() {
                s.upper_tack = Some(a1);
                s.through_the_wind += 1;
            }
            break;
        }
        jitter(&mut s.track, xj);
        heading = -heading;
        s.tack(here, Tack::of_theta_s(heading));
    }
    // Toward the left bar's midpoint, then toward the start.
    let (x, y, _) = *s.track.last().unwrap();
    let mid = (c.left_bar_x_m, 0.5 * (c.lower_bar_y_m + c.upper_bar_y_m));
    let a1 = bearing_deg((x, y), mid);
    turn(&mut s.track, s.upper_tack.take().unwrap_or(a1));
    run(&mut s.track, a1, |x, _| x <= c.left_bar_x_m - OVER);
    jitter(&mut s.track, xj);
    s.leg(Leg::ReturnToLeftBar, Leg::ReturnToStart);
    let (x, y, _) = *s.track.last().unwrap();
    let a2 = bearing_deg((x, y), (c.start_x_m, c.start_y_m));
    turn(&mut s.track, a2);
    let (sx, sy, r) = (c.start_x_m, c.start_y_m, c.start_radius_m);
    run(&mut s.track, a2, |x, y| (x - sx).hypot(y - sy) <= r - OVER);
    s.expect.push(CourseEvent::LoopDone {
        loop_index: s.loops,
        reason: LoopEnd::StartPoint,
    });
    s.loops += 1;
    s.expect.push(CourseEvent::LoopStart {
        loop_index: s.loops,
    });
    s.leg(Leg::ReturnToStart, Leg::BeamReach);
}

fn script(c: &CourseConfig, loops: usize, noisy: bool) -> Script {
    let mut s = Script::new(c);
    for _ in 0..loops {
        one_loop(c, &mut s, noisy);
    }
    s
}

struct Drive {
    events: Vec<CourseEvent>,
    /// Steps on the way to the left bar with a motor assisting.
    assisted_return_steps: usize,
    last_loop_index: u32,
    last_tack_count: u32,
}

fn drive(c: &CourseConfig, track: &[Pt]) -> Drive {
    let mut ctl = CourseController::new(c.clone());
    let mut events = vec![];
    let mut assisted_return_steps = 0;
    let mut out = None;
    for &(x, y, h) in track {
        let o = ctl.step(&CourseInput {
            fix: Some(Fix { x_m: x, y_m: y }),
            heading_deg: Some(h),
        });
        check_outputs(c, &o);
        if o.leg == Leg::ReturnToLeftBar && o.tack_in_progress {
            assisted_return_steps += 1;
        }
        events.extend(o.events.iter().copied());
        out = Some(o);
    }
    let o = out.unwrap();
    Drive {
        events,
        assisted_return_steps,
        last_loop_index: o.loop_index,
        last_tack_count: o.tack_count,
    }
}

/// Per-step invariants: setpoint, base and assist side follow the leg.
fn check_outputs(c: &CourseConfig, o: &sailbench_control::CourseOutput) {
    let th = c.theta_deg;
    match o.leg {
        Leg::BeamReach => {
            assert_eq!(o.setpoint_deg, 90.0);
            assert_eq!(o.rudder_base, RudderBase::Middle);
        }
        Leg::CloseHauledRight => {
            assert_eq!(o.setpoint_deg, th);
            assert_eq!(o.rudder_base, RudderBase::Left);
        }
        Leg::CloseHauledLeft => {
            assert_eq!(o.setpoint_deg, -th);
            assert_eq!(o.rudder_base, RudderBase::Right);
        }
        Leg::ReturnToLeftBar => assert_eq!(o.rudder_base, RudderBase::Middle),
        Leg::ReturnToStart => {
            assert_eq!(o.rudder_base, RudderBase::Middle);
            assert!(!o.tack_in_progress);
        }
    }
    assert_eq!(o.tack_in_progress, o.assist_side.is_some());
    if let Some(side) = o.assist_side {
        // Onto a setpoint left of the wind the right motor turns the bow.
        let want = if o.setpoint_deg < 0.0 {
            MotorSide::Right
        } else {
            MotorSide::Left
        };
        assert_eq!(side, want, "{o:?}");
    }
}

#[test]
fn scripted_track_drives_every_transition_in_order() {
    let c = track_course();
    let s = script(&c, 3, false);
    // Hand check of the oracle for loop 0 (theta 40, 5 cm overshoot): right bar at y = 2,
    // middle bar at y ~ 5.8, right bar at y ~ 9.5, upper bar during the left tack.
    let loop0 = s
        .expect
        .iter()
        .take_while(|e| !matches!(e, CourseEvent::LoopDone { .. }))
        .filter(|e| matches!(e, CourseEvent::TackStart { .. }))
        .count();
    assert_eq!(loop0, 3);
    let d = drive(&c, &s.track);
    assert_eq!(d.events, s.expect);
    assert_eq!(d.last_loop_index, 3);
    assert_eq!(d.last_tack_count, s.tacks);
}

#[test]
fn noise_at_every_bar_does_not_double_trigger() {
    let c = track_course();
    let clean = script(&c, 2, false);
    let noisy = script(&c, 2, true);
    assert!(noisy.track.len() > clean.track.len());
    assert_eq!(noisy.expect, clean.expect);
    let d = drive(&c, &noisy.track);
    assert_eq!(d.events, clean.expect);
    // The sequencing alone already prevents it: the same holds with no hysteresis.
    let c0 = CourseConfig {
        bar_hysteresis_m: 0.0,
        ..c.clone()
    };
    assert_eq!(drive(&c0, &noisy.track).events, clean.expect);
}

#[test]
fn other_thetas_walk_the_course_too() {
    // The upper bar is met in the left or in the right tack depending on theta (the paper's
    // green and pink tracks); both must occur over these thetas.
    let mut upper_from = std::collections::HashSet::new();
    let mut through_the_wind = 0;
    for theta in [35.0, 45.0, 50.0, 55.0] {
        let c = CourseConfig {
            theta_deg: theta,
            ..track_course()
        };
        let s = script(&c, 2, false);
        let d = drive(&c, &s.track);
        assert_eq!(d.events, s.expect, "theta {theta}");
        // A motor turns the boat through the wind at the upper bar exactly when the
        // geometry says the short way onto alpha1 goes through it.
        assert_eq!(
            d.assisted_return_steps > 0,
            s.through_the_wind > 0,
            "theta {theta}"
        );
        through_the_wind += s.through_the_wind;
        for e in &s.expect {
            if let CourseEvent::LegChange {
                from,
                to: Leg::ReturnToLeftBar,
            } = e
            {
                upper_from.insert(*from);
            }
        }
    }
    assert!(upper_from.contains(&Leg::CloseHauledLeft));
    assert!(upper_from.contains(&Leg::CloseHauledRight));
    // Reaching the upper bar on +theta near the right bar, the short way onto alpha1 is
    // through the wind.
    assert!(through_the_wind > 0);
}

fn step(ctl: &mut CourseController, x: f64, y: f64, h: f64) -> sailbench_control::CourseOutput {
    ctl.step(&CourseInput {
        fix: Some(Fix { x_m: x, y_m: y }),
        heading_deg: Some(h),
    })
}

/// The events of a step that ends tack `tack_number`, completed.
fn tack_ended(tack_number: u32) -> Vec<CourseEvent> {
    vec![CourseEvent::TackEnd {
        tack_number,
        completed: true,
    }]
}

/// The events of a step that changes the leg `from` -> `to`.
fn leg_changed(from: Leg, to: Leg) -> Vec<CourseEvent> {
    vec![CourseEvent::LegChange { from, to }]
}

#[test]
fn first_turn_from_beam_reach_counts_as_a_tack() {
    let mut ctl = CourseController::new(track_course());
    let o = step(&mut ctl, 2.0, 2.0, 90.0);
    assert_eq!(o.events, vec![CourseEvent::LoopStart { loop_index: 0 }]);
    assert_eq!(
        (o.leg, o.tack_count, o.tack_in_progress),
        (Leg::BeamReach, 0, false)
    );
    let o = step(&mut ctl, 7.0, 2.0, 90.0);
    assert_eq!(o.leg, Leg::CloseHauledLeft);
    assert_eq!(o.tack_count, 1);
    assert_eq!(o.assist_side, Some(MotorSide::Right));
    // Still 31 deg off: in progress; 29 deg off: ended.
    assert!(step(&mut ctl, 7.0, 2.0, -9.0).tack_in_progress);
    let o = step(&mut ctl, 7.0, 2.0, -11.0);
    assert!(!o.tack_in_progress);
    assert_eq!(o.events, tack_ended(1));
}

#[test]
fn lost_fix_holds_the_setpoint_and_heading_still_ends_the_tack() {
    let mut ctl = CourseController::new(track_course());
    step(&mut ctl, 2.0, 2.0, 90.0);
    let before = step(&mut ctl, 7.05, 2.0, 90.0);
    assert_eq!(before.setpoint_deg, -40.0);
    for h in [80.0, 40.0, 0.0] {
        let o = ctl.step(&CourseInput {
            fix: None,
            heading_deg: Some(h),
        });
        assert_eq!((o.leg, o.setpoint_deg), (Leg::CloseHauledLeft, -40.0));
        assert!(o.tack_in_progress);
    }
    // A NaN fix is no fix: it must not reach the middle-bar test.
    let o = ctl.step(&CourseInput {
        fix: Some(Fix {
            x_m: f64::NAN,
            y_m: 5.0,
        }),
        heading_deg: Some(-20.0),
    });
    assert_eq!(o.leg, Leg::CloseHauledLeft);
    assert!(!o.tack_in_progress, "heading -20 is within 30 of -40");
    // No heading: a tack in progress stays in progress.
    let o = step(&mut ctl, 3.9, 5.0, -40.0);
    assert_eq!(o.leg, Leg::CloseHauledRight);
    let o = ctl.step(&CourseInput {
        fix: None,
        heading_deg: None,
    });
    assert!(o.tack_in_progress);
}

/// Released on the beam reach at (2, 2), then at the right bar, where the first tack
/// (onto -40) begins.
fn tacking_at_the_right_bar() -> CourseController {
    let mut ctl = CourseController::new(track_course());
    step(&mut ctl, 2.0, 2.0, 90.0);
    step(&mut ctl, 7.05, 2.0, 90.0);
    ctl
}

#[test]
fn upper_bar_during_a_tack_turns_its_motor_toward_the_return_bearing() {
    let mut ctl = tacking_at_the_right_bar();
    step(&mut ctl, 7.0, 2.0, -40.0);
    // Tack 2 onto +40 at the middle bar, assisted by the left motor (bow to starboard).
    let o = step(&mut ctl, 3.95, 10.9, -40.0);
    assert_eq!(
        (o.leg, o.assist_side),
        (Leg::CloseHauledRight, Some(MotorSide::Left))
    );
    // The upper bar with the heading still left of the wind: alpha1 is on the other side of
    // the bow, away from the wind, so the same tack goes on with the right motor.
    let o = step(&mut ctl, 3.95, 11.0, -30.0);
    assert_eq!(o.leg, Leg::ReturnToLeftBar);
    assert_eq!(
        o.events,
        leg_changed(Leg::CloseHauledRight, Leg::ReturnToLeftBar)
    );
    // alpha1: from (3.95, 11) toward (1, 6).
    let want = bearing_deg((3.95, 11.0), (1.0, 6.0));
    assert!((o.setpoint_deg - want).abs() < 1e-12);
    assert!(want < -90.0 && want > -180.0);
    assert_eq!((o.tack_count, o.assist_side), (2, Some(MotorSide::Right)));
    // It ends, completed, once within 30 deg of alpha1.
    let o = step(&mut ctl, 3.9, 11.0, want + 20.0);
    assert_eq!(o.events, tack_ended(2));
}

/// Two tacks in, on +40 just below the upper bar at x 6.5, the second tack completed.
fn on_the_right_tack_below_the_upper_bar() -> CourseController {
    let mut ctl = tacking_at_the_right_bar();
    step(&mut ctl, 3.95, 5.0, -40.0);
    let o = step(&mut ctl, 6.5, 10.9, 40.0);
    assert_eq!(
        (o.leg, o.tack_count, o.tack_in_progress),
        (Leg::CloseHauledRight, 2, false)
    );
    ctl
}

#[test]
fn upper_bar_on_the_right_tack_turns_through_the_wind_assisted_not_counted() {
    let mut ctl = on_the_right_tack_below_the_upper_bar();
    // alpha1 from (6.5, 11) toward (1, 6) is about -132: the short way from +40 is 172 deg
    // counter-clockwise, through the wind.
    let o = step(&mut ctl, 6.5, 11.0, 40.0);
    let want = bearing_deg((6.5, 11.0), (1.0, 6.0));
    assert!(wrap180(want - 40.0) < -140.0, "{want}");
    assert_eq!(o.setpoint_deg, want);
    assert_eq!(
        o.events,
        leg_changed(Leg::CloseHauledRight, Leg::ReturnToLeftBar)
    );
    assert_eq!((o.tack_count, o.assist_side), (2, Some(MotorSide::Right)));
    // Assisted until within 30 deg of alpha1, like a tack, and no tack event.
    let o = step(&mut ctl, 6.45, 11.0, -90.0);
    assert!(o.tack_in_progress);
    let o = step(&mut ctl, 6.4, 10.95, want + 25.0);
    assert_eq!(o.events, vec![]);
    assert_eq!((o.tack_count, o.assist_side), (2, None));
    // Without a heading the boat counts as on +theta: the same turn.
    let mut ctl = on_the_right_tack_below_the_upper_bar();
    let o = ctl.step(&CourseInput {
        fix: Some(Fix {
            x_m: 6.5,
            y_m: 11.0,
        }),
        heading_deg: None,
    });
    assert_eq!((o.tack_count, o.assist_side), (2, Some(MotorSide::Right)));
    // An assist still on at the left bar ends there.
    let o = step(&mut ctl, 0.95, 8.0, 40.0);
    assert_eq!(o.leg, Leg::ReturnToStart);
    assert_eq!((o.tack_count, o.assist_side), (2, None));
}

#[test]
fn upper_bar_mid_tack_through_the_wind_carries_the_tack_on() {
    let mut ctl = tacking_at_the_right_bar();
    step(&mut ctl, 3.95, 5.0, -40.0);
    // Tack 3, onto -40 at the right bar, assisted by the right motor; the heading is still
    // right of the wind when the upper bar comes.
    let o = step(&mut ctl, 7.05, 10.9, 40.0);
    assert_eq!((o.tack_count, o.assist_side), (3, Some(MotorSide::Right)));
    let o = step(&mut ctl, 7.0, 11.0, 15.0);
    assert_eq!(
        o.events,
        leg_changed(Leg::CloseHauledLeft, Leg::ReturnToLeftBar)
    );
    assert_eq!((o.tack_count, o.assist_side), (3, Some(MotorSide::Right)));
    let o = step(&mut ctl, 7.0, 11.0, o.setpoint_deg + 29.0);
    assert_eq!(o.events, tack_ended(3));
}

#[test]
fn lower_bar_ends_the_loop_too() {
    let mut ctl = tacking_at_the_right_bar();
    step(&mut ctl, 6.0, 11.05, -40.0);
    step(&mut ctl, 0.95, 6.0, -140.0);
    let o = step(&mut ctl, 4.0, 0.99, 160.0);
    assert_eq!(
        o.events,
        vec![
            CourseEvent::LoopDone {
                loop_index: 0,
                reason: LoopEnd::LowerBar
            },
            CourseEvent::LoopStart { loop_index: 1 },
            CourseEvent::LegChange {
                from: Leg::ReturnToStart,
                to: Leg::BeamReach
            }
        ]
    );
    assert_eq!((o.loop_index, o.loops_completed), (1, 1));
    assert_eq!(o.setpoint_deg, 90.0);
}

#[test]
fn setpoints_follow_the_wind_direction() {
    let c = CourseConfig {
        wind_from_deg: 10.0,
        ..track_course()
    };
    let mut ctl = CourseController::new(c);
    assert_eq!(step(&mut ctl, 2.0, 2.0, 100.0).setpoint_deg, 100.0);
    assert_eq!(step(&mut ctl, 7.05, 2.0, 100.0).setpoint_deg, -30.0);
    assert_eq!(step(&mut ctl, 3.95, 5.0, -30.0).setpoint_deg, 50.0);
}

#[test]
fn boat_already_past_the_right_bar_at_release_tacks_at_once() {
    let mut ctl = CourseController::new(track_course());
    let o = step(&mut ctl, 7.5, 2.0, 90.0);
    assert_eq!(o.leg, Leg::CloseHauledLeft);
    assert_eq!(o.tack_count, 1);
    // Jitter back and forth across the bar: still one tack.
    for x in [6.9, 7.1, 6.95, 7.2] {
        assert_eq!(step(&mut ctl, x, 2.2, -40.0).tack_count, 1);
    }
}
