//! The boat's speed polar: what the physics and the controllers make of one steady heading.
//!
//! A campaign's energies rest on how fast the boat makes ground to windward at each close-
//! hauled angle theta. This sails one straight leg per (theta, seed) with the scenario's own
//! boat, pool wind, compass, servos, rudder PID and force map, and reports its steady speed,
//! its velocity made good to windward (VMG) and its leeway. The cheapest angle of a course
//! with equal tack counts is near the angle of the best VMG, so the table says which way a
//! model leans before a campaign is sailed (`sailbench polar`).
//!
//! How a leg is sailed, and why:
//! - The pool is made 50 times larger and the boat starts at its centre. The walls are out of
//!   reach, and the wind field's linear drop toward the walls (`cross_variation`,
//!   `along_variation`, relative to the half-width) flattens to the campaign's mean wind.
//! - The boat starts on the heading at the force map's reference boat speed, not at rest: a
//!   boat at rest close-hauled is a different question (how it gets going), and the paper
//!   sails every close-hauled leg out of a tack with way on.
//! - The compass, both rudder servos and the sail servo are the emulated ones a run uses;
//!   the controllers (PID with the close-hauled base, force-map sail chooser) step at the
//!   physics step. Motors are off.
//! - The first `settle_s` seconds are not measured.

use nalgebra::Vector2;
use sailbench_control::{PidInput, RudderBase, RudderPid};
use sailbench_geometry::angle::wrap180;
use sailbench_physics::{BoatState, Controls, World};
use sailbench_rigs::registry::compass_seed;
use sailbench_sensors::{Compass, Servo};
use serde::Serialize;

use sailbench_scenarios::RunSpec;

/// What to sail.
#[derive(Debug, Clone, PartialEq)]
pub struct PolarOptions {
    /// Headings off the wind, degrees, each in (0, 180).
    pub thetas_deg: Vec<f64>,
    /// Seeds of the wind gusts and the compass noise; each theta is sailed once per seed.
    pub seeds: Vec<u64>,
    /// Time before measuring, s.
    pub settle_s: f64,
    /// Time measured, s.
    pub measure_s: f64,
    /// A measured sample slower than this counts as stalled, m/s.
    pub stall_speed_m_s: f64,
}

impl Default for PolarOptions {
    /// Theta 30..=90 by 5, seeds 1-4, 30 s settling, 60 s measured, stalled below 0.2 m/s
    /// (the paper campaign's stall speed).
    fn default() -> Self {
        Self {
            thetas_deg: (6..=18).map(|k| f64::from(k) * 5.0).collect(),
            seeds: vec![1, 2, 3, 4],
            settle_s: 30.0,
            measure_s: 60.0,
            stall_speed_m_s: 0.2,
        }
    }
}

/// Bad options, by name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolarError {
    /// A heading outside (0, 180).
    #[error("theta {0} deg: expected a heading off the wind in (0, 180)")]
    Theta(f64),
    /// No heading or no seed.
    #[error("{0}: expected at least one")]
    Empty(&'static str),
    /// A time or speed out of its range.
    #[error("{name} = {value}: expected {expected}")]
    Range {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
}

impl PolarOptions {
    /// Checks every option.
    pub fn validate(&self) -> Result<(), PolarError> {
        if self.thetas_deg.is_empty() {
            return Err(PolarError::Empty("thetas"));
        }
        if self.seeds.is_empty() {
            return Err(PolarError::Empty("seeds"));
        }
        if let Some(t) = self
            .thetas_deg
            .iter()
            .find(|t| !(t.is_finite() && **t > 0.0 && **t < 180.0))
        {
            return Err(PolarError::Theta(*t));
        }
        let range = |name, value: f64, lo: f64, hi: f64, open_lo: bool, expected| {
            let above = if open_lo { value > lo } else { value >= lo };
            if value.is_finite() && above && value <= hi {
                Ok(())
            } else {
                Err(PolarError::Range {
                    name,
                    value,
                    expected,
                })
            }
        };
        range("settle_s", self.settle_s, 0.0, 600.0, false, "[0, 600] s")?;
        range(
            "measure_s",
            self.measure_s,
            0.0,
            3600.0,
            true,
            "(0, 3600] s",
        )?;
        range(
            "stall_speed_m_s",
            self.stall_speed_m_s,
            0.0,
            5.0,
            false,
            "[0, 5] m/s",
        )
    }
}

/// One heading, averaged over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PolarRow {
    /// Heading off the wind, degrees.
    pub theta_deg: f64,
    /// Mean speed over ground, m/s.
    pub speed_m_s: f64,
    /// Mean velocity made good toward the wind, m/s.
    pub vmg_m_s: f64,
    /// Mean course over ground minus heading, degrees (positive: carried to leeward).
    pub leeway_deg: f64,
    /// Mean rudder angle, degrees (positive turns the bow to port).
    pub rudder_deg: f64,
    /// Share of the measured time below the stall speed, 0..=1.
    pub stalled: f64,
}

/// The polar of a run's setup: `run` gives the boat, the pool wind, the sensors and the
/// controllers (its theta, loops and faults are not used).
pub fn polar(run: &RunSpec, opts: &PolarOptions) -> Result<Vec<PolarRow>, PolarError> {
    opts.validate()?;
    Ok(opts
        .thetas_deg
        .iter()
        .map(|&theta| {
            // Every leg measures as many samples, so the mean over all of them is the mean
            // of the legs' means.
            let mut acc = Sums::default();
            for &seed in &opts.seeds {
                leg(run, opts, theta, seed, &mut acc);
            }
            let mean = |x: f64| x / acc.n;
            PolarRow {
                theta_deg: theta,
                speed_m_s: mean(acc.speed),
                vmg_m_s: mean(acc.vmg),
                leeway_deg: mean(acc.leeway),
                rudder_deg: mean(acc.rudder),
                stalled: mean(acc.stalled),
            }
        })
        .collect())
}

/// Sums over measured samples.
#[derive(Debug, Default)]
struct Sums {
    speed: f64,
    vmg: f64,
    leeway: f64,
    rudder: f64,
    stalled: f64,
    n: f64,
}

/// The heading of the best VMG among `rows` (the first of equals).
pub fn best_vmg(rows: &[PolarRow]) -> Option<&PolarRow> {
    rows.iter()
        .fold(None, |best: Option<&PolarRow>, r| match best {
            Some(b) if b.vmg_m_s >= r.vmg_m_s => Some(b),
            _ => Some(r),
        })
}

/// One leg on the starboard side of the wind (heading `wind_from + theta`, right tacking),
/// its measured samples added to `acc`.
fn leg(run: &RunSpec, opts: &PolarOptions, theta: f64, seed: u64, acc: &mut Sums) {
    const SCALE: f64 = 50.0;
    let mut physics = run.setup.physics;
    physics.env.pool.width_m *= SCALE;
    physics.env.pool.length_m *= SCALE;
    let wind_from = physics.env.wind.from_deg;
    let setpoint = wrap180(wind_from + theta);
    let mut start = BoatState::at_rest(
        0.5 * physics.env.pool.width_m,
        0.5 * physics.env.pool.length_m,
        setpoint,
    );
    start.u = physics.env.force_map.boat_speed_m_s;
    let mut world = World::with_state(physics, seed, start);
    let s = &run.setup.sensors;
    let mut compass = Compass::new(s.compass, compass_seed(seed));
    let mut servos = [
        Servo::new(s.rudder_left),
        Servo::new(s.rudder_right),
        Servo::new(s.sail),
    ];
    let mut pid = RudderPid::new(run.setup.boat.controller.pid.clone());
    let chooser = &run.setup.boat.sail;
    let dt = physics.env.sim.dt_s;
    let settle = (opts.settle_s / dt).round() as u64;
    let steps = settle + (opts.measure_s / dt).round().max(1.0) as u64;
    let upwind = Vector2::new(wind_from.to_radians().sin(), wind_from.to_radians().cos());
    let mut sail_cmd = servos[2].state().angle_deg;
    for i in 0..steps {
        let now_ns = (world.time_s() * 1e9).round() as u64;
        let heading = compass.step(now_ns, world.state().heading_deg());
        let p = pid.step(
            &PidInput {
                setpoint_deg: setpoint,
                heading_deg: heading,
                base: RudderBase::Left,
            },
            dt,
        );
        if let Ok(c) = chooser.choose_for_heading(wrap180(heading - wind_from)) {
            sail_cmd = c.sail_angle_deg;
        }
        // The physics takes the mean of the two rudders, as the physics service does.
        let rudder = 0.5
            * (servos[0].step(dt, p.rudder_deg).angle_deg
                + servos[1].step(dt, p.rudder_deg).angle_deg);
        let sail = servos[2].step(dt, sail_cmd).angle_deg;
        let rep = world.step(&Controls {
            rudder_deg: rudder,
            sail_deg: sail,
            motor_left: 0.0,
            motor_right: 0.0,
        });
        if i < settle {
            continue;
        }
        let m = &rep.sensors;
        acc.speed += m.speed_over_ground_m_s;
        acc.vmg += m.velocity_world.dot(&upwind);
        acc.leeway += wrap180(m.course_over_ground_deg() - m.heading_deg);
        acc.rudder += rudder;
        acc.stalled += f64::from(u8::from(m.speed_over_ground_m_s < opts.stall_speed_m_s));
        acc.n += 1.0;
    }
}

/// `sailbench polar`'s request: the scenario whose first run sails the legs, and the options
/// given (an empty list or `None`: [`PolarOptions::default`]'s).
#[derive(Debug, Clone, Default)]
pub struct Request {
    /// The scenario file.
    pub scenario: std::path::PathBuf,
    /// Headings off the wind, degrees.
    pub thetas_deg: Vec<f64>,
    /// Seeds, one leg per seed and heading.
    pub seeds: Vec<u64>,
    /// Time before measuring, s.
    pub settle_s: Option<f64>,
    /// Time measured, s.
    pub measure_s: Option<f64>,
}

/// The polar of a scenario's first run.
#[derive(Debug, Clone)]
pub struct Polar {
    /// One row per heading.
    pub rows: Vec<PolarRow>,
    /// The run's mean wind speed, m/s.
    pub wind_m_s: f64,
    /// What was sailed.
    pub opts: PolarOptions,
}

/// `sailbench polar`: the options completed from the defaults and the scenario's stall
/// speed, then [`polar`] on the scenario's first run.
pub fn run(req: &Request) -> Result<Polar, crate::study::StudyError> {
    let campaign = sailbench_scenarios::Campaign::load(&req.scenario)?;
    let run = campaign.runs.get(0).ok_or_else(|| {
        crate::study::StudyError::Input(format!("{}: no runs", req.scenario.display()))
    })?;
    let d = PolarOptions::default();
    let opts = PolarOptions {
        thetas_deg: or_default(&req.thetas_deg, d.thetas_deg),
        seeds: or_default(&req.seeds, d.seeds),
        settle_s: req.settle_s.unwrap_or(d.settle_s),
        measure_s: req.measure_s.unwrap_or(d.measure_s),
        stall_speed_m_s: run.plan.report.stall_speed_m_s,
    };
    Ok(Polar {
        rows: polar(&run, &opts)
            .map_err(|e| crate::study::StudyError::Input(format!("polar: {e}")))?,
        wind_m_s: run.wind_m_s,
        opts,
    })
}

/// A list given, or `default` when none was.
fn or_default<T: Clone>(given: &[T], default: Vec<T>) -> Vec<T> {
    if given.is_empty() {
        default
    } else {
        given.to_vec()
    }
}

impl Polar {
    /// The polar of scenario `file` as text: what was sailed, then the [`markdown`] table.
    pub fn text(&self, file: &std::path::Path) -> String {
        format!(
            "polar of {} (wind {:.2} m/s, {} seed(s), {} s measured after {} s):\n\n{}",
            file.display(),
            self.wind_m_s,
            self.opts.seeds.len(),
            self.opts.measure_s,
            self.opts.settle_s,
            markdown(&self.rows)
        )
    }
}

/// The rows as a Markdown table, with the heading of the best VMG under it.
pub fn markdown(rows: &[PolarRow]) -> String {
    let mut s = String::from(
        "| theta deg | speed m/s | VMG m/s | leeway deg | rudder deg | stalled |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let (t, v, g) = (r.theta_deg, r.speed_m_s, r.vmg_m_s);
        let (l, d, st) = (r.leeway_deg, r.rudder_deg, 100.0 * r.stalled);
        s.push_str(&format!(
            "| {t:.1} | {v:.3} | {g:.3} | {l:+.1} | {d:+.1} | {st:.0} % |\n"
        ));
    }
    if let Some(b) = best_vmg(rows) {
        s.push_str(&format!(
            "\nbest VMG: {:.3} m/s at theta {:.1} deg\n",
            b.vmg_m_s, b.theta_deg
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_scenarios::Campaign;

    fn run() -> RunSpec {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenarios/paper-theta-sweep.toml");
        Campaign::load(&file)
            .expect("the shipped campaign")
            .runs
            .get(0)
            .expect("a run")
    }

    fn opts(thetas: &[f64]) -> PolarOptions {
        PolarOptions {
            thetas_deg: thetas.to_vec(),
            seeds: vec![1, 2],
            settle_s: 20.0,
            measure_s: 30.0,
            ..PolarOptions::default()
        }
    }

    #[test]
    fn the_shipped_boat_makes_ground_to_windward_close_hauled_and_none_on_a_beam_reach() {
        let rows = polar(&run(), &opts(&[45.0, 90.0])).expect("polar");
        let (close, beam) = (&rows[0], &rows[1]);
        assert!(close.vmg_m_s > 0.2, "{close:?}");
        assert!(beam.vmg_m_s.abs() < 0.05, "{beam:?}");
        // A beam reach is faster through the water than close-hauled.
        assert!(beam.speed_m_s > close.speed_m_s, "{rows:?}");
        // VMG is the speed's upwind part: never more than the speed.
        assert!(close.vmg_m_s < close.speed_m_s);
        // The side force carries the boat to leeward (clockwise of +theta), a few degrees.
        assert!(
            close.leeway_deg > 0.0 && close.leeway_deg < 15.0,
            "{close:?}"
        );
        assert_eq!(best_vmg(&rows).map(|r| r.theta_deg), Some(45.0));
    }

    #[test]
    fn the_same_setup_and_seeds_sail_the_same_polar() {
        let a = polar(&run(), &opts(&[40.0])).expect("polar");
        let b = polar(&run(), &opts(&[40.0])).expect("polar");
        assert_eq!(a, b);
        let mut other = opts(&[40.0]);
        other.seeds = vec![3];
        assert_ne!(a, polar(&run(), &other).expect("polar"));
    }

    #[test]
    fn bad_options_are_named() {
        let r = run();
        let e = polar(&r, &opts(&[0.0])).unwrap_err();
        assert_eq!(e, PolarError::Theta(0.0));
        assert!(e.to_string().contains("(0, 180)"), "{e}");
        assert_eq!(polar(&r, &opts(&[])), Err(PolarError::Empty("thetas")));
        let mut o = opts(&[40.0]);
        o.seeds.clear();
        assert_eq!(polar(&r, &o), Err(PolarError::Empty("seeds")));
        let mut o = opts(&[40.0]);
        o.measure_s = f64::NAN;
        let e = polar(&r, &o).unwrap_err();
        assert!(e.to_string().starts_with("measure_s = NaN"), "{e}");
        let mut o = opts(&[180.0]);
        o.settle_s = 1.0;
        assert_eq!(polar(&r, &o), Err(PolarError::Theta(180.0)));
    }

    #[test]
    fn the_table_names_the_best_vmg() {
        let row = |theta_deg, vmg_m_s| PolarRow {
            theta_deg,
            speed_m_s: 0.5,
            vmg_m_s,
            leeway_deg: 2.0,
            rudder_deg: 1.0,
            stalled: 0.25,
        };
        let md = markdown(&[row(40.0, 0.30), row(45.0, 0.33), row(50.0, 0.33)]);
        assert!(
            md.contains("| 45.0 | 0.500 | 0.330 | +2.0 | +1.0 | 25 % |"),
            "{md}"
        );
        assert!(
            md.ends_with("best VMG: 0.330 m/s at theta 45.0 deg\n"),
            "{md}"
        );
    }

    #[test]
    fn a_request_takes_the_defaults_it_does_not_give_and_the_scenarios_stall_speed() {
        let req = Request {
            scenario: std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../scenarios/paper-theta-sweep.toml"),
            thetas_deg: vec![45.0],
            settle_s: Some(1.0),
            measure_s: Some(2.0),
            ..Request::default()
        };
        let p = super::run(&req).expect("polar");
        assert_eq!(p.opts.seeds, PolarOptions::default().seeds);
        assert_eq!(p.opts.stall_speed_m_s, 0.2);
        assert_eq!(p.rows.len(), 1);
        assert!(
            p.text(&req.scenario).starts_with("polar of "),
            "{}",
            p.text(&req.scenario)
        );
        let bad = Request {
            measure_s: Some(-1.0),
            ..req.clone()
        };
        assert!(super::run(&bad)
            .unwrap_err()
            .to_string()
            .starts_with("polar: measure_s"));
    }
}
