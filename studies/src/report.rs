//! `sailbench report`: the paper's Table I and Figs. 8-12 from a campaign directory, the
//! ground per close-hauled leg against θ beside the bare geometry (`ground_per_leg`), the stop
//! events by loop, and the energy-time fits that predict a long cruise.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use crate::chart::{color, e2s, labelled_lines, legend, plot_both, Frame};
use sailbench_rigs::SeriesRow;
use sailbench_scenarios::campaign::{read_result, run_dir, CampaignFile};
use sailbench_scenarios::summary::{counts_text, RunResult, Stat, Summary};

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The reference table.
    #[error(transparent)]
    Reference(#[from] sailbench_params::ParamsError),
    /// Drawing a figure failed.
    #[error("figure {figure}: {message}")]
    Plot {
        /// The figure file.
        figure: String,
        /// What went wrong.
        message: String,
    },
    /// The campaign directory.
    #[error(transparent)]
    Campaign(#[from] sailbench_scenarios::campaign::CampaignError),
    /// An argument out of its range.
    #[error("{key} = {value}: expected {expected}")]
    Invalid {
        /// The argument.
        key: String,
        /// Its value.
        value: String,
        /// What was expected.
        expected: String,
    },
}

pub(crate) fn file_err(path: &Path) -> impl Fn(String) -> ReportError + '_ {
    move |message| ReportError::File {
        path: path.to_path_buf(),
        message,
    }
}

/// The measured table a campaign is compared with (the paper's Table I format).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    /// Where it comes from.
    #[serde(default)]
    pub source: String,
    /// Heading angles, degrees.
    pub heading_angle_deg: Vec<f64>,
    /// Total energy of the loops, J.
    pub total_energy_5_loops_j: Vec<f64>,
    /// Energy per loop, J.
    pub energy_per_loop_j: Vec<f64>,
    /// Energy per tack, J.
    pub tacking_energy_j: Vec<f64>,
    /// Tacks per loop.
    #[serde(default)]
    pub tacks_per_loop: Vec<f64>,
    /// Anything else the file holds.
    #[serde(flatten)]
    pub other: BTreeMap<String, toml::Value>,
}

impl Reference {
    /// Reads a reference table; every list must have one value per angle.
    pub fn load(path: &Path) -> Result<Self, sailbench_params::ParamsError> {
        let file = path.display().to_string();
        let text = sailbench_params::read(path)?;
        let r: Reference = sailbench_params::parse(&text, &file)?;
        let n = r.heading_angle_deg.len();
        for (key, len) in [
            ("total_energy_5_loops_j", r.total_energy_5_loops_j.len()),
            ("energy_per_loop_j", r.energy_per_loop_j.len()),
            ("tacking_energy_j", r.tacking_energy_j.len()),
        ] {
            if len != n {
                return Err(sailbench_params::ParamsError::Invalid {
                    file,
                    key: key.into(),
                    value: format!("{len} values"),
                    expected: format!("{n} values, one per heading_angle_deg"),
                });
            }
        }
        Ok(r)
    }

    /// The index of `theta` in the table.
    pub fn index_of(&self, theta: f64) -> Option<usize> {
        self.heading_angle_deg
            .iter()
            .position(|t| (t - theta).abs() < 1e-9)
    }
}

fn pm(s: &Stat) -> String {
    s.pm(1)
}

fn thetas(summary: &Summary) -> Vec<(f64, &sailbench_scenarios::summary::ThetaSummary)> {
    let mut v: Vec<(f64, _)> = summary
        .by_theta
        .iter()
        .filter_map(|(k, s)| k.parse::<f64>().ok().map(|t| (t, s)))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

/// Table I as Markdown: total energy of the loops, energy per loop, tacking energy (mean ± sd
/// over seeds) next to the reference, with the tacks per loop under both counts (the mode,
/// then every count with the loops that had it: `3×32 4×8`), loop time, return time, stall
/// time and stop events per loop. The paper's tacks stand beside the turns, the count they
/// are compared with (`docs/mechanism.md`, "What counts as what").
pub fn table_markdown(summary: &Summary, reference: Option<&Reference>) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| θ (deg) | runs | total energy (J) | paper | energy per loop (J) | paper | Δ | tacking energy (J) | paper | Δ | turns/loop | paper | θ switches/loop | loop time (s) | return (s) | stall time (s) | stops/loop | left pool |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for (t, th) in thetas(summary) {
        let r = reference.and_then(|r| r.index_of(t).map(|i| (r, i)));
        let paper = |f: &dyn Fn(&Reference, usize) -> Option<f64>| {
            r.and_then(|(r, i)| f(r, i))
                .map_or("-".into(), |v| format!("{v}"))
        };
        let delta = |model: f64, f: &dyn Fn(&Reference, usize) -> Option<f64>| {
            r.and_then(|(r, i)| f(r, i))
                .map_or("-".into(), |p| format!("{:+.1} %", 100.0 * (model - p) / p))
        };
        let tot = |r: &Reference, i: usize| r.total_energy_5_loops_j.get(i).copied();
        let per = |r: &Reference, i: usize| r.energy_per_loop_j.get(i).copied();
        let tack = |r: &Reference, i: usize| r.tacking_energy_j.get(i).copied();
        let tpl = |r: &Reference, i: usize| r.tacks_per_loop.get(i).copied();
        let _ = writeln!(
            s,
            "| {t} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} ({}) | {} | {} ({}) | {:.1} | {:.1} | {:.1} | {:.2} ({}) | {} |",
            th.runs,
            pm(&th.total_energy_j),
            paper(&tot),
            pm(&th.energy_per_loop_j),
            paper(&per),
            delta(th.energy_per_loop_j.mean, &per),
            th.tacking_energy_j.pm(2),
            paper(&tack),
            delta(th.tacking_energy_j.mean, &tack),
            th.tacks_per_loop_mode,
            counts_text(&th.tacks_per_loop_counts),
            paper(&tpl),
            th.theta_switches_per_loop_mode,
            counts_text(&th.theta_switches_per_loop_counts),
            th.loop_time_s.mean,
            th.return_time_s.mean,
            th.stall_time_s.mean,
            th.stop_events_per_loop.mean,
            counts_text(&th.stop_events_per_loop_counts),
            th.left_pool,
        );
    }
    s
}

/// The ground made to windward over the close-hauled legs at one θ, beside the bare geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LegGround {
    /// θ, degrees.
    pub theta_deg: f64,
    /// Ground to windward per close-hauled leg over every such leg of every run, m.
    pub windward_m: Stat,
    /// The bare geometry: the tacking region's width × cot θ, m (a leg from bar to bar at
    /// exactly θ off the wind, with no leeway and no overshoot).
    pub geometry_m: f64,
}

/// Per θ (ascending), the ground to windward of every close-hauled leg in `results`
/// (`legs.csv`'s `windward_m`), beside `region_m` × cot θ, where `region_m` is the tacking
/// region's width (right bar − middle bar).
pub fn ground_per_leg(results: &[RunResult], region_m: f64) -> Vec<LegGround> {
    let mut by: BTreeMap<String, (f64, Vec<f64>)> = BTreeMap::new();
    for r in results {
        let t = r.record.theta_deg;
        let e = by
            .entry(sailbench_scenarios::summary::theta_key(t))
            .or_insert((t, Vec::new()));
        e.1.extend(
            r.record
                .legs
                .iter()
                .filter(|l| l.close_hauled().is_some())
                .map(|l| l.windward_m),
        );
    }
    let mut v: Vec<LegGround> = by
        .into_values()
        .map(|(t, w)| LegGround {
            theta_deg: t,
            windward_m: Stat::of(&w),
            geometry_m: region_m / t.to_radians().tan(),
        })
        .collect();
    v.sort_by(|a, b| a.theta_deg.total_cmp(&b.theta_deg));
    v
}

/// The ground per close-hauled leg as Markdown, one row per θ.
pub fn ground_markdown(rows: &[LegGround], region_m: f64) -> String {
    let mut s = String::from("\n## Ground to windward per close-hauled leg\n\n");
    let _ = writeln!(
        s,
        "| θ (deg) | legs | ground per leg (m) | bare geometry, {region_m:.2} m × cot θ (m) | ratio |\n|---|---|---|---|---|"
    );
    for g in rows {
        let ratio = g.windward_m.mean / g.geometry_m;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} | {ratio:.2} |",
            g.theta_deg,
            g.windward_m.n,
            g.windward_m.pm(2),
            g.geometry_m
        );
    }
    s
}

/// Stop events per loop at each θ as Markdown: a row per θ, a column per loop (the events
/// summed over the runs that sailed that loop, and how many did), then all loops.
pub fn stops_markdown(results: &[RunResult]) -> String {
    let mut by: BTreeMap<String, (f64, Vec<(u32, u32)>)> = BTreeMap::new();
    for r in results {
        let t = r.record.theta_deg;
        let e = by
            .entry(sailbench_scenarios::summary::theta_key(t))
            .or_insert((t, Vec::new()));
        for (i, l) in r.record.loops.iter().enumerate() {
            if e.1.len() <= i {
                e.1.resize(i + 1, (0, 0));
            }
            e.1[i].0 += l.stop_events;
            e.1[i].1 += 1;
        }
    }
    let mut rows: Vec<(f64, Vec<(u32, u32)>)> = by.into_values().collect();
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let loops = rows.iter().map(|r| r.1.len()).max().unwrap_or(0);
    let mut s = String::from(
        "\n## Stop events per loop\n\nStop events (`docs/mechanism.md`: under the stop speed for longer than the stop time) in each loop, summed over the runs that sailed it (`events / runs`).\n\n| θ (deg) |",
    );
    for k in 1..=loops {
        let _ = write!(s, " loop {k} |");
    }
    s.push_str(" all loops |\n|---|");
    s.push_str(&"---|".repeat(loops + 1));
    s.push('\n');
    for (t, per) in &rows {
        let _ = write!(s, "| {t} |");
        for k in 0..loops {
            match per.get(k) {
                Some((ev, n)) => {
                    let _ = write!(s, " {ev} / {n} |");
                }
                None => s.push_str(" - |"),
            }
        }
        let (ev, n) = per.iter().fold((0, 0), |(a, b), (ev, n)| (a + ev, b + n));
        let _ = writeln!(s, " {ev} / {n} |");
    }
    s
}

/// How often each θ is the cheapest when the sweep is read seed by seed: for every seed whose
/// runs at every θ finished, the θ of least energy per loop. Gives (θ ascending, seeds it won)
/// and the seeds counted; a spread over θ says how firmly the campaign's mean picks its angle.
pub fn argmin_by_seed(results: &[RunResult]) -> (Vec<(f64, usize)>, usize) {
    let mut thetas: Vec<f64> = Vec::new();
    let mut by_seed: BTreeMap<u64, Vec<(f64, Option<f64>)>> = BTreeMap::new();
    for r in results {
        let t = r.record.theta_deg;
        if !thetas.contains(&t) {
            thetas.push(t);
        }
        let n = r.record.loops.len();
        let per_loop = (r.record.finished && n > 0)
            .then(|| r.record.loops.iter().map(|l| l.energy_j).sum::<f64>() / n as f64);
        by_seed
            .entry(r.record.seed)
            .or_default()
            .push((t, per_loop));
    }
    thetas.sort_by(f64::total_cmp);
    let mut wins: Vec<(f64, usize)> = thetas.iter().map(|t| (*t, 0)).collect();
    let mut counted = 0;
    for runs in by_seed.values() {
        let all = thetas
            .iter()
            .all(|t| runs.iter().any(|(rt, e)| rt == t && e.is_some()));
        if !all {
            continue;
        }
        let e: Vec<(f64, f64)> = runs
            .iter()
            .filter_map(|(t, e)| e.map(|e| (*t, e)))
            .collect();
        if let Some(best) = crate::fidelity::argmin(&e) {
            counted += 1;
            if let Some(w) = wins.iter_mut().find(|w| w.0 == best) {
                w.1 += 1;
            }
        }
    }
    (wins, counted)
}

/// [`argmin_by_seed`] as Markdown.
pub fn argmin_markdown(results: &[RunResult]) -> String {
    let (wins, n) = argmin_by_seed(results);
    let mut s = format!(
        "\n## The cheapest angle seed by seed\n\nP(argmin = θ) over the {n} seeds whose runs finished at every θ: the share of those seeds whose energy per loop is least at θ (over the frozen plausible ranges instead of the seeds: `sailbench explore`, `scenarios/explore/README.md`).\n\n| θ (deg) |"
    );
    for (t, _) in &wins {
        let _ = write!(s, " {t} |");
    }
    s.push_str("\n|---|");
    s.push_str(&"---|".repeat(wins.len()));
    s.push_str("\n| P(argmin = θ) |");
    for (_, w) in &wins {
        let p = if n > 0 { *w as f64 / n as f64 } else { 0.0 };
        let _ = write!(s, " {p:.2} ({w}/{n}) |");
    }
    s.push('\n');
    s
}

/// One run's energy-time line fit `E = a t + b`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LineFit {
    /// Slope, W.
    pub a_w: f64,
    /// Intercept, J.
    pub b_j: f64,
    /// Coefficient of determination.
    pub r2: f64,
}

/// Least squares of `y = a x + b`.
pub fn fit_line(x: &[f64], y: &[f64]) -> Option<LineFit> {
    let n = x.len().min(y.len());
    if n < 2 {
        return None;
    }
    let mx = x[..n].iter().sum::<f64>() / n as f64;
    let my = y[..n].iter().sum::<f64>() / n as f64;
    let sxx: f64 = x[..n].iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x[..n]
        .iter()
        .zip(&y[..n])
        .map(|(a, b)| (a - mx) * (b - my))
        .sum();
    if sxx <= 0.0 {
        return None;
    }
    let a = sxy / sxx;
    let b = my - a * mx;
    let ss_tot: f64 = y[..n].iter().map(|v| (v - my).powi(2)).sum();
    let ss_res: f64 = x[..n]
        .iter()
        .zip(&y[..n])
        .map(|(xi, yi)| (yi - (a * xi + b)).powi(2))
        .sum();
    let r2 = if ss_tot > 0.0 {
        1.0 - ss_res / ss_tot
    } else {
        1.0
    };
    Some(LineFit { a_w: a, b_j: b, r2 })
}

/// One run's long-run prediction: its energy-time line carried on to a cruise, and that
/// cruise's energy per loop and per metre of course at the run's own loop time and track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LongRun {
    /// Energy of the cruise, J: `a·cruise_s + b`.
    pub energy_j: f64,
    /// That energy per loop, J: the cruise sails `cruise_s / loop time` loops.
    pub per_loop_j: Option<f64>,
    /// That energy per metre of course sailed, J/m: per loop over the track of a loop.
    pub per_m_j: Option<f64>,
}

/// The long run of one run's fit over a cruise of `cruise_s` seconds. The loop time and the
/// course length of a loop are the means over the run's completed loops (`distance_m`, the
/// track the report service integrates from the boat's speed); a run without a completed
/// loop, or whose loops have no time or no track, has no per-loop and per-metre figure.
pub fn long_run(fit: &LineFit, cruise_s: f64, loops: &[sailbench_rigs::LoopRecord]) -> LongRun {
    let energy_j = fit.a_w * cruise_s + fit.b_j;
    let n = loops.len() as f64;
    let loop_s = loops.iter().map(|l| l.time_s).sum::<f64>() / n;
    let loop_m = loops.iter().map(|l| l.distance_m).sum::<f64>() / n;
    let per_loop_j = (cruise_s > 0.0 && loop_s.is_finite() && loop_s > 0.0)
        .then(|| energy_j * loop_s / cruise_s);
    let per_m_j = per_loop_j
        .filter(|_| loop_m.is_finite() && loop_m > 0.0)
        .map(|e| e / loop_m);
    LongRun {
        energy_j,
        per_loop_j,
        per_m_j,
    }
}

/// Per theta: the energy-time fits over its runs and the predicted energy of a cruise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CruisePrediction {
    /// Heading angle, degrees.
    pub theta_deg: f64,
    /// Runs fitted.
    pub runs: usize,
    /// Slope over runs, W.
    pub a_w: Stat,
    /// Intercept over runs, J.
    pub b_j: Stat,
    /// R² over runs.
    pub r2: Stat,
    /// Cruise length, s.
    pub cruise_s: f64,
    /// Predicted energy of the cruise, J: mean and sd over the runs' fits.
    pub energy_j: Stat,
    /// The cruise's energy per loop, J, at each run's loop time (runs with a loop).
    pub energy_per_loop_j: Stat,
    /// The cruise's energy per metre of course sailed, J/m (runs with a loop and a track).
    pub energy_per_m_j: Stat,
}

/// The angle of the lowest mean among `preds` by `f` (none where no prediction has one).
fn cheapest(preds: &[CruisePrediction], f: fn(&CruisePrediction) -> &Stat) -> Option<f64> {
    preds
        .iter()
        .filter(|p| f(p).n > 0)
        .min_by(|a, b| f(a).mean.total_cmp(&f(b).mean))
        .map(|p| p.theta_deg)
}

/// The long-run table: per theta the energy-time fit, the cruise energy of `cruise_s`, and
/// that energy per loop and per metre of course; then which angle each column finds cheapest
/// and which of them answers the paper's question.
pub fn cruise_markdown(preds: &[CruisePrediction], cruise_s: f64) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\nThe long run: the energy-time line E = a·t + b of each run carried on to a cruise of \
         {cruise_s:.0} s (cruise energy a·{cruise_s:.0} s + b), then that energy per loop (at the \
         run's loop time) and per metre of course (over the track it sails a loop); mean ± sd \
         over runs.\n"
    );
    let _ = writeln!(
        md,
        "| θ (deg) | runs | a (W) | b (J) | R² | cruise energy (J) | per loop (J) | per metre (J/m) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    let or_dash = |s: &Stat, digits: usize| {
        if s.n == 0 {
            "-".to_string()
        } else {
            s.pm(digits)
        }
    };
    for p in preds {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.4} | {} | {} | {} |",
            p.theta_deg,
            p.runs,
            p.a_w.pm(3),
            p.b_j.pm(1),
            p.r2.mean,
            p.energy_j.pm(0),
            or_dash(&p.energy_per_loop_j, 1),
            or_dash(&p.energy_per_m_j, 2),
        );
    }
    let name = |t: Option<f64>| t.map_or("-".to_string(), |t| format!("θ = {t}°"));
    let _ = writeln!(
        md,
        "\nCheapest per loop: {}; per metre: {}; per {cruise_s:.0} s: {}. The paper's question, \
         the cheapest θ for a course, is answered per loop: a loop is the course, and every θ \
         sails it. The cruise energy ranks the angles by power (energy per unit time), so a θ that \
         is slow round the course can look cheap there while each loop costs more; per metre \
         divides by the track each θ sails, which differs between angles.",
        name(cheapest(preds, |p| &p.energy_per_loop_j)),
        name(cheapest(preds, |p| &p.energy_per_m_j)),
        name(cheapest(preds, |p| &p.energy_j)),
    );
    md
}

/// What [`write`] produced.
#[derive(Debug)]
pub struct Written {
    /// The Markdown report (also in `report.md`).
    pub markdown: String,
    /// Files written.
    pub written: Vec<PathBuf>,
}

fn read_series(path: &Path) -> Result<Vec<SeriesRow>, ReportError> {
    let mut r = csv::Reader::from_path(path).map_err(|e| file_err(path)(e.to_string()))?;
    let mut rows = Vec::new();
    for row in r.deserialize() {
        rows.push(row.map_err(|e| file_err(path)(e.to_string()))?);
    }
    Ok(rows)
}

/// Loads a campaign directory's results.
pub fn load_dir(dir: &Path) -> Result<(CampaignFile, Vec<RunResult>, Summary), ReportError> {
    let meta_path = dir.join("campaign.json");
    let max = sailbench_scenarios::campaign::MAX_CAMPAIGN_FILE_BYTES;
    let text = sailbench_params::read_text_up_to(&meta_path, max)
        .map_err(|e| file_err(&meta_path)(format!("not a campaign directory: {e}")))?;
    let meta: CampaignFile =
        serde_json::from_str(&text).map_err(|e| file_err(&meta_path)(e.to_string()))?;
    let mut results = Vec::new();
    for id in &meta.runs {
        if let Some(r) = read_result(dir, id)? {
            results.push(r);
        }
    }
    let sp = dir.join("summary.json");
    let text =
        sailbench_params::read_text_up_to(&sp, max).map_err(|e| file_err(&sp)(e.to_string()))?;
    let summary: Summary = serde_json::from_str(&text).map_err(|e| file_err(&sp)(e.to_string()))?;
    Ok((meta, results, summary))
}

/// The loop of a run the figures show: the second, clear of the start (the first when it has
/// one only).
fn shown_loop(run: &RunResult) -> u32 {
    u32::from(run.record.loops.len() > 1)
}

/// A line between two points of the pool, m.
type Bar = ((f64, f64), (f64, f64));

/// The pool in metres with its bars drawn, for the trajectory figures.
fn pool_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    font: u32,
    (width, length): (f64, f64),
    bars: &[Bar],
) -> Result<
    ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    String,
> {
    let frame = Frame {
        margin: 8,
        label_areas: (32, 36),
        ..Frame::new(caption, font, 36, ("x (m)", "y (m)"))
    };
    let mut ch = frame.on(area, 0.0..width, 0.0..length)?;
    let style = ShapeStyle::from(&RGBColor(150, 150, 150)).stroke_width(1);
    for b in bars {
        ch.draw_series(LineSeries::new([b.0, b.1], style))
            .map_err(e2s)?;
    }
    Ok(ch)
}

/// Writes the report of campaign `dir` into `out`: `report.md`, `table1.csv`, `fits.csv`,
/// and Figs. 8-12 as SVG and PNG.
pub fn write(
    dir: &Path,
    out: &Path,
    reference: Option<&Reference>,
    cruise_s: f64,
) -> Result<Written, ReportError> {
    if !(cruise_s.is_finite() && cruise_s > 0.0) {
        return Err(ReportError::Invalid {
            key: "cruise length (--cruise-s)".into(),
            value: cruise_s.to_string(),
            expected: "a positive number of seconds".into(),
        });
    }
    let (meta, results, summary) = load_dir(dir)?;
    std::fs::create_dir_all(out).map_err(|e| file_err(out)(e.to_string()))?;
    let mut written = Vec::new();
    let angles: Vec<f64> = thetas(&summary).into_iter().map(|(t, _)| t).collect();

    // Series of every run with one (the first seed's run is the one drawn per theta).
    let mut series: BTreeMap<String, Vec<SeriesRow>> = BTreeMap::new();
    for r in &results {
        let p = run_dir(dir, &r.id).join("series.csv");
        if p.exists() {
            series.insert(r.id.clone(), read_series(&p)?);
        }
    }
    let first_run = |t: f64| -> Option<&RunResult> {
        results
            .iter()
            .filter(|r| r.record.theta_deg == t && series.contains_key(&r.id))
            .min_by_key(|r| r.record.seed)
    };

    // Fits and cruise predictions.
    let mut preds = Vec::new();
    for &t in &angles {
        let mut fits = Vec::new();
        let mut long = Vec::new();
        // A run that did not sail its loops (a time limit, a stall) predicts no cruise: its
        // line is that of a boat that is not going round the course.
        for r in results
            .iter()
            .filter(|r| r.record.theta_deg == t && r.record.finished)
        {
            if let Some(s) = series.get(&r.id) {
                let x: Vec<f64> = s.iter().map(|row| row.t_s).collect();
                let y: Vec<f64> = s.iter().map(|row| row.energy_j).collect();
                if let Some(f) = fit_line(&x, &y) {
                    fits.push(f);
                    long.push(long_run(&f, cruise_s, &r.record.loops));
                }
            }
        }
        if fits.is_empty() {
            continue;
        }
        let col = |f: fn(&LineFit) -> f64| fits.iter().map(f).collect::<Vec<_>>();
        let some = |f: fn(&LongRun) -> Option<f64>| long.iter().filter_map(f).collect::<Vec<_>>();
        preds.push(CruisePrediction {
            theta_deg: t,
            runs: fits.len(),
            a_w: Stat::of(&col(|f| f.a_w)),
            b_j: Stat::of(&col(|f| f.b_j)),
            r2: Stat::of(&col(|f| f.r2)),
            cruise_s,
            energy_j: Stat::of(&long.iter().map(|l| l.energy_j).collect::<Vec<_>>()),
            energy_per_loop_j: Stat::of(&some(|l| l.per_loop_j)),
            energy_per_m_j: Stat::of(&some(|l| l.per_m_j)),
        });
    }

    // Markdown and CSV.
    let mut md = String::new();
    let _ = writeln!(md, "# {}: energy per heading angle\n", meta.scenario);
    md.push_str(&table_markdown(&summary, reference));
    md.push_str(&cruise_markdown(&preds, cruise_s));
    let region_m = meta.course.right_bar_x_m - meta.course.middle_bar_x_m;
    let ground = ground_per_leg(&results, region_m);
    md.push_str(&ground_markdown(&ground, region_m));
    md.push_str(&stops_markdown(&results));
    md.push_str(&argmin_markdown(&results));
    if !summary.failed.is_empty() {
        let _ = writeln!(md, "\nFailed runs:\n");
        for f in &summary.failed {
            let _ = writeln!(md, "- {}: {}", f.id, f.reason);
        }
    }
    let p = out.join("report.md");
    std::fs::write(&p, &md).map_err(|e| file_err(&p)(e.to_string()))?;
    written.push(p);

    let mut w = csv::Writer::from_writer(Vec::new());
    let _ = w.write_record([
        "theta_deg",
        "runs",
        "total_energy_j_mean",
        "total_energy_j_sd",
        "paper_total_energy_j",
        "energy_per_loop_j_mean",
        "energy_per_loop_j_sd",
        "paper_energy_per_loop_j",
        "tacking_energy_j_mean",
        "tacking_energy_j_sd",
        "paper_tacking_energy_j",
        "tacks_per_loop_mode",
        "tacks_per_loop_counts",
        "theta_switches_per_loop_mode",
        "theta_switches_per_loop_counts",
        "loop_time_s_mean",
        "return_time_s_mean",
        "stall_time_s_mean",
        "stop_events_per_loop_mean",
        "stop_events_per_loop_counts",
        "beat_end_right",
        "beat_end_loops",
        "left_pool",
    ]);
    for (t, th) in thetas(&summary) {
        let r = reference.and_then(|r| r.index_of(t).map(|i| (r, i)));
        let pv = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
        let _ = w.write_record([
            t.to_string(),
            th.runs.to_string(),
            th.total_energy_j.mean.to_string(),
            th.total_energy_j.sd.to_string(),
            pv(r.and_then(|(r, i)| r.total_energy_5_loops_j.get(i).copied())),
            th.energy_per_loop_j.mean.to_string(),
            th.energy_per_loop_j.sd.to_string(),
            pv(r.and_then(|(r, i)| r.energy_per_loop_j.get(i).copied())),
            th.tacking_energy_j.mean.to_string(),
            th.tacking_energy_j.sd.to_string(),
            pv(r.and_then(|(r, i)| r.tacking_energy_j.get(i).copied())),
            th.tacks_per_loop_mode.to_string(),
            counts_text(&th.tacks_per_loop_counts),
            th.theta_switches_per_loop_mode.to_string(),
            counts_text(&th.theta_switches_per_loop_counts),
            th.loop_time_s.mean.to_string(),
            th.return_time_s.mean.to_string(),
            th.stall_time_s.mean.to_string(),
            th.stop_events_per_loop.mean.to_string(),
            counts_text(&th.stop_events_per_loop_counts),
            th.beat_end_right.to_string(),
            th.beat_end_loops.to_string(),
            th.left_pool.to_string(),
        ]);
    }
    let p = out.join("table1.csv");
    let bytes = w.into_inner().map_err(|e| file_err(&p)(e.to_string()))?;
    std::fs::write(&p, bytes).map_err(|e| file_err(&p)(e.to_string()))?;
    written.push(p);
    let mut w = csv::Writer::from_writer(Vec::new());
    for p in &preds {
        let _ = w.serialize((
            p.theta_deg,
            p.runs,
            p.a_w.mean,
            p.a_w.sd,
            p.b_j.mean,
            p.b_j.sd,
            p.r2.mean,
            p.cruise_s,
            p.energy_j.mean,
            p.energy_j.sd,
            p.energy_per_loop_j.mean,
            p.energy_per_loop_j.sd,
            p.energy_per_m_j.mean,
            p.energy_per_m_j.sd,
        ));
    }
    let p = out.join("fits.csv");
    let mut bytes = b"theta_deg,runs,a_w_mean,a_w_sd,b_j_mean,b_j_sd,r2_mean,cruise_s,cruise_energy_j_mean,cruise_energy_j_sd,per_loop_j_mean,per_loop_j_sd,per_m_j_mean,per_m_j_sd\n".to_vec();
    bytes.extend(w.into_inner().map_err(|e| file_err(&p)(e.to_string()))?);
    std::fs::write(&p, bytes).map_err(|e| file_err(&p)(e.to_string()))?;
    written.push(p);

    let (pw, pl) = meta.pool_m;
    let c = &meta.course;
    let bars: [Bar; 5] = [
        ((c.left_bar_x_m, 0.0), (c.left_bar_x_m, pl)),
        ((c.middle_bar_x_m, 0.0), (c.middle_bar_x_m, pl)),
        ((c.right_bar_x_m, 0.0), (c.right_bar_x_m, pl)),
        ((0.0, c.upper_bar_y_m), (pw, c.upper_bar_y_m)),
        ((0.0, c.lower_bar_y_m), (pw, c.lower_bar_y_m)),
    ];

    // Fig. 8: every loop of one run per theta, one panel each.
    let panels = angles.len().max(1);
    plot_both!(
        out,
        "fig8_trajectories",
        (300 * panels as u32, 420),
        written,
        |root| {
            let areas = root.split_evenly((1, panels));
            for (i, (&t, area)) in angles.iter().zip(areas.iter()).enumerate() {
                let mut ch = pool_chart(area, &format!("θ = {t}°"), 18, (pw, pl), &bars)?;
                if let Some(run) = first_run(t) {
                    let s = &series[&run.id];
                    ch.draw_series(LineSeries::new(s.iter().map(|r| (r.x_m, r.y_m)), &color(i)))
                        .map_err(e2s)?;
                }
            }
            Ok::<(), String>(())?;
        }
    );

    // One line per theta through its first run's series: `pick` keeps a row as a point.
    type Pick<'p> = &'p dyn Fn(&RunResult, &SeriesRow) -> Option<(f64, f64)>;
    let lines = |pick: Pick<'_>| {
        angles
            .iter()
            .enumerate()
            .filter_map(|(i, &t)| {
                let run = first_run(t)?;
                let pts = series[&run.id].iter().filter_map(|r| pick(run, r));
                Some((format!("θ = {t}°"), color(i), pts.collect()))
            })
            .collect::<Vec<_>>()
    };

    // Fig. 9: one loop per theta overlaid (the second loop, clear of the start).
    plot_both!(out, "fig9_one_loop", (520, 720), written, |root| {
        let mut ch = pool_chart(&root, "One loop per heading angle", 20, (pw, pl), &bars)?;
        let one_loop = |run: &RunResult, r: &SeriesRow| {
            (r.loop_index == shown_loop(run)).then_some((r.x_m, r.y_m))
        };
        labelled_lines(&mut ch, lines(&one_loop), SeriesLabelPosition::MiddleRight)?;
        Ok::<(), String>(())?;
    });

    // Fig. 10: cumulative energy against time.
    let t_max = series
        .values()
        .filter_map(|s| s.last())
        .map(|r| r.t_s)
        .fold(1.0, f64::max);
    let e_max = series
        .values()
        .filter_map(|s| s.last())
        .map(|r| r.energy_j)
        .fold(1.0, f64::max);
    plot_both!(
        out,
        "fig10_cumulative_energy",
        (800, 500),
        written,
        |root| {
            let mut ch = Frame::new("Cumulative energy", 20, 55, ("time (s)", "energy (J)")).on(
                &root,
                0.0..t_max * 1.02,
                0.0..e_max * 1.05,
            )?;
            let energy = |_: &RunResult, r: &SeriesRow| Some((r.t_s, r.energy_j));
            labelled_lines(&mut ch, lines(&energy), SeriesLabelPosition::UpperLeft)?;
            Ok::<(), String>(())?;
        }
    );

    // Fig. 11: power over one loop, at the theta nearest 40.
    let t40 = angles
        .iter()
        .copied()
        .min_by(|a, b| (a - 40.0).abs().total_cmp(&(b - 40.0).abs()));
    if let Some(run) = t40.and_then(first_run) {
        let want = shown_loop(run);
        let rows: Vec<&SeriesRow> = series[&run.id]
            .iter()
            .filter(|r| r.loop_index == want)
            .collect();
        if let (Some(first), Some(last)) = (rows.first(), rows.last()) {
            let (t0, t1) = (first.t_s, last.t_s.max(first.t_s + 1.0));
            let p_max = rows.iter().map(|r| r.power_w).fold(1.0, f64::max);
            let theta = run.record.theta_deg;
            plot_both!(out, "fig11_power_one_loop", (800, 400), written, |root| {
                let mut ch = Frame::new(
                    &format!("Power over one loop, θ = {theta}°"),
                    20,
                    45,
                    ("time in loop (s)", "power (W)"),
                )
                .on(&root, 0.0..(t1 - t0), 0.0..p_max * 1.1)?;
                ch.draw_series(LineSeries::new(
                    rows.iter().map(|r| (r.t_s - t0, r.power_w)),
                    &color(1),
                ))
                .map_err(e2s)?;
                Ok::<(), String>(())?;
            });
        }
    }

    // Fig. 12: energy per loop (box plot over every loop) and tacking energy against theta.
    let (lo, hi) = (
        angles.first().copied().unwrap_or(30.0) - 5.0,
        angles.last().copied().unwrap_or(60.0) + 5.0,
    );
    let by: Vec<(f64, Vec<f64>, Stat)> = thetas(&summary)
        .into_iter()
        .map(|(t, s)| (t, s.loop_energies_j.clone(), s.tacking_energy_j))
        .collect();
    // The paper's energy per loop, for display beside the box plots (as on Table I's side).
    let paper_per_loop: Vec<(f64, f64)> = reference.map_or_else(Vec::new, |r| {
        r.heading_angle_deg
            .iter()
            .copied()
            .zip(r.energy_per_loop_j.iter().copied())
            .filter(|(t, e)| (lo..=hi).contains(t) && e.is_finite())
            .collect()
    });
    let e_hi = by
        .iter()
        .flat_map(|b| b.1.iter())
        .copied()
        .chain(paper_per_loop.iter().map(|p| p.1))
        .fold(1.0, f64::max);
    let tk_hi = by.iter().map(|b| b.2.mean + b.2.sd).fold(1.0, f64::max);
    plot_both!(out, "fig12_energy_vs_theta", (1000, 420), written, |root| {
        let (left, right) = root.split_horizontally(500);
        let mut ch = Frame::new(
            "Energy per loop",
            20,
            50,
            ("θ (deg)", "energy per loop (J)"),
        )
        .on(&left, lo..hi, 0f32..(e_hi * 1.1) as f32)?;
        for (i, (t, e, _)) in by.iter().enumerate() {
            if e.is_empty() {
                continue;
            }
            let q = Quartiles::new(e);
            ch.draw_series([Boxplot::new_vertical(*t, &q).width(24).style(color(i))])
                .map_err(e2s)?;
        }
        if !paper_per_loop.is_empty() {
            ch.draw_series(
                paper_per_loop
                    .iter()
                    .map(|(t, e)| Cross::new((*t, *e as f32), 6, BLACK)),
            )
            .map_err(e2s)?
            .label("paper")
            .legend(|(x, y)| Cross::new((x, y), 6, BLACK));
            legend(&mut ch, SeriesLabelPosition::LowerRight)?;
        }
        let mut ch = Frame::new("Tacking energy", 20, 50, ("θ (deg)", "energy per tack (J)")).on(
            &right,
            lo..hi,
            0.0..tk_hi * 1.2,
        )?;
        ch.draw_series(by.iter().enumerate().map(|(i, (t, _, s))| {
            ErrorBar::new_vertical(
                *t,
                s.mean - s.sd,
                s.mean,
                s.mean + s.sd,
                color(i).filled(),
                10,
            )
        }))
        .map_err(e2s)?;
        if let Some(r) = reference {
            ch.draw_series(
                r.heading_angle_deg
                    .iter()
                    .zip(&r.tacking_energy_j)
                    .map(|(t, e)| Cross::new((*t, *e), 6, BLACK)),
            )
            .map_err(e2s)?
            .label("paper")
            .legend(|(x, y)| Cross::new((x, y), 6, BLACK));
            legend(&mut ch, SeriesLabelPosition::UpperLeft)?;
        }
        Ok::<(), String>(())?;
    });

    // Ground per close-hauled leg against θ (mean ± sd over every leg), beside the bare
    // geometry region × cot θ drawn over the whole θ axis.
    let g_hi = ground
        .iter()
        .map(|g| g.windward_m.mean + g.windward_m.sd)
        .chain([region_m / (lo.max(5.0)).to_radians().tan()])
        .fold(1.0, f64::max);
    plot_both!(out, "ground_per_leg", (600, 420), written, |root| {
        let axes = ("θ (deg)", "ground to windward per leg (m)");
        let frame = Frame::new("Ground per close-hauled leg", 20, 50, axes);
        let mut ch = frame.on(&root, lo..hi, 0.0..g_hi * 1.1)?;
        let geometry = (0..=100).map(|i| {
            let t = (lo + (hi - lo) * f64::from(i) / 100.0).max(5.0);
            (t, region_m / t.to_radians().tan())
        });
        ch.draw_series(LineSeries::new(geometry, &BLACK))
            .map_err(e2s)?
            .label(format!("bare geometry, {region_m:.2} m × cot θ"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK));
        ch.draw_series(ground.iter().enumerate().map(|(i, g)| {
            let w = &g.windward_m;
            ErrorBar::new_vertical(
                g.theta_deg,
                w.mean - w.sd,
                w.mean,
                w.mean + w.sd,
                color(i).filled(),
                10,
            )
        }))
        .map_err(e2s)?
        .label("model (mean ± sd)")
        .legend(|(x, y)| Circle::new((x + 8, y), 3, color(0).filled()));
        legend(&mut ch, SeriesLabelPosition::UpperRight)?;
        Ok::<(), String>(())?;
    });

    // With a motor sweep: the energy per loop over theta and duty, and Fig. 12 per duty.
    crate::report_motor::figures(out, &summary, &mut written)?;
    md.push_str(&crate::report_motor::table_markdown(&summary));
    let p = out.join("report.md");
    std::fs::write(&p, &md).map_err(|e| file_err(&p)(e.to_string()))?;

    let p = out.join("predictions.json");
    let json = serde_json::to_vec_pretty(&preds).map_err(|e| file_err(&p)(e.to_string()))?;
    std::fs::write(&p, json).map_err(|e| file_err(&p)(e.to_string()))?;
    written.push(p);
    Ok(Written {
        markdown: md,
        written,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run at `theta` whose legs are (leg name, ground to windward) and whose loops have
    /// these stop events.
    fn run_with(theta: f64, legs: &[(&str, f64)], stops: &[u32]) -> RunResult {
        let legs: Vec<serde_json::Value> = legs
            .iter()
            .map(|(leg, w)| {
                serde_json::json!({"loop_index": 0, "leg": leg, "start_s": 0.0, "time_s": 5.0,
                    "windward_m": w, "leeway_deg": null, "stall_s": 0.0, "stop_s": 0.0,
                    "stop_events": 0})
            })
            .collect();
        let loops: Vec<serde_json::Value> = stops
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let mut l = serde_json::to_value(a_loop(60.0, 20.0)).expect("loop");
                l["index"] = serde_json::json!(i);
                l["stop_events"] = serde_json::json!(n);
                l
            })
            .collect();
        let record = serde_json::from_value(serde_json::json!({
            "theta_deg": theta, "seed": 1, "loops": loops, "total_energy_j": 1.0,
            "tacking_energy_per_tack_j": 0.0, "tack_energies_j": [], "tacks_completed": 0,
            "left_pool": 0, "stall_time_s": 0.0, "distance_m": 3.0, "finished": true,
            "sim_s": 10.0, "stop": "done", "legs": legs,
        }))
        .unwrap_or_else(|e| panic!("record: {e}"));
        RunResult {
            id: format!("theta{theta}_s1"),
            wind_m_s: 1.3,
            motor_duty: None,
            motor_bound_deg: None,
            record,
        }
    }

    #[test]
    fn ground_per_leg_counts_close_hauled_legs_only_beside_region_cot_theta() {
        let runs = [
            run_with(45.0, &[("CloseHauledRight", 2.0), ("BeamReach", 9.0)], &[]),
            run_with(45.0, &[("CloseHauledLeft", 3.0)], &[]),
            run_with(35.0, &[("ToStart", 4.0)], &[]),
        ];
        let g = ground_per_leg(&runs, 2.3);
        assert_eq!(g.len(), 2);
        assert_eq!((g[0].theta_deg, g[0].windward_m.n), (35.0, 0));
        assert_eq!(g[1].theta_deg, 45.0);
        assert_eq!(g[1].windward_m.n, 2, "the beam reach is not close-hauled");
        assert!((g[1].windward_m.mean - 2.5).abs() < 1e-12);
        assert!((g[1].geometry_m - 2.3).abs() < 1e-12, "cot 45° = 1");
        assert!((g[0].geometry_m - 2.3 / 35f64.to_radians().tan()).abs() < 1e-12);
        let md = ground_markdown(&g, 2.3);
        assert!(
            md.contains("| 45 | 2 | 2.50 ± 0.71 | 2.30 | 1.09 |"),
            "{md}"
        );
    }

    #[test]
    fn the_stop_table_sums_each_loop_over_the_runs_that_sailed_it() {
        let runs = [
            run_with(35.0, &[], &[1, 0, 2]),
            run_with(35.0, &[], &[0, 1]),
            run_with(40.0, &[], &[0]),
        ];
        let md = stops_markdown(&runs);
        assert!(
            md.contains("| loop 1 | loop 2 | loop 3 | all loops |"),
            "{md}"
        );
        assert!(
            md.contains("| 35 | 1 / 2 | 1 / 2 | 2 / 1 | 4 / 5 |"),
            "{md}"
        );
        assert!(md.contains("| 40 | 0 / 1 | - | - | 0 / 1 |"), "{md}");
    }

    #[test]
    fn the_cheapest_angle_is_counted_seed_by_seed_over_seeds_that_finished_everywhere() {
        // Per-loop energy: the loops' energies over their count (a_loop's energy is 0, so set it).
        let run = |theta: f64, seed: u64, e: f64, finished: bool| {
            let mut r = run_with(theta, &[], &[0, 0]);
            r.record.seed = seed;
            r.record.finished = finished;
            for l in &mut r.record.loops {
                l.energy_j = e;
            }
            r
        };
        let runs = [
            run(35.0, 1, 250.0, true),
            run(40.0, 1, 240.0, true),
            run(35.0, 2, 230.0, true),
            run(40.0, 2, 240.0, true),
            run(35.0, 3, 200.0, true),
            run(40.0, 3, 100.0, false),
            run(35.0, 4, 260.0, true),
            run(40.0, 4, 250.0, true),
        ];
        let (wins, n) = argmin_by_seed(&runs);
        assert_eq!(n, 3, "seed 3 did not finish at 40");
        assert_eq!(wins, vec![(35.0, 1), (40.0, 2)]);
        let md = argmin_markdown(&runs);
        assert!(
            md.contains("| P(argmin = θ) | 0.33 (1/3) | 0.67 (2/3) |"),
            "{md}"
        );
    }

    #[test]
    fn line_fit_recovers_slope_intercept_and_r2() {
        let x: Vec<f64> = (0..50).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|v| 3.5 * v + 2.0).collect();
        let f = fit_line(&x, &y).expect("fit");
        assert!(
            (f.a_w - 3.5).abs() < 1e-12 && (f.b_j - 2.0).abs() < 1e-9 && (f.r2 - 1.0).abs() < 1e-12
        );
        let noisy: Vec<f64> = y
            .iter()
            .enumerate()
            .map(|(i, v)| v + if i % 2 == 0 { 5.0 } else { -5.0 })
            .collect();
        let g = fit_line(&x, &noisy).expect("fit");
        assert!(g.r2 < 1.0 && g.r2 > 0.9, "r2 {}", g.r2);
        assert!(fit_line(&[1.0], &[1.0]).is_none());
    }

    fn a_loop(time_s: f64, distance_m: f64) -> sailbench_rigs::LoopRecord {
        sailbench_rigs::LoopRecord {
            index: 0,
            time_s,
            energy_j: 0.0,
            tacks: 0,
            stall_s: 0.0,
            distance_m,
            motor_s: 0.0,
            ..Default::default()
        }
    }

    #[test]
    fn the_long_run_per_loop_and_per_metre_follow_the_runs_loops() {
        let fit = LineFit {
            a_w: 2.0,
            b_j: 10.0,
            r2: 1.0,
        };
        // Loops of 50 and 70 s over 18 and 22 m: 60 s and 20 m a loop.
        let l = long_run(&fit, 3600.0, &[a_loop(50.0, 18.0), a_loop(70.0, 22.0)]);
        assert!((l.energy_j - 7210.0).abs() < 1e-9, "{l:?}");
        // 3600 s sail 60 loops: 7210 / 60 J a loop, over 20 m each.
        let per_loop = l.per_loop_j.expect("per loop");
        assert!((per_loop - 7210.0 / 60.0).abs() < 1e-9, "{l:?}");
        let per_m = l.per_m_j.expect("per metre");
        assert!((per_m - 7210.0 / 60.0 / 20.0).abs() < 1e-9, "{l:?}");
        // Twice the track at the same loop time halves the figure per metre only.
        let longer = long_run(&fit, 3600.0, &[a_loop(60.0, 40.0)]);
        assert_eq!(longer.per_loop_j, l.per_loop_j);
        assert!((longer.per_m_j.expect("per metre") - per_m / 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_run_without_a_loop_or_a_track_has_no_figure_per_loop_or_metre() {
        let fit = LineFit {
            a_w: 2.0,
            b_j: 10.0,
            r2: 1.0,
        };
        let none = long_run(&fit, 3600.0, &[]);
        assert_eq!((none.per_loop_j, none.per_m_j), (None, None));
        assert!((none.energy_j - 7210.0).abs() < 1e-9);
        let still = long_run(&fit, 3600.0, &[a_loop(60.0, 0.0)]);
        assert!(
            still.per_loop_j.is_some() && still.per_m_j.is_none(),
            "{still:?}"
        );
        let zero = long_run(&fit, 0.0, &[a_loop(60.0, 20.0)]);
        assert_eq!((zero.per_loop_j, zero.per_m_j), (None, None));
        let nan = long_run(&fit, 3600.0, &[a_loop(f64::NAN, 20.0)]);
        assert_eq!((nan.per_loop_j, nan.per_m_j), (None, None));
    }

    fn pred(theta_deg: f64, a_w: f64, loop_s: f64, loop_m: f64) -> CruisePrediction {
        let fit = LineFit {
            a_w,
            b_j: 0.0,
            r2: 1.0,
        };
        let l = long_run(&fit, 3600.0, &[a_loop(loop_s, loop_m)]);
        let one = |v: f64| Stat::of(&[v]);
        CruisePrediction {
            theta_deg,
            runs: 1,
            a_w: one(a_w),
            b_j: one(0.0),
            r2: one(1.0),
            cruise_s: 3600.0,
            energy_j: one(l.energy_j),
            energy_per_loop_j: l.per_loop_j.map_or_else(Stat::default, one),
            energy_per_m_j: l.per_m_j.map_or_else(Stat::default, one),
        }
    }

    #[test]
    fn the_long_run_table_names_the_cheapest_angle_per_loop_as_the_papers_answer() {
        // 35 draws the least power but is slow round the course (256 J a loop); 40 costs
        // least a loop (238 J); 45 costs more a loop (252 J) over a longer track (9.69 J/m).
        let preds = [
            pred(35.0, 3.2, 80.0, 20.0),
            pred(40.0, 3.4, 70.0, 20.0),
            pred(45.0, 3.6, 70.0, 26.0),
        ];
        let md = cruise_markdown(&preds, 3600.0);
        assert!(md.contains("| per loop (J) | per metre (J/m) |"), "{md}");
        // 35: 3.2 W x 80 s = 256 J a loop, 12.80 J/m.
        assert!(md.contains("| 256.0 ± 0.0 | 12.80 ± 0.00 |"), "{md}");
        assert!(md.contains("Cheapest per loop: θ = 40°"), "{md}");
        assert!(md.contains("per metre: θ = 45°"), "{md}");
        assert!(md.contains("per 3600 s: θ = 35°"), "{md}");
        assert!(md.contains("answered per loop"), "{md}");
        // A theta without a loop shows a dash and is not named cheapest.
        let mut no_loop = pred(30.0, 1.0, 60.0, 20.0);
        no_loop.energy_per_loop_j = Stat::default();
        no_loop.energy_per_m_j = Stat::default();
        let md = cruise_markdown(&[no_loop, preds[1].clone()], 3600.0);
        assert!(
            md.contains("| - | - |") && md.contains("Cheapest per loop: θ = 40°"),
            "{md}"
        );
    }
}
