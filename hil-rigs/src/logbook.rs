//! What each tack and leg of a run cost: the run's logbook, kept step by step from what the
//! report sees (the true pose, the course controller's state), held in the run record and
//! written by a campaign beside it as `tacks.csv` and `legs.csv`.
//!
//! The definitions are fixed here, before any sweep was looked at through them (see
//! `docs/mechanism.md`, "What counts as what"):
//! - a **turn** is a tack of the course controller: its setpoint switched onto `±θ` at the right
//!   or middle bar, from the other close-hauled setpoint or from the beam reach (the first turn
//!   of a loop, at the right bar); a **θ switch** is a turn from `+θ` to `−θ` or back, so a loop
//!   has one turn more than θ switches whenever it reaches the right bar from the beam reach;
//! - a tack's **motor-off** is the step its assist ends (the heading error under the course's
//!   `tack_end_error_deg`); it has none when the next tack or the upper bar cuts it short;
//! - it has **settled** at the first step after motor-off with the heading error under
//!   [`LogbookOptions::settle_band_deg`]; it is over then, or when its leg ends first;
//! - its **ground to windward** is the gain along the wind's FROM direction (the course's
//!   `wind_from_deg`) from its start until it is over;
//! - it was **in irons** when, for longer than [`LogbookOptions::in_irons_s`] without a break,
//!   the boat was slower than the stall speed with its bow within [`LogbookOptions::no_go_deg`]
//!   of the wind;
//! - the boat is **stopped** below [`LogbookOptions::stop_speed_m_s`]; a **stop event** is a
//!   span stopped for at least [`LogbookOptions::stop_min_s`] on a close-hauled leg (the paper's
//!   "sometimes stops during sailing close-hauled");
//! - **leeway** is the course through the water minus the heading, `atan2(sway, surge)`, its
//!   mean over the leg's steps faster than the stop speed (the pool has no current, so through
//!   the water is over the ground).

use sailbench_bus_schema::Leg;
use sailbench_geometry::angle::wrap180;
use serde::{Deserialize, Serialize};

/// Per-tack file beside the run record.
pub const TACKS_FILE: &str = "tacks.csv";
/// Per-leg file beside the run record.
pub const LEGS_FILE: &str = "legs.csv";

/// The thresholds of the definitions above.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LogbookOptions {
    /// The stall speed, m/s (the report's `stall_speed_m_s`).
    pub stall_speed_m_s: f64,
    /// Below this speed the boat is stopped, m/s. Definition: a quarter of the shipped stall
    /// speed (0.2 m/s), about a tenth of the boat's close-hauled speed.
    pub stop_speed_m_s: f64,
    /// A stop shorter than this is not a stop event, s. Definition: about the time the boat
    /// takes to turn through 30° at its tack rate.
    pub stop_min_s: f64,
    /// A tack has settled when the heading error is under this, degrees. Definition: a third
    /// of the paper's 30° motor-off band.
    pub settle_band_deg: f64,
    /// The bow within this of the wind is in the no-go zone, degrees. Source: the paper (35° "is
    /// in the no-go zone of Hybrid Sailboat-II", section V).
    pub no_go_deg: f64,
    /// In irons once slow in the no-go zone this long without a break, s. Definition.
    pub in_irons_s: f64,
}

impl Default for LogbookOptions {
    fn default() -> Self {
        Self {
            stall_speed_m_s: 0.2,
            stop_speed_m_s: 0.05,
            stop_min_s: 1.0,
            settle_band_deg: 10.0,
            no_go_deg: 35.0,
            in_irons_s: 2.0,
        }
    }
}

/// Which kind of turn a tack was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TurnKind {
    /// From the beam reach onto `−θ` at the right bar.
    BeamReach,
    /// From `+θ` to `−θ` or back.
    ThetaSwitch,
}

/// The close-hauled tack turned onto, or that a beat ended on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// Setpoint `+θ`, heading right.
    Right,
    /// Setpoint `−θ`, heading left.
    Left,
}

impl Side {
    fn of(leg: Leg) -> Option<Self> {
        match leg {
            Leg::CloseHauledRight => Some(Side::Right),
            Leg::CloseHauledLeft => Some(Side::Left),
            _ => None,
        }
    }
}

/// One tack (a row of `tacks.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TackRecord {
    /// The tack's place in the run, from 0 (the course controller's tack number minus one).
    pub index: u32,
    /// Its energy, J: the power module's segment for it (none: the run ended first).
    pub energy_j: Option<f64>,
    /// Loop, from 0.
    pub loop_index: u32,
    /// Which turn it was.
    pub kind: TurnKind,
    /// The tack turned onto.
    pub to: Side,
    /// When it started, s of sim time.
    pub start_s: f64,
    /// Speed through the water at its start, m/s.
    pub entry_speed_m_s: f64,
    /// Time from its start to motor-off, s (none: cut short under motor).
    pub motor_s: Option<f64>,
    /// Speed at motor-off, m/s.
    pub motor_off_speed_m_s: Option<f64>,
    /// Time from motor-off until settled, s (none: its leg ended first).
    pub settle_s: Option<f64>,
    /// Lowest speed from its start until it was over, m/s.
    pub min_speed_m_s: f64,
    /// Ground made to windward from its start until it was over, m.
    pub windward_m: f64,
    /// The longest span slow in the no-go zone, s.
    pub irons_s: f64,
    /// Whether that span was longer than the in-irons time.
    pub in_irons: bool,
}

/// One leg of the course (a row of `legs.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LegRecord {
    /// Loop, from 0.
    pub loop_index: u32,
    /// The leg (a `Leg` name).
    pub leg: String,
    /// When it started, s of sim time.
    pub start_s: f64,
    /// How long it lasted, s.
    pub time_s: f64,
    /// Ground gained to windward over it, m.
    pub windward_m: f64,
    /// Mean leeway over its steps faster than the stop speed, degrees (none: no such step).
    pub leeway_deg: Option<f64>,
    /// Time stalled (close-hauled, out of a tack, under the stall speed), s.
    pub stall_s: f64,
    /// Time stopped, s.
    pub stop_s: f64,
    /// Stop events on it.
    pub stop_events: u32,
}

impl LegRecord {
    /// The tack of a close-hauled leg (none: another leg).
    pub fn close_hauled(&self) -> Option<Side> {
        match self.leg.as_str() {
            n if n == Leg::CloseHauledRight.name() => Some(Side::Right),
            n if n == Leg::CloseHauledLeft.name() => Some(Side::Left),
            _ => None,
        }
    }
}

/// What a loop adds to its record from the logbook.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopLog {
    /// `±θ` switches in the loop.
    pub theta_switches: u32,
    /// The tack the beat ended on (the leg at the upper bar).
    pub beat_end: Option<Side>,
    /// Time from the upper bar to the loop's end, s.
    pub return_s: f64,
    /// Stop events in the loop.
    pub stop_events: u32,
}

/// One step as the report saw it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Sim time, ns.
    pub t_ns: u64,
    /// Length of the step, s.
    pub dt_s: f64,
    /// Position, m.
    pub x_m: f64,
    /// Position, m.
    pub y_m: f64,
    /// Heading, degrees.
    pub heading_deg: f64,
    /// Surge speed, m/s.
    pub surge_m_s: f64,
    /// Sway speed, m/s.
    pub sway_m_s: f64,
    /// The course's leg.
    pub leg: Leg,
    /// The course's heading setpoint, degrees.
    pub setpoint_deg: f64,
    /// Whether a tack (or the upper-bar turn) is under motor.
    pub tack_in_progress: bool,
    /// Tacks started over the run.
    pub tack_count: u32,
    /// Loop, from 0.
    pub loop_index: u32,
}

#[derive(Debug, Clone)]
struct OpenTack {
    rec: TackRecord,
    start_windward: f64,
    motor_off_ns: Option<u64>,
    slow_span_s: f64,
}

#[derive(Debug, Clone)]
struct OpenLeg {
    rec: LegRecord,
    leg: Leg,
    start_ns: u64,
    start_windward: f64,
    leeway_sum: f64,
    leeway_s: f64,
    stop_span_s: f64,
}

/// The logbook of a run.
#[derive(Debug, Clone)]
pub struct Logbook {
    opts: LogbookOptions,
    /// Unit vector toward where the wind comes from, (x, y).
    windward: (f64, f64),
    wind_from_deg: f64,
    tacks: Vec<TackRecord>,
    legs: Vec<LegRecord>,
    tack: Option<OpenTack>,
    leg: Option<OpenLeg>,
    tack_count: u32,
    last_t_ns: u64,
    last_windward: f64,
}

impl Logbook {
    /// A logbook for a course whose wind comes from `wind_from_deg`.
    pub fn new(wind_from_deg: f64, opts: LogbookOptions) -> Self {
        let (s, c) = wind_from_deg.to_radians().sin_cos();
        Self {
            opts,
            windward: (s, c),
            wind_from_deg,
            tacks: Vec::new(),
            legs: Vec::new(),
            tack: None,
            leg: None,
            tack_count: 0,
            last_t_ns: 0,
            last_windward: 0.0,
        }
    }

    /// Takes one step in.
    pub fn step(&mut self, s: &Sample) {
        let o = self.opts;
        let speed = s.surge_m_s.hypot(s.sway_m_s);
        let windward = s.x_m * self.windward.0 + s.y_m * self.windward.1;
        let t_s = s.t_ns as f64 * 1e-9;
        // A new leg (or the first): the old one is over, and so is a tack on it.
        let prev_leg = self.leg.as_ref().map(|l| l.leg);
        if prev_leg != Some(s.leg) {
            self.close_tack(windward);
            self.close_leg(s.t_ns, windward);
            self.leg = Some(OpenLeg {
                rec: LegRecord {
                    loop_index: s.loop_index,
                    leg: s.leg.name().to_string(),
                    start_s: t_s,
                    time_s: 0.0,
                    windward_m: 0.0,
                    leeway_deg: None,
                    stall_s: 0.0,
                    stop_s: 0.0,
                    stop_events: 0,
                },
                leg: s.leg,
                start_ns: s.t_ns,
                start_windward: windward,
                leeway_sum: 0.0,
                leeway_s: 0.0,
                stop_span_s: 0.0,
            });
        }
        if s.tack_count > self.tack_count {
            self.tack_count = s.tack_count;
            self.close_tack(windward);
            if let Some(to) = Side::of(s.leg) {
                let kind = if prev_leg.and_then(Side::of).is_some() {
                    TurnKind::ThetaSwitch
                } else {
                    TurnKind::BeamReach
                };
                self.tack = Some(OpenTack {
                    rec: TackRecord {
                        index: s.tack_count - 1,
                        energy_j: None,
                        loop_index: s.loop_index,
                        kind,
                        to,
                        start_s: t_s,
                        entry_speed_m_s: speed,
                        motor_s: None,
                        motor_off_speed_m_s: None,
                        settle_s: None,
                        min_speed_m_s: speed,
                        windward_m: 0.0,
                        irons_s: 0.0,
                        in_irons: false,
                    },
                    start_windward: windward,
                    motor_off_ns: None,
                    slow_span_s: 0.0,
                });
            }
        }
        let close_hauled = Side::of(s.leg).is_some();
        let error = wrap180(s.setpoint_deg - s.heading_deg).abs();
        let mut settled = false;
        if let Some(t) = self.tack.as_mut() {
            let r = &mut t.rec;
            r.min_speed_m_s = r.min_speed_m_s.min(speed);
            let in_no_go = wrap180(s.heading_deg - self.wind_from_deg).abs() < o.no_go_deg;
            if speed < o.stall_speed_m_s && in_no_go {
                t.slow_span_s += s.dt_s;
                r.irons_s = r.irons_s.max(t.slow_span_s);
                r.in_irons |= t.slow_span_s > o.in_irons_s;
            } else {
                t.slow_span_s = 0.0;
            }
            match t.motor_off_ns {
                None if !s.tack_in_progress => {
                    t.motor_off_ns = Some(s.t_ns);
                    r.motor_s = Some(t_s - r.start_s);
                    r.motor_off_speed_m_s = Some(speed);
                    settled = error < o.settle_band_deg;
                }
                Some(off) if error < o.settle_band_deg => {
                    r.settle_s = Some((s.t_ns - off) as f64 * 1e-9);
                    settled = true;
                }
                _ => {}
            }
            if settled && r.settle_s.is_none() {
                r.settle_s = Some(0.0);
            }
        }
        if settled {
            self.close_tack(windward);
        }
        if let Some(l) = self.leg.as_mut() {
            let r = &mut l.rec;
            if close_hauled && !s.tack_in_progress && speed < o.stall_speed_m_s {
                r.stall_s += s.dt_s;
            }
            if speed < o.stop_speed_m_s {
                r.stop_s += s.dt_s;
                let before = l.stop_span_s;
                l.stop_span_s += s.dt_s;
                if close_hauled && before < o.stop_min_s && l.stop_span_s >= o.stop_min_s {
                    r.stop_events += 1;
                }
            } else {
                l.stop_span_s = 0.0;
                l.leeway_sum += s.sway_m_s.atan2(s.surge_m_s).to_degrees() * s.dt_s;
                l.leeway_s += s.dt_s;
            }
        }
        self.last_t_ns = s.t_ns;
        self.last_windward = windward;
    }

    fn close_tack(&mut self, windward: f64) {
        if let Some(mut t) = self.tack.take() {
            t.rec.windward_m = windward - t.start_windward;
            self.tacks.push(t.rec);
        }
    }

    fn close_leg(&mut self, t_ns: u64, windward: f64) {
        if let Some(mut l) = self.leg.take() {
            l.rec.time_s = t_ns.saturating_sub(l.start_ns) as f64 * 1e-9;
            l.rec.windward_m = windward - l.start_windward;
            l.rec.leeway_deg = (l.leeway_s > 0.0).then(|| l.leeway_sum / l.leeway_s);
            self.legs.push(l.rec);
        }
    }

    /// Sets the stall speed (the report's own).
    pub fn set_stall_speed(&mut self, m_s: f64) {
        self.opts.stall_speed_m_s = m_s;
    }

    /// Closes what is open at the last step taken in and hands over the tacks and legs.
    pub fn finish(&mut self) -> (Vec<TackRecord>, Vec<LegRecord>) {
        let (t, w) = (self.last_t_ns, self.last_windward);
        self.close_tack(w);
        self.close_leg(t, w);
        (
            std::mem::take(&mut self.tacks),
            std::mem::take(&mut self.legs),
        )
    }
}

/// What the logbook adds to loop `index`'s record.
pub fn loop_log(index: u32, tacks: &[TackRecord], legs: &[LegRecord]) -> LoopLog {
    let legs: Vec<&LegRecord> = legs.iter().filter(|l| l.loop_index == index).collect();
    let upper = legs.iter().position(|l| l.leg == Leg::ToLeftBar.name());
    LoopLog {
        theta_switches: tacks
            .iter()
            .filter(|t| t.loop_index == index && t.kind == TurnKind::ThetaSwitch)
            .count() as u32,
        beat_end: upper
            .and_then(|i| i.checked_sub(1))
            .and_then(|i| legs[i].close_hauled()),
        return_s: upper.map_or(0.0, |i| legs[i..].iter().map(|l| l.time_s).sum()),
        stop_events: legs.iter().map(|l| l.stop_events).sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.02;

    /// A run scripted step by step: each entry holds for `secs` at a constant velocity.
    struct Script {
        book: Logbook,
        t_ns: u64,
        x: f64,
        y: f64,
        tack_count: u32,
        loop_index: u32,
    }

    #[derive(Clone, Copy)]
    struct Phase {
        secs: f64,
        leg: Leg,
        setpoint: f64,
        heading: f64,
        speed: f64,
        motor: bool,
        new_tack: bool,
    }

    fn ph(secs: f64, leg: Leg, setpoint: f64, heading: f64, speed: f64) -> Phase {
        Phase {
            secs,
            leg,
            setpoint,
            heading,
            speed,
            motor: false,
            new_tack: false,
        }
    }

    impl Script {
        fn new() -> Self {
            Self {
                book: Logbook::new(0.0, LogbookOptions::default()),
                t_ns: 0,
                x: 0.0,
                y: 0.0,
                tack_count: 0,
                loop_index: 0,
            }
        }

        fn run(&mut self, p: Phase) {
            if p.new_tack {
                self.tack_count += 1;
            }
            let steps = (p.secs / DT).round() as u64;
            for _ in 0..steps {
                self.t_ns += 20_000_000;
                let (s, c) = p.heading.to_radians().sin_cos();
                self.x += p.speed * s * DT;
                self.y += p.speed * c * DT;
                self.book.step(&Sample {
                    t_ns: self.t_ns,
                    dt_s: DT,
                    x_m: self.x,
                    y_m: self.y,
                    heading_deg: p.heading,
                    surge_m_s: p.speed,
                    sway_m_s: 0.0,
                    leg: p.leg,
                    setpoint_deg: p.setpoint,
                    tack_in_progress: p.motor,
                    tack_count: self.tack_count,
                    loop_index: self.loop_index,
                });
            }
        }
    }

    fn tack(mut p: Phase) -> Phase {
        p.motor = true;
        p.new_tack = true;
        p
    }

    fn motor(mut p: Phase) -> Phase {
        p.motor = true;
        p
    }

    #[test]
    fn a_loop_gives_one_turn_more_than_theta_switches_and_each_tack_its_costs() {
        let mut s = Script::new();
        s.run(ph(10.0, Leg::BeamReach, 90.0, 90.0, 0.4));
        // Tack 1 from the beam reach onto -40: 2 s under motor, 1 s settling, then on course.
        s.run(tack(ph(2.0, Leg::CloseHauledLeft, -40.0, 20.0, 0.3)));
        s.run(ph(1.0, Leg::CloseHauledLeft, -40.0, -20.0, 0.25));
        s.run(ph(8.0, Leg::CloseHauledLeft, -40.0, -40.0, 0.35));
        // Tack 2 onto +40 at the middle bar; it stops for 3 s head to wind (in irons), then goes.
        s.run(tack(ph(1.0, Leg::CloseHauledRight, 40.0, -20.0, 0.2)));
        s.run(motor(ph(3.0, Leg::CloseHauledRight, 40.0, 0.0, 0.0)));
        s.run(ph(0.5, Leg::CloseHauledRight, 40.0, 30.0, 0.1));
        s.run(ph(6.0, Leg::CloseHauledRight, 40.0, 40.0, 0.35));
        // The upper bar on +40: the return.
        s.run(ph(5.0, Leg::ToLeftBar, -100.0, -100.0, 0.4));
        s.run(ph(4.0, Leg::ToStart, 170.0, 170.0, 0.4));
        let (tacks, legs) = s.book.finish();

        assert_eq!(tacks.len(), 2, "{tacks:?}");
        let (t1, t2) = (&tacks[0], &tacks[1]);
        assert_eq!((t1.kind, t1.to), (TurnKind::BeamReach, Side::Left));
        assert_eq!((t2.kind, t2.to), (TurnKind::ThetaSwitch, Side::Right));
        assert!((t1.entry_speed_m_s - 0.3).abs() < 1e-12);
        assert!((t1.motor_s.unwrap() - 2.0).abs() < 0.03, "{t1:?}");
        assert!((t1.motor_off_speed_m_s.unwrap() - 0.25).abs() < 1e-12);
        // Settled at the first step on -40, 1 s after motor-off.
        assert!((t1.settle_s.unwrap() - 1.0).abs() < 0.03, "{t1:?}");
        assert!(!t1.in_irons && t1.irons_s == 0.0);
        // Tack 1's ground to windward: 2 s at 20° off the wind and 1 s at 20°, at their speeds.
        let want = 2.0 * 0.3 * 20f64.to_radians().cos() + 1.0 * 0.25 * 20f64.to_radians().cos();
        assert!(
            (t1.windward_m - want).abs() < 0.02,
            "{} vs {want}",
            t1.windward_m
        );
        assert_eq!(t2.min_speed_m_s, 0.0);
        assert!(t2.in_irons && (t2.irons_s - 3.5).abs() < 0.03, "{t2:?}");

        let names: Vec<&str> = legs.iter().map(|l| l.leg.as_str()).collect();
        assert_eq!(
            names,
            [
                "BeamReach",
                "CloseHauledLeft",
                "CloseHauledRight",
                "ToLeftBar",
                "ToStart"
            ]
        );
        // One stop event (3 s at rest, close-hauled), no stall time while under motor.
        assert_eq!(legs[2].stop_events, 1);
        assert!((legs[2].stop_s - 3.0).abs() < 0.03);
        assert!((legs[2].stall_s - 0.5).abs() < 0.03, "{:?}", legs[2]);
        // A beam reach gains nothing (but the one step into the next leg, where it is closed).
        assert!(legs[0].windward_m.abs() < 0.01, "{:?}", legs[0]);
        let log = loop_log(0, &tacks, &legs);
        assert_eq!(log.theta_switches, 1);
        assert_eq!(log.beat_end, Some(Side::Right));
        assert!((log.return_s - 9.0).abs() < 0.03, "{log:?}");
        assert_eq!(log.stop_events, 1);
    }

    #[test]
    fn a_tack_cut_short_has_no_motor_off_and_a_stop_on_a_reach_is_no_stop_event() {
        let mut s = Script::new();
        s.run(ph(1.5, Leg::BeamReach, 90.0, 90.0, 0.0));
        s.run(tack(ph(2.0, Leg::CloseHauledLeft, -40.0, 30.0, 0.3)));
        s.run(tack(ph(2.0, Leg::CloseHauledRight, 40.0, 10.0, 0.3)));
        let (tacks, legs) = s.book.finish();
        assert_eq!(tacks.len(), 2);
        assert_eq!(tacks[0].motor_s, None);
        assert_eq!(tacks[0].settle_s, None);
        assert_eq!(tacks[1].kind, TurnKind::ThetaSwitch);
        assert_eq!(legs[0].stop_events, 0);
        assert!((legs[0].stop_s - 1.5).abs() < 0.03);
        assert_eq!(legs[0].leeway_deg, None);
        let log = loop_log(0, &tacks, &legs);
        assert_eq!((log.beat_end, log.return_s), (None, 0.0));
    }

    #[test]
    fn leeway_is_the_course_through_the_water_off_the_heading() {
        let mut b = Logbook::new(0.0, LogbookOptions::default());
        for k in 1..=10u64 {
            b.step(&Sample {
                t_ns: k * 20_000_000,
                dt_s: DT,
                x_m: 0.0,
                y_m: 0.0,
                heading_deg: 40.0,
                surge_m_s: 0.3,
                sway_m_s: -0.03,
                leg: Leg::CloseHauledRight,
                setpoint_deg: 40.0,
                tack_in_progress: false,
                tack_count: 0,
                loop_index: 0,
            });
        }
        let (_, legs) = b.finish();
        let want = (-0.03f64).atan2(0.3).to_degrees();
        assert!((legs[0].leeway_deg.unwrap() - want).abs() < 1e-9);
    }
}
