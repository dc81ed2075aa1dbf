use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use sailbench_boat::PowerService;
use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use sailbench_control::config::CourseConfig;
use serde::{Deserialize, Serialize};

use crate::logbook::{self, Logbook, LogbookOptions, Sample};

/// The run record a report writes into its directory.
pub const RECORD_FILE: &str = "record.json";
/// The time series a report writes next to its record (when the plan asks for one).
pub const SERIES_FILE: &str = "series.json";

/// One completed loop.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct LoopRecord {
    /// Loop index, from 0.
    pub index: u32,
    /// Time the loop took, s.
    pub time_s: f64,
    /// Energy of the loop, J, integrated from the power module's samples.
    pub energy_j: f64,
    /// Tacks started in the loop: turns through the wind in the tacking region, the
    /// beam-reach turn at the right bar included ([`crate::logbook`]).
    pub tacks: u32,
    /// Time stalled close-hauled in the loop (see [`ReportOptions::stall_speed_m_s`]), s.
    pub stall_s: f64,
    /// Distance sailed in the loop, m.
    pub distance_m: f64,
    /// Time with a motor running in the loop, s.
    pub motor_s: f64,
    /// `±θ` switches in the loop: its tacks but the beam-reach turn ([`crate::logbook`]).
    #[serde(default)]
    pub theta_switches: u32,
    /// The tack the beat ended on at the upper bar (none: the loop never reached it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beat_end: Option<crate::Side>,
    /// Time from the upper bar to the loop's end, s.
    #[serde(default)]
    pub return_s: f64,
    /// Stop events on the loop's close-hauled legs ([`crate::logbook`]).
    #[serde(default)]
    pub stop_events: u32,
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Every requested loop was sailed.
    Done,
    /// The sim time limit came first.
    TimeLimit,
    /// The boat touched a wall and the run stops on that.
    LeftPool,
    /// The boat stalled close-hauled for longer than the stall timeout.
    Stalled,
}

/// What a run of the course produced.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunRecord {
    /// Close-hauled heading angle theta, degrees.
    pub theta_deg: f64,
    /// Seed of the environment's noise.
    pub seed: u64,
    /// Completed loops.
    pub loops: Vec<LoopRecord>,
    /// Energy of the completed loops, J.
    pub total_energy_j: f64,
    /// Energy spent in tacks (tack start to tack end), averaged per tack, J.
    pub tacking_energy_per_tack_j: f64,
    /// Energy of each completed tack, J, in order.
    pub tack_energies_j: Vec<f64>,
    /// Tacks completed.
    pub tacks_completed: u32,
    /// Times the boat touched a wall.
    pub left_pool: u32,
    /// Time stalled close-hauled over the whole run, s.
    pub stall_time_s: f64,
    /// Distance sailed over the whole run, m.
    pub distance_m: f64,
    /// Sim time run, s.
    pub sim_s: f64,
    /// True when every requested loop was completed within the time limit.
    pub finished: bool,
    /// Why the run ended.
    pub stop: StopReason,
    /// Faults that changed the run's course, in words ("sail killed at 120 s").
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<String>,
    /// Every tack's costs, in order (also `tacks.csv` beside the record).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tack_log: Vec<crate::TackRecord>,
    /// Every leg's, in order (also `legs.csv`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub legs: Vec<crate::LegRecord>,
}

/// One row of a run's time series (what the paper's figures are drawn from).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct SeriesRow {
    /// Sim time, s.
    pub t_s: f64,
    /// True position x, m.
    pub x_m: f64,
    /// True position y, m.
    pub y_m: f64,
    /// True heading, degrees.
    pub heading_deg: f64,
    /// Speed through the water, m/s.
    pub speed_m_s: f64,
    /// Heading setpoint of the course controller, degrees.
    pub setpoint_deg: f64,
    /// Course leg (a `Leg` code).
    pub leg: u8,
    /// Loop index.
    pub loop_index: u32,
    /// Rudder angle (mean of the two), degrees.
    pub rudder_deg: f64,
    /// Sail angle, degrees.
    pub sail_deg: f64,
    /// Left motor duty.
    pub motor_left: f64,
    /// Right motor duty.
    pub motor_right: f64,
    /// Last power sample, W.
    pub power_w: f64,
    /// Energy since the start, J.
    pub energy_j: f64,
}

/// How a run is watched and when it stops, besides its loop count.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReportOptions {
    /// Below this speed through the water, close-hauled and out of a tack, the boat counts as
    /// stalled, m/s.
    pub stall_speed_m_s: f64,
    /// Stop the run after stalling this long without a break, s (None: never).
    pub stall_timeout_s: Option<f64>,
    /// Stop the run at the first wall contact.
    pub stop_on_left_pool: bool,
    /// Keep a time-series row every this many steps (None: no series).
    pub series_every_steps: Option<u64>,
}

impl Default for ReportOptions {
    fn default() -> Self {
        Self {
            stall_speed_m_s: 0.2,
            stall_timeout_s: None,
            stop_on_left_pool: false,
            series_every_steps: None,
        }
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct LoopAcc {
    stall_s: f64,
    distance_m: f64,
    motor_s: f64,
}

/// Watches a run: loop ends, tacks, wall contacts, stalls, distance, and the energy split
/// (its own power integrator over the same samples). Publishes `RunDone` once the loops are
/// done or a stop rule fires; writes the record at the end of the run.
pub struct ReportService {
    events: Subscriber<RunEvent>,
    done_pub: Publisher<RunEvent>,
    pose: Subscriber<TruePose>,
    nav: Subscriber<NavState>,
    rudder: Subscriber<RudderFeedback>,
    sail: Subscriber<SailFeedback>,
    motor: Subscriber<MotorFeedback>,
    samples: Subscriber<PowerSample>,
    power: PowerService,
    opts: ReportOptions,
    loop_done: Vec<(u64, u32)>,
    loop_acc: Vec<LoopAcc>,
    acc: LoopAcc,
    total: LoopAcc,
    last_pose: Option<TruePose>,
    last_nav: Option<NavState>,
    last_motor: Option<MotorFeedback>,
    last_rudder: f64,
    last_sail: f64,
    last_power: f64,
    stalled_since_ns: Option<u64>,
    stop: Option<StopReason>,
    walls: u32,
    loops: u32,
    theta_deg: f64,
    seed: u64,
    last_now: u64,
    dt_ns: u64,
    done: Arc<AtomicBool>,
    out: Option<PathBuf>,
    shared: Arc<Mutex<Option<RunRecord>>>,
    series: Arc<Mutex<Vec<SeriesRow>>>,
    logbook: Logbook,
}

impl std::fmt::Debug for ReportService {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReportService").finish_non_exhaustive()
    }
}

impl ReportService {
    /// A report for a run of `loops` loops of `course`; the record is written to `out` (if
    /// any) and kept in [`ReportService::record_handle`].
    pub fn new(
        node: &Node,
        loops: u32,
        course: &CourseConfig,
        seed: u64,
        out: Option<PathBuf>,
    ) -> Result<Self, BusError> {
        Ok(Self {
            events: node.subscriber(EVENTS)?,
            done_pub: node.publisher(EVENTS)?,
            pose: node.subscriber(POSE)?,
            nav: node.subscriber(NAV)?,
            rudder: node.subscriber(RUDDER_STATE)?,
            sail: node.subscriber(SAIL_STATE)?,
            motor: node.subscriber(MOTOR_STATE)?,
            samples: node.subscriber(POWER)?,
            power: PowerService::new(node, false)?,
            opts: ReportOptions::default(),
            loop_done: Vec::new(),
            loop_acc: Vec::new(),
            acc: LoopAcc::default(),
            total: LoopAcc::default(),
            last_pose: None,
            last_nav: None,
            last_motor: None,
            last_rudder: 0.0,
            last_sail: 0.0,
            last_power: 0.0,
            stalled_since_ns: None,
            stop: None,
            walls: 0,
            loops,
            theta_deg: course.theta_deg,
            seed,
            last_now: 0,
            dt_ns: 0,
            done: Arc::new(AtomicBool::new(false)),
            out,
            shared: Arc::new(Mutex::new(None)),
            series: Arc::new(Mutex::new(Vec::new())),
            logbook: Logbook::new(course.wind_from_deg, LogbookOptions::default()),
        })
    }

    /// The same report with these stop rules and series rate.
    pub fn with_options(mut self, opts: ReportOptions) -> Self {
        self.opts = opts;
        self.logbook.set_stall_speed(opts.stall_speed_m_s);
        self
    }

    /// Set once the run is to stop (after the step that published `RunDone`).
    pub fn done_handle(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.done)
    }

    /// Where the record appears when the run finishes.
    pub fn record_handle(&self) -> Arc<Mutex<Option<RunRecord>>> {
        Arc::clone(&self.shared)
    }

    /// The time series, filled while the run goes.
    pub fn series_handle(&self) -> Arc<Mutex<Vec<SeriesRow>>> {
        Arc::clone(&self.series)
    }

    fn record(&mut self) -> RunRecord {
        let (mut tack_log, legs) = self.logbook.finish();
        let integ = self.power.integrator();
        for k in &mut tack_log {
            k.energy_j = integ.tacks().get(k.index as usize).map(|s| s.energy_j);
        }
        let mut loops = Vec::new();
        let (mut last_t, mut last_tacks) = (0u64, 0u32);
        for (i, (time, tacks)) in self.loop_done.iter().enumerate() {
            let acc = self.loop_acc.get(i).copied().unwrap_or_default();
            let log = logbook::loop_log(i as u32, &tack_log, &legs);
            loops.push(LoopRecord {
                index: i as u32,
                time_s: (time - last_t) as f64 * 1e-9,
                energy_j: integ.loops().get(i).map_or(0.0, |s| s.energy_j),
                tacks: tacks - last_tacks,
                theta_switches: log.theta_switches,
                beat_end: log.beat_end,
                return_s: log.return_s,
                stop_events: log.stop_events,
                stall_s: acc.stall_s,
                distance_m: acc.distance_m,
                motor_s: acc.motor_s,
            });
            last_t = *time;
            last_tacks = *tacks;
        }
        let tack_energies_j: Vec<f64> = integ.tacks().iter().map(|s| s.energy_j).collect();
        let per_tack = if tack_energies_j.is_empty() {
            0.0
        } else {
            tack_energies_j.iter().sum::<f64>() / tack_energies_j.len() as f64
        };
        let finished = loops.len() as u32 >= self.loops;
        RunRecord {
            theta_deg: self.theta_deg,
            seed: self.seed,
            total_energy_j: loops.iter().map(|l| l.energy_j).sum(),
            finished,
            loops,
            tacking_energy_per_tack_j: per_tack,
            tacks_completed: tack_energies_j.len() as u32,
            tack_energies_j,
            left_pool: self.walls,
            stall_time_s: self.total.stall_s,
            distance_m: self.total.distance_m,
            sim_s: (self.last_now + self.dt_ns) as f64 * 1e-9,
            stop: self.stop.unwrap_or(if finished {
                StopReason::Done
            } else {
                StopReason::TimeLimit
            }),
            faults: Vec::new(),
            tack_log,
            legs,
        }
    }

    /// Accounts the step that ended at `now` with the newest inputs; returns whether the
    /// boat is stalled.
    fn account(&mut self, now: u64, dt_s: f64) -> bool {
        let Some(p) = self.last_pose else {
            return false;
        };
        let speed = p.surge_m_s.hypot(p.sway_m_s);
        let close_hauled = self.last_nav.is_some_and(|n| {
            !n.tack_in_progress
                && matches!(
                    Leg::from_code(n.leg),
                    Some(Leg::CloseHauledLeft | Leg::CloseHauledRight)
                )
        });
        let stalled = close_hauled && speed < self.opts.stall_speed_m_s;
        if let Some((n, leg)) = self
            .last_nav
            .and_then(|n| Leg::from_code(n.leg).map(|l| (n, l)))
        {
            self.logbook.step(&Sample {
                t_ns: now,
                dt_s,
                x_m: p.x_m,
                y_m: p.y_m,
                heading_deg: p.heading_deg,
                surge_m_s: p.surge_m_s,
                sway_m_s: p.sway_m_s,
                leg,
                setpoint_deg: f64::from(n.heading_setpoint_deg),
                tack_in_progress: n.tack_in_progress,
                tack_count: n.tack_count,
                loop_index: n.loop_index,
            });
        }
        let motor_on = self
            .last_motor
            .is_some_and(|m| m.left_duty > 0.0 || m.right_duty > 0.0);
        for a in [&mut self.acc, &mut self.total] {
            a.distance_m += speed * dt_s;
            if stalled {
                a.stall_s += dt_s;
            }
            if motor_on {
                a.motor_s += dt_s;
            }
        }
        if stalled {
            self.stalled_since_ns.get_or_insert(now);
        } else {
            self.stalled_since_ns = None;
        }
        stalled
    }

    fn series_row(&self, now: u64) -> Option<SeriesRow> {
        let p = self.last_pose?;
        let nav = self.last_nav;
        let m = self.last_motor;
        Some(SeriesRow {
            t_s: now as f64 * 1e-9,
            x_m: p.x_m,
            y_m: p.y_m,
            heading_deg: p.heading_deg,
            speed_m_s: p.surge_m_s.hypot(p.sway_m_s),
            setpoint_deg: nav.map_or(0.0, |n| f64::from(n.heading_setpoint_deg)),
            leg: nav.map_or(0, |n| n.leg),
            loop_index: nav.map_or(0, |n| n.loop_index),
            rudder_deg: self.last_rudder,
            sail_deg: self.last_sail,
            motor_left: m.map_or(0.0, |m| f64::from(m.left_duty)),
            motor_right: m.map_or(0.0, |m| f64::from(m.right_duty)),
            power_w: self.last_power,
            energy_j: self.power.integrator().total_j(),
        })
    }
}

impl Service for ReportService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        self.last_now = now;
        self.dt_ns = ctx.dt_ns;
        // What the previous step produced: state first, then the events that close loops.
        if let Some(p) = self.pose.latest(now)? {
            self.last_pose = Some(p);
        }
        if let Some(n) = self.nav.latest(now)? {
            self.last_nav = Some(n);
        }
        if let Some(m) = self.motor.latest(now)? {
            self.last_motor = Some(m);
        }
        if let Some(r) = self.rudder.latest(now)? {
            self.last_rudder = f64::from(r.left_deg + r.right_deg) / 2.0;
        }
        if let Some(s) = self.sail.latest(now)? {
            self.last_sail = f64::from(s.angle_deg);
        }
        if let Some(s) = self.samples.latest(now)? {
            self.last_power = f64::from(s.power_w);
        }
        if now > 0 {
            self.account(now, ctx.dt_ns as f64 * 1e-9);
        }
        for e in self.events.drain(now)? {
            match EventKind::from_code(e.kind) {
                Some(EventKind::LoopDone) => {
                    self.loop_done.push((e.header.time_ns, e.tack_index));
                    self.loop_acc.push(std::mem::take(&mut self.acc));
                }
                Some(EventKind::LeftPool) => {
                    self.walls += 1;
                    if self.opts.stop_on_left_pool {
                        self.stop.get_or_insert(StopReason::LeftPool);
                    }
                }
                _ => {}
            }
        }
        self.power.step(ctx)?;
        if let (Some(timeout), Some(since)) = (self.opts.stall_timeout_s, self.stalled_since_ns) {
            if (now - since) as f64 * 1e-9 >= timeout {
                self.stop.get_or_insert(StopReason::Stalled);
            }
        }
        if let Some(every) = self.opts.series_every_steps {
            if ctx.step.is_multiple_of(every.max(1)) {
                if let Some(row) = self.series_row(now) {
                    self.series
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .push(row);
                }
            }
        }
        if self.loop_done.len() as u32 >= self.loops {
            self.stop.get_or_insert(StopReason::Done);
        }
        if !self.done.load(Ordering::Relaxed) {
            if let Some(reason) = self.stop {
                self.done.store(true, Ordering::Relaxed);
                if reason == StopReason::Stalled {
                    self.done_pub.publish(
                        now,
                        RunEvent {
                            header: Header::at(now),
                            kind: EventKind::Stalled.code(),
                            loop_index: self.loop_done.len() as u32,
                            tack_index: 0,
                            value: 0.0,
                        },
                    )?;
                }
                self.done_pub.publish(
                    now,
                    RunEvent {
                        header: Header::at(now),
                        kind: EventKind::RunDone.code(),
                        loop_index: self.loop_done.len() as u32,
                        tack_index: 0,
                        value: 0.0,
                    },
                )?;
            }
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<(), ServiceError> {
        let record = self.record();
        if let Some(path) = &self.out {
            // The series first: the record's presence tells the runner both are there.
            let series = self.series.lock().unwrap_or_else(|p| p.into_inner());
            if !series.is_empty() {
                let spath = path.with_file_name(crate::SERIES_FILE);
                let text = serde_json::to_string(&*series)?;
                std::fs::write(&spath, text)
                    .map_err(|e| format!("cannot write the series {}: {e}", spath.display()))?;
            }
            drop(series);
            let text = serde_json::to_string(&record)?;
            std::fs::write(path, text)
                .map_err(|e| format!("cannot write the run record {}: {e}", path.display()))?;
        }
        *self.shared.lock().unwrap_or_else(|p| p.into_inner()) = Some(record);
        Ok(())
    }
}
