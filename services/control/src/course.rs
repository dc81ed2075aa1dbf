//! The course controller: the paper's PC program (section III), as a pure state machine.
//!
//! ```text
//!            upper bar  ───────────────────────────────
//!             ReturnToLeftBar  <───────  CloseHauled{Right,Left}
//!   left bar  |                 middle |  tacking   | right bar
//!             ReturnToStart            |  region    |
//!                 start ●  BeamReach ─────────────> |
//!            lower bar  ───────────────────────────────
//! ```

use serde::{Deserialize, Serialize};

use crate::bar::BarLatch;
use crate::config::CourseConfig;
use crate::motor::MotorSide;
use crate::pid::RudderBase;
use sailbench_geometry::angle::{bearing_deg, wrap180};
use sailbench_geometry::Tack;

/// The leg the course controller is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Leg {
    /// From the start point, setpoint `wind + 90` (beam reach to the right), motors off, until
    /// the right bar.
    BeamReach,
    /// Heading `+theta` (right tacking) toward the right bar.
    CloseHauledRight,
    /// Heading `-theta` (left tacking) toward the middle bar.
    CloseHauledLeft,
    /// After the upper bar: setpoint `-alpha1`, the bearing toward the midpoint of the left bar.
    ReturnToLeftBar,
    /// After the left bar: setpoint `alpha2`, the bearing toward the start point.
    ReturnToStart,
}

/// A position fix in the pool frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fix {
    /// x, metres (left to right).
    pub x_m: f64,
    /// y, metres (lower to upper, upwind).
    pub y_m: f64,
}

/// One step's input.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CourseInput {
    /// The camera position fix, or `None` when the boat is not seen (non-finite counts as none).
    pub fix: Option<Fix>,
    /// The boat's heading, degrees, or `None` when missing.
    pub heading_deg: Option<f64>,
}

/// Why a loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LoopEnd {
    /// The boat came within `start_radius_m` of the start point.
    StartPoint,
    /// The boat reached the lower bar.
    LowerBar,
}

/// Something that happened during a step, in order.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum CourseEvent {
    /// A loop begins (loop 0 on the first step, then right after each [`CourseEvent::LoopDone`]).
    LoopStart {
        /// 0-based loop index.
        loop_index: u32,
    },
    /// The leg changed.
    LegChange {
        /// Previous leg.
        from: Leg,
        /// New leg.
        to: Leg,
    },
    /// A tack began: the setpoint switched onto `+theta` or `-theta` from the other one, or
    /// from the beam reach onto `-theta` at the right bar (tack number 1 of a loop).
    TackStart {
        /// 1-based running tack count over all loops.
        tack_number: u32,
        /// The tack being turned onto.
        to: Tack,
        /// The assisting motor: the one that turns the bow toward the new setpoint.
        side: MotorSide,
    },
    /// A tack ended.
    TackEnd {
        /// Same number as its start.
        tack_number: u32,
        /// True when |error| fell below `tack_end_error_deg`; false when the tack was cut short
        /// by the next tack, or by the left bar before the return bearing was reached.
        completed: bool,
    },
    /// A loop ended.
    LoopDone {
        /// 0-based index of the loop that ended.
        loop_index: u32,
        /// What ended it.
        reason: LoopEnd,
    },
}

/// One step's output.
#[derive(Debug, Clone, PartialEq)]
pub struct CourseOutput {
    /// Current leg.
    pub leg: Leg,
    /// Heading setpoint for the rudder PID, degrees, (-180, 180].
    pub setpoint_deg: f64,
    /// Rudder base for the PID: `Left` on `CloseHauledRight`, `Right` on `CloseHauledLeft`,
    /// `Middle` otherwise.
    pub rudder_base: RudderBase,
    /// True from a tack's start until |setpoint - heading| < `tack_end_error_deg`, and so
    /// while the upper-bar turn through the wind is assisted.
    pub tack_in_progress: bool,
    /// The assisting motor side while a tack is in progress (feed to
    /// [`crate::motor::MotorInput::tack`]).
    pub assist_side: Option<MotorSide>,
    /// 0-based index of the loop in progress.
    pub loop_index: u32,
    /// Loops completed so far.
    pub loops_completed: u32,
    /// Tacks started so far, all loops.
    pub tack_count: u32,
    /// What happened in this step, in order.
    pub events: Vec<CourseEvent>,
}

/// A motor-assisted turn: a tack (`number`), or the upper-bar turn through the wind (`None`).
#[derive(Debug, Clone, Copy)]
struct ActiveTack {
    number: Option<u32>,
    side: MotorSide,
}

#[derive(Debug, Clone, Copy)]
struct Bars {
    left: BarLatch,
    middle: BarLatch,
    right: BarLatch,
    upper: BarLatch,
    lower: BarLatch,
    start: BarLatch,
}

/// The course state machine.
///
/// Sequence per loop: `BeamReach` until the right bar, then `CloseHauledLeft` (`-theta`);
/// at the middle bar `CloseHauledRight` (`+theta`); at the right bar `CloseHauledLeft` again,
/// and so on; the upper bar (checked first, in either close-hauled leg) gives `ReturnToLeftBar`
/// with the bearing from the current fix to the left bar's midpoint; the left bar gives
/// `ReturnToStart` with the bearing from the current fix to the start point; the start circle or
/// the lower bar ends the loop and the next one begins with `BeamReach` in the same step.
///
/// - The return bearings are computed once, at the crossing that enters the leg, from that fix
///   (the paper: "calculated by the current position"); the setpoint is then constant for the leg.
/// - Tacks: every switch between `+theta` and `-theta` counts, and so does the first turn from
///   the beam reach onto `-theta` at the right bar. At the upper bar:
///   - a tack in progress carries on onto `-alpha1` under its own number: the paper turns the
///     motor off only "when the angle difference is reduced to a boundary angle", and the
///     difference is now to `-alpha1`; the motor becomes the one turning the bow toward it on
///     the PID's short way (cutting the tack short instead leaves a boat caught head to wind
///     mid-turn with neither way nor motor);
///   - with no tack in progress, a turn whose short way passes through the wind's eye
///     (reaching the bar on `+theta` with `alpha1 < 180 - theta`) is
///     assisted as a tack is, by the motor turning the bow that way until the bound, but not
///     counted: the paper's tacks are those of the tacking region, and this turn is its
///     "setting angle changed to `-alpha1`";
///   - a turn that bears away from the wind is not assisted.
///
///   An assist still on at the left bar ends there (a tack's as cut short).
/// - A tack is in progress from its start until `|wrap180(setpoint - heading)| <
///   tack_end_error_deg`; with no heading it stays in progress. Turning onto `-theta` is
///   assisted by the RIGHT motor (bow to port), onto `+theta` by the LEFT motor.
/// - Bar crossings go through [`BarLatch`] with `bar_hysteresis_m`; only the bars relevant to the
///   current leg are acted on, so a bar acts once per approach.
/// - No fix: no transition, the last setpoint is held; tack ends are still detected from the
///   heading.
/// - The beam-reach and close-hauled setpoints are relative to `wind_from_deg` (`+theta` means
///   `wind_from + theta`); the return bearings and the bars are in the pool frame, whatever the
///   wind.
#[derive(Debug, Clone)]
pub struct CourseController {
    cfg: CourseConfig,
    leg: Leg,
    setpoint_deg: f64,
    bars: Bars,
    tack: Option<ActiveTack>,
    tack_count: u32,
    loop_index: u32,
    loops_completed: u32,
    started: bool,
}

impl CourseController {
    /// A controller at the start of loop 0 on the beam reach (the boat is released at the start
    /// point). `cfg` should have passed [`CourseConfig::validate`].
    pub fn new(cfg: CourseConfig) -> Self {
        let latch = BarLatch::new(cfg.bar_hysteresis_m);
        let setpoint_deg = wrap180(cfg.wind_from_deg + 90.0);
        Self {
            cfg,
            leg: Leg::BeamReach,
            setpoint_deg,
            bars: Bars {
                left: latch,
                middle: latch,
                right: latch,
                upper: latch,
                lower: latch,
                start: latch,
            },
            tack: None,
            tack_count: 0,
            loop_index: 0,
            loops_completed: 0,
            started: false,
        }
    }

    /// The parameters in use.
    pub fn config(&self) -> &CourseConfig {
        &self.cfg
    }

    /// The current leg.
    pub fn leg(&self) -> Leg {
        self.leg
    }

    /// Advances the state machine with the latest fix and heading.
    pub fn step(&mut self, input: &CourseInput) -> CourseOutput {
        let mut events = Vec::new();
        if !self.started {
            self.started = true;
            events.push(CourseEvent::LoopStart {
                loop_index: self.loop_index,
            });
        }
        let fix = input.fix.filter(|f| f.x_m.is_finite() && f.y_m.is_finite());
        let heading = input.heading_deg.filter(|h| h.is_finite());
        if let Some(f) = fix {
            self.update_bars(f);
            self.transition(f, heading, &mut events);
        }
        if let (Some(t), Some(h)) = (self.tack, heading) {
            if wrap180(self.setpoint_deg - h).abs() < self.cfg.tack_end_error_deg {
                self.tack = None;
                if let Some(tack_number) = t.number {
                    events.push(CourseEvent::TackEnd {
                        tack_number,
                        completed: true,
                    });
                }
            }
        }
        CourseOutput {
            leg: self.leg,
            setpoint_deg: self.setpoint_deg,
            rudder_base: match self.leg {
                Leg::CloseHauledRight => RudderBase::Left,
                Leg::CloseHauledLeft => RudderBase::Right,
                _ => RudderBase::Middle,
            },
            tack_in_progress: self.tack.is_some(),
            assist_side: self.tack.map(|t| t.side),
            loop_index: self.loop_index,
            loops_completed: self.loops_completed,
            tack_count: self.tack_count,
            events,
        }
    }

    fn update_bars(&mut self, f: Fix) {
        let c = &self.cfg;
        let b = &mut self.bars;
        b.left.update(c.left_bar_x_m - f.x_m);
        b.middle.update(c.middle_bar_x_m - f.x_m);
        b.right.update(f.x_m - c.right_bar_x_m);
        b.upper.update(f.y_m - c.upper_bar_y_m);
        b.lower.update(c.lower_bar_y_m - f.y_m);
        let dist = (f.x_m - c.start_x_m).hypot(f.y_m - c.start_y_m);
        b.start.update(c.start_radius_m - dist);
    }

    fn transition(&mut self, f: Fix, heading: Option<f64>, events: &mut Vec<CourseEvent>) {
        let here = (f.x_m, f.y_m);
        match self.leg {
            Leg::BeamReach => {
                if self.bars.right.take() {
                    self.start_tack(Tack::Left, events);
                }
            }
            Leg::CloseHauledRight | Leg::CloseHauledLeft => {
                if self.bars.upper.take() {
                    let mid = (
                        self.cfg.left_bar_x_m,
                        0.5 * (self.cfg.upper_bar_y_m + self.cfg.lower_bar_y_m),
                    );
                    let alpha = bearing_deg(here, mid);
                    // No heading: the boat is taken to be on the leg's setpoint.
                    let from = heading.unwrap_or(self.setpoint_deg);
                    // The motor turning the bow onto alpha the PID's short way.
                    let toward = MotorSide::toward(wrap180(alpha - from));
                    self.enter(Leg::ReturnToLeftBar, alpha, events);
                    if let Some(t) = self.tack.as_mut() {
                        // A tack in progress carries on onto the return bearing under its
                        // own number, its motor now the one turning the bow toward it.
                        t.side = toward.unwrap_or(t.side);
                    } else if self.through_the_wind(from, alpha) {
                        // Assisted as a tack is, not counted as one of the paper's tacks
                        // (those of the tacking region).
                        self.tack = toward.map(|side| ActiveTack { number: None, side });
                    }
                } else if self.leg == Leg::CloseHauledRight && self.bars.right.take() {
                    self.start_tack(Tack::Left, events);
                } else if self.leg == Leg::CloseHauledLeft && self.bars.middle.take() {
                    self.start_tack(Tack::Right, events);
                }
            }
            Leg::ReturnToLeftBar => {
                if self.bars.left.take() {
                    self.end_tack_cut_short(events);
                    let start = (self.cfg.start_x_m, self.cfg.start_y_m);
                    self.enter(Leg::ReturnToStart, bearing_deg(here, start), events);
                }
            }
            Leg::ReturnToStart => {
                let reason = if self.bars.start.take() {
                    Some(LoopEnd::StartPoint)
                } else if self.bars.lower.take() {
                    Some(LoopEnd::LowerBar)
                } else {
                    None
                };
                if let Some(reason) = reason {
                    events.push(CourseEvent::LoopDone {
                        loop_index: self.loop_index,
                        reason,
                    });
                    self.loops_completed += 1;
                    self.loop_index += 1;
                    events.push(CourseEvent::LoopStart {
                        loop_index: self.loop_index,
                    });
                    let beam = wrap180(self.cfg.wind_from_deg + 90.0);
                    self.enter(Leg::BeamReach, beam, events);
                }
            }
        }
    }

    fn enter(&mut self, to: Leg, setpoint_deg: f64, events: &mut Vec<CourseEvent>) {
        events.push(CourseEvent::LegChange { from: self.leg, to });
        self.leg = to;
        self.setpoint_deg = setpoint_deg;
    }

    /// Whether a turn from `from_deg` onto `to_deg`, the short way as the PID takes it
    /// (`wrap180(setpoint - heading)`), crosses the wind's FROM direction.
    fn through_the_wind(&self, from_deg: f64, to_deg: f64) -> bool {
        let turn = wrap180(to_deg - from_deg);
        let to_wind = wrap180(self.cfg.wind_from_deg - from_deg);
        turn != 0.0 && to_wind * turn >= 0.0 && to_wind.abs() < turn.abs()
    }

    fn start_tack(&mut self, to: Tack, events: &mut Vec<CourseEvent>) {
        self.end_tack_cut_short(events);
        let (leg, side) = match to {
            Tack::Right => (Leg::CloseHauledRight, MotorSide::Left),
            Tack::Left => (Leg::CloseHauledLeft, MotorSide::Right),
        };
        let setpoint = wrap180(self.cfg.wind_from_deg + to.sign() * self.cfg.theta_deg);
        self.enter(leg, setpoint, events);
        self.tack_count += 1;
        self.tack = Some(ActiveTack {
            number: Some(self.tack_count),
            side,
        });
        events.push(CourseEvent::TackStart {
            tack_number: self.tack_count,
            to,
            side,
        });
    }

    fn end_tack_cut_short(&mut self, events: &mut Vec<CourseEvent>) {
        if let Some(tack_number) = self.tack.take().and_then(|t| t.number) {
            events.push(CourseEvent::TackEnd {
                tack_number,
                completed: false,
            });
        }
    }
}
