//! `sailbench sensitivity`: how the campaign's energies and its cheapest angle move when the
//! course's bars move by a few decimetres (the paper gives no coordinates) and the wind over
//! the fans' band (the paper gives 1.2-1.4 m/s). Every variant sails the same runs with one
//! change; the table shows per variant the energy per loop and the tacks per loop at every
//! angle, the cheapest angle and whether the paper's order claims hold.

use serde::Serialize;

use crate::fidelity::{argmin, order_failures};
use crate::study::StudyError;
use sailbench_scenarios::campaign::{parallel_map, sail_one};
use sailbench_scenarios::plan::{Campaign, RunSpec};
use sailbench_scenarios::summary::{theta_key, Summary};

/// One change to every run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Change {
    /// The campaign as it is.
    None,
    /// A course bar moved by metres (`left`, `middle`, `right`, `upper`, `lower`).
    Bar(&'static str, f64),
    /// The mean wind set to m/s.
    Wind(f64),
}

impl Change {
    /// A short label.
    pub fn label(&self) -> String {
        match self {
            Self::None => "as shipped".into(),
            Self::Bar(b, d) => format!("{b} bar {d:+} m"),
            Self::Wind(w) => format!("wind {w} m/s"),
        }
    }

    fn apply(&self, r: &mut RunSpec) {
        let c = &mut r.setup.boat.controller.course;
        match *self {
            Self::None => {}
            Self::Bar(b, d) => {
                let slot = match b {
                    "left" => &mut c.left_bar_x_m,
                    "middle" => &mut c.middle_bar_x_m,
                    "right" => &mut c.right_bar_x_m,
                    "upper" => &mut c.upper_bar_y_m,
                    _ => &mut c.lower_bar_y_m,
                };
                *slot += d;
            }
            Self::Wind(w) => {
                r.setup.physics.env.wind.mean_speed_m_s = w;
                r.wind_m_s = w;
            }
        }
    }
}

/// The bars.
pub const BARS: [&str; 5] = ["left", "middle", "right", "upper", "lower"];

/// The shipped campaign, each bar by -delta and +delta, and each wind of `winds`.
pub fn changes(delta: f64, winds: &[f64]) -> Vec<Change> {
    let mut v = vec![Change::None];
    for b in BARS {
        v.push(Change::Bar(b, -delta));
        v.push(Change::Bar(b, delta));
    }
    v.extend(winds.iter().map(|w| Change::Wind(*w)));
    v
}

/// One angle of an [`Outcome`]: (theta, mean energy per loop J, most frequent tacks per
/// loop, mean loop time s, wall contacts, runs that did not finish).
pub type ThetaRow = (f64, f64, u32, f64, u32, usize);

/// What one variant gave.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// The change.
    pub label: String,
    /// Per angle: see [`ThetaRow`].
    pub per_theta: Vec<ThetaRow>,
    /// The cheapest angle.
    pub argmin: Option<f64>,
    /// The paper's order claims this variant breaks (see [`order_failures`]).
    pub broken: Vec<String>,
}

/// `sailbench sensitivity`'s request.
#[derive(Debug, Clone)]
pub struct Request {
    /// The campaign varied.
    pub scenario: std::path::PathBuf,
    /// Each bar moved by minus and plus this, m.
    pub delta: f64,
    /// The wind speeds sailed, m/s.
    pub winds: Vec<f64>,
    /// Only the runs of these seeds (all when empty).
    pub seeds: Vec<u64>,
    /// The table whose cheapest angle the claims are checked against.
    pub reference: std::path::PathBuf,
    /// Runs at once.
    pub jobs: usize,
}

/// `sailbench sensitivity`: checks the request, loads the campaign and the table, and
/// [`sweep`]s every change of [`changes`].
pub fn run(req: &Request, progress: &dyn Fn(&str)) -> Result<Vec<Outcome>, StudyError> {
    let input = StudyError::Input;
    if !(req.delta.is_finite() && req.delta > 0.0 && req.delta <= 2.0) {
        return Err(input(format!(
            "--delta {}: expected a distance in (0, 2] m",
            req.delta
        )));
    }
    if let Some(w) = req
        .winds
        .iter()
        .find(|w| !(w.is_finite() && **w > 0.0 && **w <= 10.0))
    {
        return Err(input(format!(
            "--winds: {w} is not a wind speed in (0, 10] m/s"
        )));
    }
    let campaign = Campaign::load(&req.scenario)?;
    let reference = crate::report::Reference::load(&req.reference)?;
    let best = crate::fidelity::table_best(&reference)
        .ok_or_else(|| input(format!("{}: no energies", req.reference.display())))?;
    let changes = changes(req.delta, &req.winds);
    sweep(&campaign, &changes, &req.seeds, best, req.jobs, progress).map_err(input)
}

/// Sails every change on the runs of `campaign` whose seed is in `seeds` (all when empty),
/// `jobs` at once; `best` is the angle the claims are checked against.
pub fn sweep(
    campaign: &Campaign,
    changes: &[Change],
    seeds: &[u64],
    best: f64,
    jobs: usize,
    progress: &dyn Fn(&str),
) -> Result<Vec<Outcome>, String> {
    let base: Vec<RunSpec> = campaign
        .runs
        .iter()
        .filter(|r| seeds.is_empty() || seeds.contains(&r.seed))
        .map(|mut r| {
            r.plan.report.series_every_steps = None;
            r
        })
        .collect();
    let mut out = Vec::new();
    for ch in changes {
        let runs: Vec<RunSpec> = base
            .iter()
            .cloned()
            .map(|mut r| {
                ch.apply(&mut r);
                r
            })
            .collect();
        if let Some(r) = runs.first() {
            r.setup
                .boat
                .controller
                .course
                .validate(ch.label())
                .map_err(|e| e.to_string())?;
        }
        let results: Vec<_> = parallel_map(&runs, jobs, sail_one)
            .into_iter()
            .zip(&runs)
            .map(|(r, spec)| r.map(|x| x.0).map_err(|e| format!("run {}: {e}", spec.id)))
            .collect::<Result<_, _>>()?;
        let s = Summary::of("sensitivity", &results, &[], false);
        let mut thetas: Vec<f64> = campaign.scenario.runs.theta_deg.clone();
        thetas.sort_by(f64::total_cmp);
        let per_theta: Vec<_> = thetas
            .iter()
            .filter_map(|t| {
                s.by_theta.get(&theta_key(*t)).map(|th| {
                    (
                        *t,
                        th.energy_per_loop_j.mean,
                        th.tacks_per_loop_mode,
                        th.loop_time_s.mean,
                        th.left_pool,
                        th.runs - th.finished,
                    )
                })
            })
            .collect();
        let e: Vec<(f64, f64)> = per_theta.iter().map(|p| (p.0, p.1)).collect();
        let o = Outcome {
            label: ch.label(),
            argmin: argmin(&e),
            broken: order_failures(&e, best),
            per_theta,
        };
        progress(&format!(
            "{}: argmin {:?}, {} claims broken",
            o.label,
            o.argmin,
            o.broken.len()
        ));
        out.push(o);
    }
    Ok(out)
}

/// The outcomes as a Markdown table: energies per loop (J) and tacks per loop per angle, the
/// cheapest angle and the claims broken; then, for a variant that breaks any, which.
pub fn markdown(outcomes: &[Outcome]) -> String {
    let thetas: Vec<f64> = outcomes
        .first()
        .map(|o| o.per_theta.iter().map(|p| p.0).collect())
        .unwrap_or_default();
    let mut s = String::from("| variant |");
    for t in &thetas {
        s.push_str(&format!(" E{t} |"));
    }
    s.push_str(" argmin | paper order | tacks/loop | loop s |\n|---|");
    for _ in &thetas {
        s.push_str("---|");
    }
    s.push_str("---|---|---|---|\n");
    for o in outcomes {
        s.push_str(&format!("| {} |", o.label));
        for p in &o.per_theta {
            s.push_str(&format!(" {:.1} |", p.1));
        }
        let join = |f: &dyn Fn(&ThetaRow) -> String| {
            o.per_theta.iter().map(f).collect::<Vec<_>>().join("/")
        };
        s.push_str(&format!(
            " {} | {} | {} | {} |\n",
            o.argmin.map_or("-".into(), |a| format!("{a}")),
            if o.broken.is_empty() {
                "kept".to_owned()
            } else {
                format!("{} broken", o.broken.len())
            },
            join(&|p| p.2.to_string()),
            join(&|p| format!("{:.0}", p.3)),
        ));
    }
    for o in outcomes.iter().filter(|o| !o.broken.is_empty()) {
        s.push_str(&format!("\n{}: {}", o.label, o.broken.join("; ")));
        let trouble: Vec<String> = o
            .per_theta
            .iter()
            .filter(|p| p.4 > 0 || p.5 > 0)
            .map(|p| {
                format!(
                    "{} deg: {} wall contacts, {} runs unfinished",
                    p.0, p.4, p.5
                )
            })
            .collect();
        if !trouble.is_empty() {
            s.push_str(&format!(" ({})", trouble.join(", ")));
        }
    }
    if outcomes.iter().any(|o| !o.broken.is_empty()) {
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn changes_cover_every_bar_both_ways_and_each_wind() {
        let c = changes(0.2, &[1.2, 1.4]);
        assert_eq!(c.len(), 1 + 10 + 2);
        assert_eq!(c[1].label(), "left bar -0.2 m");
        assert_eq!(c[12].label(), "wind 1.4 m/s");
    }

    #[test]
    fn a_request_out_of_range_is_refused_before_sailing() {
        // The shipped scenario and table are scenarios/'s.
        let dir = &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        let req = Request {
            scenario: dir.join("paper-theta-sweep.toml"),
            delta: 0.0,
            winds: vec![1.3],
            seeds: vec![1],
            reference: dir.join("reference/paper-table1.toml"),
            jobs: 1,
        };
        let e = run(&req, &|_| {}).unwrap_err().to_string();
        assert_eq!(e, "--delta 0: expected a distance in (0, 2] m");
        let winds = Request {
            delta: 0.2,
            winds: vec![1.3, 11.0],
            ..req.clone()
        };
        let e = run(&winds, &|_| {}).unwrap_err().to_string();
        assert_eq!(e, "--winds: 11 is not a wind speed in (0, 10] m/s");
        let missing = Request {
            delta: 0.2,
            reference: dir.join("no-such-table.toml"),
            ..req
        };
        let e = run(&missing, &|_| {}).unwrap_err().to_string();
        assert!(e.contains("no-such-table.toml"), "{e}");
    }
}
