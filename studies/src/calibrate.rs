//! `sailbench calibrate`: fits the electrical model's two free powers, the electronics'
//! baseline and the motors' full-duty power, to a measured table (energy per loop and per
//! tack at each heading angle, as in the paper's Table I) or to a recorded run (power
//! against motor duty), and optionally named physics parameters on top.
//!
//! The energies of a run are linear in the two powers (the dynamics do not depend on them),
//! so the table fit sails the campaign three times, with the powers at (0, 0), (1, 0) and
//! (0, 1) W, and solves the weighted least squares for the two numbers exactly; a fourth
//! campaign with the fitted powers gives the residuals reported, so they are those of a real
//! run, not of the linear model. Named physics parameters are fitted around that with a
//! bounded golden-section search per parameter.

use std::path::Path;

use serde::Serialize;

use crate::fidelity::Residuals;
use crate::report::Reference;
use sailbench_scenarios::campaign::{parallel_map, sail_one};
use sailbench_scenarios::plan::{Campaign, RunSpec};
use sailbench_scenarios::summary::{RunResult, Summary};

/// Why a calibration failed.
#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    /// A run failed.
    #[error("run {id} failed: {reason}")]
    Run {
        /// Run id.
        id: String,
        /// Why.
        reason: String,
    },
    /// The table and the campaign share no angle.
    #[error("{0}")]
    Input(String),
    /// A file.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// A parameter file or the measured table.
    #[error(transparent)]
    Params(#[from] sailbench_params::ParamsError),
    /// A scenario file.
    #[error(transparent)]
    Scenario(#[from] sailbench_scenarios::plan::ScenarioError),
}

impl CalibrateError {
    /// An error of the file at `path`.
    fn file(path: &Path, message: impl std::fmt::Display) -> Self {
        CalibrateError::File {
            path: path.display().to_string(),
            message: message.to_string(),
        }
    }
}

/// Per heading angle: the measured values and what the calibrated model gives.
#[derive(Debug, Clone, Serialize)]
pub struct Residual {
    /// Heading angle, degrees.
    pub theta_deg: f64,
    /// Measured energy per loop, J.
    pub loop_j: f64,
    /// Model energy per loop with the fitted powers, J.
    pub model_loop_j: f64,
    /// Measured energy per tack, J.
    pub tack_j: f64,
    /// Model energy per tack, J.
    pub model_tack_j: f64,
}

impl Residuals for Residual {
    fn energies(&self) -> [(f64, f64); 2] {
        [
            (self.model_loop_j, self.loop_j),
            (self.model_tack_j, self.tack_j),
        ]
    }
}

/// The fit's result.
#[derive(Debug, Clone, Serialize)]
pub struct Fit {
    /// Baseline power of the electronics, W.
    pub electronics_w: f64,
    /// Power of one motor at full duty, W.
    pub motor_full_duty_w: f64,
    /// Named physics parameters fitted, with their values.
    pub physics: Vec<(String, f64)>,
    /// Residuals per angle, from a campaign sailed with the fitted values.
    pub residuals: Vec<Residual>,
    /// RMS of the relative residuals of energy per loop.
    pub rms_loop: f64,
    /// RMS of the relative residuals of energy per tack.
    pub rms_tack: f64,
    /// The campaign sailed with the fitted values, against the table (in sample): energies,
    /// tacks, loop times.
    pub in_sample: Vec<crate::fidelity::Row>,
    /// Leave one angle out: per angle, the energies predicted with the powers fitted on the
    /// table's other angles only (out of sample for that angle). Predicted from the three
    /// campaigns of the fit by the energies' linearity in the powers, which
    /// [`Fit::linearity_error`] measures.
    pub leave_one_out: Vec<Residual>,
    /// Largest relative difference, over angles and both energies, between the energies the
    /// linearity predicts for the fitted powers and those the campaign sailed with them gave.
    pub linearity_error: f64,
}

fn sail_all(runs: &[RunSpec], jobs: usize) -> Result<Vec<RunResult>, CalibrateError> {
    let mut series_off: Vec<RunSpec> = runs.to_vec();
    for r in &mut series_off {
        r.plan.report.series_every_steps = None;
    }
    parallel_map(&series_off, jobs, sail_one)
        .into_iter()
        .zip(&series_off)
        .map(|(r, spec)| {
            r.map(|(res, _)| res).map_err(|reason| CalibrateError::Run {
                id: spec.id.clone(),
                reason,
            })
        })
        .collect()
}

fn with_powers(runs: &[RunSpec], base: f64, motor: f64) -> Vec<RunSpec> {
    runs.iter()
        .cloned()
        .map(|mut r| {
            r.setup.electrical.load.electronics_w = base;
            r.setup.electrical.load.motor_full_duty_w = motor;
            r
        })
        .collect()
}

/// Per angle of the table: (theta, energy per loop, energy per tack) of the campaign.
fn per_theta(results: &[RunResult], table: &Reference) -> Vec<(f64, f64, f64)> {
    let s = Summary::of("calibrate", results, &[], false);
    table
        .heading_angle_deg
        .iter()
        .filter_map(|t| {
            s.by_theta
                .get(&sailbench_scenarios::summary::theta_key(*t))
                .map(|th| (*t, th.energy_per_loop_j.mean, th.tacking_energy_j.mean))
        })
        .collect()
}

/// Solves the weighted least squares for (electronics, motor) from the three campaigns.
fn solve(
    e0: &[(f64, f64, f64)],
    e1: &[(f64, f64, f64)],
    e2: &[(f64, f64, f64)],
    table: &Reference,
) -> Option<(f64, f64)> {
    // Rows: (a, b, c, w): model = c + a*base + b*motor, target w-weighted (relative error).
    let mut rows = Vec::new();
    for ((z, one), two) in e0.iter().zip(e1).zip(e2) {
        let i = table.index_of(z.0)?;
        let (pl, pt) = (table.energy_per_loop_j[i], table.tacking_energy_j[i]);
        rows.push((one.1 - z.1, two.1 - z.1, z.1, pl));
        rows.push((one.2 - z.2, two.2 - z.2, z.2, pt));
    }
    let (mut saa, mut sab, mut sbb, mut sar, mut sbr) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (a, b, c, target) in rows {
        let w = 1.0 / (target * target);
        let r = target - c;
        saa += w * a * a;
        sab += w * a * b;
        sbb += w * b * b;
        sar += w * a * r;
        sbr += w * b * r;
    }
    let det = saa * sbb - sab * sab;
    if det.abs() < 1e-300 {
        return None;
    }
    Some(((sar * sbb - sbr * sab) / det, (saa * sbr - sab * sar) / det))
}

/// Fits the two powers for `runs` against `table`; returns them and the residuals of a
/// campaign sailed with them.
fn fit_powers(runs: &[RunSpec], table: &Reference, jobs: usize) -> Result<Fit, CalibrateError> {
    let e0 = per_theta(&sail_all(&with_powers(runs, 0.0, 0.0), jobs)?, table);
    if e0.is_empty() {
        return Err(CalibrateError::Input(
            "the campaign sails none of the table's heading angles".into(),
        ));
    }
    let e1 = per_theta(&sail_all(&with_powers(runs, 1.0, 0.0), jobs)?, table);
    let e2 = per_theta(&sail_all(&with_powers(runs, 0.0, 1.0), jobs)?, table);
    let (base, motor) = solve(&e0, &e1, &e2, table).ok_or_else(|| {
        CalibrateError::Input("the fit is degenerate: no motor use in any run?".into())
    })?;
    let sailed = sail_all(&with_powers(runs, base, motor), jobs)?;
    let in_sample = crate::fidelity::rows(&sailed, table);
    let check = per_theta(&sailed, table);
    let linear = |i: usize, base: f64, motor: f64| {
        let (z, one, two) = (e0[i], e1[i], e2[i]);
        (
            z.1 + base * (one.1 - z.1) + motor * (two.1 - z.1),
            z.2 + base * (one.2 - z.2) + motor * (two.2 - z.2),
        )
    };
    let mut linearity_error: f64 = 0.0;
    for (i, (_, l, k)) in check.iter().enumerate() {
        let (pl, pk) = linear(i, base, motor);
        linearity_error = linearity_error
            .max(((pl - l) / l).abs())
            .max(((pk - k) / k).abs());
    }
    let mut leave_one_out = Vec::new();
    for (i, z) in e0.iter().enumerate() {
        let others = |e: &[(f64, f64, f64)]| -> Vec<(f64, f64, f64)> {
            e.iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, v)| *v)
                .collect()
        };
        let (Some((b, m)), Some(t)) = (
            solve(&others(&e0), &others(&e1), &others(&e2), table),
            table.index_of(z.0),
        ) else {
            continue;
        };
        let (l, k) = linear(i, b, m);
        leave_one_out.push(Residual {
            theta_deg: z.0,
            loop_j: table.energy_per_loop_j[t],
            model_loop_j: l,
            tack_j: table.tacking_energy_j[t],
            model_tack_j: k,
        });
    }
    let mut residuals = Vec::new();
    for (t, l, k) in check {
        let Some(i) = table.index_of(t) else { continue };
        residuals.push(Residual {
            theta_deg: t,
            loop_j: table.energy_per_loop_j[i],
            model_loop_j: l,
            tack_j: table.tacking_energy_j[i],
            model_tack_j: k,
        });
    }
    let rms = |f: &dyn Fn(&Residual) -> f64| {
        (residuals.iter().map(|r| f(r).powi(2)).sum::<f64>() / residuals.len().max(1) as f64).sqrt()
    };
    Ok(Fit {
        electronics_w: base,
        motor_full_duty_w: motor,
        physics: Vec::new(),
        rms_loop: rms(&Residual::loop_residual),
        rms_tack: rms(&Residual::tack_residual),
        residuals,
        in_sample,
        leave_one_out,
        linearity_error,
    })
}

/// Sails `campaign` (runs the fit never saw: other seeds, other winds) with the fitted
/// powers and compares it with `table`, per wind speed of the campaign: `(wind, rows)`.
pub fn check_on(
    campaign: &Campaign,
    fit: &Fit,
    table: &Reference,
    jobs: usize,
) -> Result<Vec<(f64, Vec<crate::fidelity::Row>)>, CalibrateError> {
    let mut runs = with_powers(
        &campaign.runs.to_vec(),
        fit.electronics_w,
        fit.motor_full_duty_w,
    );
    for (key, v) in &fit.physics {
        set_param(&mut runs, key, *v)?;
    }
    let results = sail_all(&runs, jobs)?;
    Ok(crate::fidelity::by_wind(&results, table))
}

/// In-sample and out-of-sample residuals side by side, as a Markdown table: per angle the
/// table's energy per loop, the fit's own campaign (in sample), the leave-one-angle-out
/// prediction, and each of `checks` (`(label, rows)`, campaigns the fit never saw); then per
/// column the RMS and largest residual, the cheapest angle, the paper's order claims
/// ([`crate::fidelity::order_failures`]) and the tacks per loop.
pub fn side_by_side(fit: &Fit, checks: &[(String, Vec<crate::fidelity::Row>)]) -> String {
    use crate::fidelity::{argmin, order_failures, Row};
    let best = fit
        .residuals
        .iter()
        .min_by(|a, b| a.loop_j.total_cmp(&b.loop_j))
        .map_or(f64::NAN, |r| r.theta_deg);
    // Per column: (theta, model J, table J, tacks per loop if sailed).
    type Col = Vec<(f64, f64, f64, Option<u32>)>;
    let of_rows = |rows: &[Row]| -> Col {
        rows.iter()
            .map(|r| {
                (
                    r.theta_deg,
                    r.loop_j,
                    r.table_loop_j,
                    Some(r.tacks_per_loop),
                )
            })
            .collect()
    };
    let mut cols: Vec<(String, Col)> = vec![
        ("in sample".into(), of_rows(&fit.in_sample)),
        (
            "leave one theta out".into(),
            fit.leave_one_out
                .iter()
                .map(|r| (r.theta_deg, r.model_loop_j, r.loop_j, None))
                .collect(),
        ),
    ];
    for (label, rows) in checks {
        cols.push((format!("{label} (out of sample)"), of_rows(rows)));
    }
    let mut s = String::from("| theta | paper J/loop |");
    for c in &cols {
        s.push_str(&format!(" {} |", c.0));
    }
    s.push_str("\n|---|---|");
    for _ in &cols {
        s.push_str("---|");
    }
    s.push('\n');
    for r in &fit.residuals {
        s.push_str(&format!("| {} | {:.0} |", r.theta_deg, r.loop_j));
        for c in &cols {
            let cell = c.1.iter().find(|x| x.0 == r.theta_deg).map_or_else(
                || "-".to_owned(),
                |x| format!("{:.1} ({:+.1} %)", x.1, 100.0 * (x.1 - x.2) / x.2),
            );
            s.push_str(&format!(" {cell} |"));
        }
        s.push('\n');
    }
    let mut line = |name: &str, f: &dyn Fn(&Col) -> String| {
        s.push_str(&format!("| {name} | |"));
        for c in &cols {
            s.push_str(&format!(" {} |", f(&c.1)));
        }
        s.push('\n');
    };
    let rel = |x: &(f64, f64, f64, Option<u32>)| (x.1 - x.2) / x.2;
    line("rms", &|c| {
        let n = c.len().max(1) as f64;
        let r = (c.iter().map(|x| rel(x).powi(2)).sum::<f64>() / n).sqrt();
        format!("{:.2} %", 100.0 * r)
    });
    line("max \\|resid\\|", &|c| {
        let m = c.iter().map(|x| rel(x).abs()).fold(0.0, f64::max);
        format!("{:.2} %", 100.0 * m)
    });
    let energies = |c: &Col| c.iter().map(|x| (x.0, x.1)).collect::<Vec<_>>();
    line("argmin", &|c| {
        argmin(&energies(c)).map_or("-".into(), |a| format!("{a}"))
    });
    line("paper order", &|c| {
        let f = order_failures(&energies(c), best);
        if f.is_empty() {
            "kept".into()
        } else {
            format!("{} broken", f.len())
        }
    });
    line("tacks/loop", &|c| {
        if c.iter().any(|x| x.3.is_none()) {
            return "-".into();
        }
        c.iter()
            .map(|x| x.3.map_or("-".into(), |t| t.to_string()))
            .collect::<Vec<_>>()
            .join("/")
    });
    for (label, rows) in checks {
        for f in order_failures(&crate::fidelity::energies(rows), best) {
            s.push_str(&format!("\n{label}: {f}"));
        }
    }
    s.push_str(&format!(
        "\nLeave one theta out: the powers fitted on the other four angles, the energies \
         predicted by their linearity in the powers (exact to {:.2} % at the fitted powers).\n",
        100.0 * fit.linearity_error
    ));
    s
}

/// A physics parameter to fit: dotted key of `boat.toml` (`boat.<section>.<key>`) or
/// `pool.toml` (`pool.<section>.<key>`), with its bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeParam {
    /// The key.
    pub key: String,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

impl std::str::FromStr for FreeParam {
    type Err = String;
    /// `boat.hull.yaw_linear_n_m_s=0.01:0.05`.
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || {
            format!("--fit '{s}': expected KEY=LO:HI, e.g. boat.hull.yaw_linear_n_m_s=0.01:0.05")
        };
        let (key, range) = s.split_once('=').ok_or_else(bad)?;
        let (lo, hi) = range.split_once(':').ok_or_else(bad)?;
        let lo: f64 = lo.trim().parse().map_err(|_| bad())?;
        let hi: f64 = hi.trim().parse().map_err(|_| bad())?;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(format!("--fit '{s}': bounds must be finite with LO < HI"));
        }
        Ok(Self {
            key: key.trim().to_string(),
            lo,
            hi,
        })
    }
}

/// Sets a dotted physics key in every run (through the parameters' serde form, so the key
/// names are those of the files).
fn set_param(runs: &mut [RunSpec], key: &str, value: f64) -> Result<(), CalibrateError> {
    let err = |m: String| CalibrateError::Input(format!("--fit {key}: {m}"));
    let (file, rest) = key
        .split_once('.')
        .ok_or_else(|| err("expected boat.<section>.<key> or pool.<section>.<key>".into()))?;
    for r in runs.iter_mut() {
        let p = &mut r.setup.physics;
        let mut v = match file {
            "boat" => serde_json::to_value(p.boat),
            "pool" => serde_json::to_value(p.env),
            other => {
                return Err(err(format!(
                    "unknown file '{other}': expected boat or pool"
                )))
            }
        }
        .map_err(|e| err(e.to_string()))?;
        let mut slot = &mut v;
        for part in rest.split('.') {
            slot = slot
                .get_mut(part)
                .ok_or_else(|| err(format!("no key '{part}' in {file}.toml")))?;
        }
        if !slot.is_number() {
            return Err(err("not a number".into()));
        }
        *slot = serde_json::json!(value);
        match file {
            "boat" => p.boat = serde_json::from_value(v).map_err(|e| err(e.to_string()))?,
            _ => p.env = serde_json::from_value(v).map_err(|e| err(e.to_string()))?,
        }
        p.validate()
            .map_err(|e| err(format!("value {value} rejected: {e}")))?;
    }
    Ok(())
}

/// Fits the campaign's electrical powers (and the free physics parameters, if any) to the
/// table. `progress` hears about every evaluation.
pub fn fit_table(
    campaign: &Campaign,
    table: &Reference,
    free: &[FreeParam],
    jobs: usize,
    progress: &dyn Fn(&str),
) -> Result<Fit, CalibrateError> {
    let mut runs = campaign.runs.to_vec();
    let score = |f: &Fit| (f.rms_loop.powi(2) + f.rms_tack.powi(2)).sqrt();
    let mut values: Vec<f64> = free.iter().map(|p| 0.5 * (p.lo + p.hi)).collect();
    // Bounded golden-section search on each free parameter in turn (two sweeps); the
    // objective is the combined RMS residual after the exact two-power fit.
    const PHI: f64 = 0.618_033_988_749_895;
    for _sweep in 0..if free.is_empty() { 0 } else { 2 } {
        for (k, p) in free.iter().enumerate() {
            let eval = |x: f64, runs: &mut Vec<RunSpec>| -> Result<f64, CalibrateError> {
                set_param(runs, &p.key, x)?;
                let f = fit_powers(runs, table, jobs)?;
                progress(&format!("{} = {x:.6}: rms {:.4}", p.key, score(&f)));
                Ok(score(&f))
            };
            let (mut a, mut b) = (p.lo, p.hi);
            let mut c = b - PHI * (b - a);
            let mut d = a + PHI * (b - a);
            let mut fc = eval(c, &mut runs)?;
            let mut fd = eval(d, &mut runs)?;
            for _ in 0..8 {
                if fc < fd {
                    b = d;
                    d = c;
                    fd = fc;
                    c = b - PHI * (b - a);
                    fc = eval(c, &mut runs)?;
                } else {
                    a = c;
                    c = d;
                    fc = fd;
                    d = a + PHI * (b - a);
                    fd = eval(d, &mut runs)?;
                }
            }
            values[k] = if fc < fd { c } else { d };
            set_param(&mut runs, &p.key, values[k])?;
        }
    }
    let mut fit = fit_powers(&runs, table, jobs)?;
    fit.physics = free.iter().map(|p| p.key.clone()).zip(values).collect();
    Ok(fit)
}

/// Fit of a recorded run: power = base + k * (left^n + right^n), n the motor exponent.
#[derive(Debug, Clone, Serialize)]
pub struct SeriesFit {
    /// Baseline power, W.
    pub electronics_w: f64,
    /// Power of one motor at full duty, W.
    pub motor_full_duty_w: f64,
    /// Samples used.
    pub samples: usize,
    /// RMS residual, W.
    pub rms_w: f64,
}

/// Fits the two powers to a recorded run's series (CSV with columns `motor_left`,
/// `motor_right`, `power_w`; other columns are ignored).
pub fn fit_series(path: &Path, exponent: f64) -> Result<SeriesFit, CalibrateError> {
    let file = path.display().to_string();
    let err = |m: String| CalibrateError::File {
        path: file.clone(),
        message: m,
    };
    let mut r = csv::Reader::from_path(path).map_err(|e| err(e.to_string()))?;
    let headers = r.headers().map_err(|e| err(e.to_string()))?.clone();
    let col = |name: &str| {
        headers.iter().position(|h| h == name).ok_or_else(|| {
            err(format!(
                "no column '{name}': expected the columns motor_left, motor_right, power_w"
            ))
        })
    };
    let (cl, cr, cp) = (col("motor_left")?, col("motor_right")?, col("power_w")?);
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for (line, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| err(e.to_string()))?;
        let num = |c: usize, name: &str| -> Result<f64, CalibrateError> {
            let v = rec.get(c).unwrap_or("");
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    err(format!(
                        "row {}: column {name} = {v:?}: expected a finite number",
                        line + 2
                    ))
                })
        };
        let (l, rr, p) = (
            num(cl, "motor_left")?,
            num(cr, "motor_right")?,
            num(cp, "power_w")?,
        );
        xs.push(l.max(0.0).powf(exponent) + rr.max(0.0).powf(exponent));
        ys.push(p);
    }
    let f = crate::report::fit_line(&xs, &ys).ok_or_else(|| {
        err("needs at least two samples with and without the motors running".into())
    })?;
    let rms = (xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (y - (f.a_w * x + f.b_j)).powi(2))
        .sum::<f64>()
        / xs.len() as f64)
        .sqrt();
    Ok(SeriesFit {
        electronics_w: f.b_j,
        motor_full_duty_w: f.a_w,
        samples: xs.len(),
        rms_w: rms,
    })
}

/// What a table fit was fitted on, as the source of the values it writes: the command, and
/// the campaign's name, angles, seeds, wind speeds and loops, and the table's energies.
pub fn table_provenance(command: &str, campaign: &Campaign) -> String {
    let keys: Vec<_> = campaign.runs.keys().collect();
    let mut thetas: Vec<f64> = keys.iter().map(|k| k.theta_deg).collect();
    thetas.sort_by(f64::total_cmp);
    thetas.dedup();
    let mut seeds: Vec<u64> = keys.iter().map(|k| k.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let mut winds: Vec<f64> = match campaign.runs.get(0) {
        Some(first) if keys.iter().all(|k| k.wind_m_s.is_none()) => vec![first.wind_m_s],
        _ => keys.iter().filter_map(|k| k.wind_m_s).collect(),
    };
    winds.sort_by(f64::total_cmp);
    winds.dedup();
    let list = |v: &[String]| v.join(", ");
    let seeds = match (seeds.first(), seeds.last()) {
        (Some(a), Some(b)) if seeds.len() as u64 == b - a + 1 && seeds.len() > 2 => {
            format!("{a}-{b}")
        }
        _ => list(&seeds.iter().map(u64::to_string).collect::<Vec<_>>()),
    };
    format!(
        "`{command}` on {} (theta {} deg; seeds {seeds}; wind {} m/s; {} loops) against the table's energy per loop and per tack",
        campaign.scenario.name,
        list(&thetas.iter().map(f64::to_string).collect::<Vec<_>>()),
        list(&winds.iter().map(f64::to_string).collect::<Vec<_>>()),
        campaign.scenario.runs.loops
    )
}

/// Sets `path` of `doc` to the number written as `repr`, keeping the comments around it; with
/// `fitted`, the value's annotation (unit | source | range | note, see
/// [`sailbench_params::provenance`]) then names that as its source.
fn set_number(
    doc: &mut toml_edit::DocumentMut,
    path: &[&str],
    repr: &str,
    fitted: &str,
) -> Result<(), String> {
    let (last, tables) = path.split_last().ok_or("empty key")?;
    let mut table = doc.as_table_mut();
    for t in tables {
        table = table
            .get_mut(t)
            .and_then(|i| i.as_table_mut())
            .ok_or_else(|| format!("no table [{}]", tables.join(".")))?;
    }
    let value = table
        .get_mut(last)
        .and_then(|i| i.as_value_mut())
        .ok_or_else(|| format!("no key {}", path.join(".")))?;
    let mut decor = value.decor().clone();
    let suffix = decor
        .suffix()
        .and_then(|s| s.as_str())
        .unwrap_or("")
        .to_owned();
    let (space, comment) = suffix.split_at(suffix.find('#').unwrap_or(suffix.len()));
    let mut note = sailbench_params::provenance::Annotation::parse(comment).map_err(|e| {
        format!(
            "key {} has no annotation ({e}); expected {}",
            path.join("."),
            sailbench_params::provenance::FORMAT
        )
    })?;
    note.kind = sailbench_params::provenance::SourceKind::Fitted;
    note.detail = fitted.replace('|', "/");
    decor.set_suffix(format!("{space}{}", note.render()));
    let mut new: toml_edit::Value = repr.parse().map_err(|e| format!("{repr}: {e}"))?;
    *new.decor_mut() = decor;
    *value = new;
    Ok(())
}

/// `text` of an electrical file with the two powers replaced (comments and every other line
/// kept), headed by a note of where they came from; each power's annotation names `fitted` as
/// its source.
pub fn rewrite_electrical(
    text: &str,
    base: f64,
    motor: f64,
    note: &str,
    fitted: &str,
) -> Result<String, String> {
    let body: String = text
        .lines()
        .skip_while(|l| l.starts_with("# calibrated:"))
        .map(|l| format!("{l}\n"))
        .collect();
    let mut doc: toml_edit::DocumentMut = body.parse().map_err(|e| format!("{e}"))?;
    let expected =
        |e: String| format!("{e}: expected the keys load.electronics_w and load.motor_full_duty_w");
    set_number(
        &mut doc,
        &["load", "electronics_w"],
        &format!("{base:.4}"),
        fitted,
    )
    .map_err(expected)?;
    set_number(
        &mut doc,
        &["load", "motor_full_duty_w"],
        &format!("{motor:.4}"),
        fitted,
    )
    .map_err(expected)?;
    Ok(format!("# calibrated: {note}\n{doc}"))
}

/// A physics file's text with fitted keys (`<file>.<section>.<key>`) replaced, comments kept,
/// each one's annotation naming `fitted` as its source.
pub fn rewrite_physics(
    text: &str,
    file: &str,
    values: &[(String, f64)],
    fitted: &str,
) -> Result<String, String> {
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e| format!("{e}"))?;
    for (key, v) in values {
        if let Some(rest) = key.strip_prefix(&format!("{file}.")) {
            let path: Vec<&str> = rest.split('.').collect();
            set_number(&mut doc, &path, &format!("{v:.6}"), fitted)?;
        }
    }
    Ok(doc.to_string())
}

/// What `sailbench calibrate` is asked: a table fit (`table` with `scenario`) or a series
/// fit (`series`), the electrical file it starts from, and where the results go.
#[derive(Debug, Clone, Default)]
pub struct Request {
    /// The measured table (Table I's format); needs `scenario`.
    pub table: Option<std::path::PathBuf>,
    /// The campaign whose runs are fitted to the table.
    pub scenario: Option<std::path::PathBuf>,
    /// A recorded run's series CSV.
    pub series: Option<std::path::PathBuf>,
    /// The electrical file to start from and rewrite.
    pub electrical: std::path::PathBuf,
    /// Where the calibrated electrical file goes (none: only returned).
    pub out: Option<std::path::PathBuf>,
    /// Physics parameters fitted too (table fits only).
    pub fit: Vec<FreeParam>,
    /// Directory of the rewritten boat.toml / pool.toml when `fit` is given.
    pub out_physics: Option<std::path::PathBuf>,
    /// Campaigns sailed with the fitted values after a table fit (out of sample).
    pub check_on: Vec<std::path::PathBuf>,
    /// Runs at once.
    pub jobs: usize,
    /// The report as JSON instead of text.
    pub json: bool,
}

/// What a calibration gives: the calibrated electrical file and the fit's report.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// The calibrated electrical file's text (written to `out` when one was given).
    pub electrical: String,
    /// The fit: powers, residuals, checks (text or JSON).
    pub report: String,
    /// Why the calibrated file's annotations do not pass the provenance check, if they do not.
    pub warning: Option<String>,
}

/// The fitted powers and where they came from.
struct Powers {
    base: f64,
    motor: f64,
    note: String,
    fitted: String,
    report: String,
}

/// `sailbench calibrate`: fits the powers (and `fit`'s physics parameters) to the table or
/// the series, rewrites the electrical file (and the physics files into `out_physics`) and
/// checks the result. `progress` hears what is being sailed.
pub fn calibrate(req: &Request, progress: &dyn Fn(&str)) -> Result<Calibrated, CalibrateError> {
    let text = sailbench_params::read_text(&req.electrical).map_err(|e| {
        CalibrateError::file(
            &req.electrical,
            format!("cannot read the electrical file: {e}"),
        )
    })?;
    let electrical =
        <sailbench_sensors::ElectricalParams as sailbench_params::ParamsFile>::from_toml_str(
            &text,
            &req.electrical.display().to_string(),
        )?;
    let p = match (&req.table, &req.series) {
        (Some(table), None) => table_powers(req, table, progress)?,
        (None, Some(series)) => series_powers(req, series, electrical.load.motor_exponent)?,
        _ => {
            return Err(CalibrateError::Input(
                "give --table <file> --scenario <file>, or --series <file>".into(),
            ))
        }
    };
    let (base, motor) = (p.base, p.motor);
    if !(base.is_finite() && motor.is_finite() && base >= 0.0 && motor >= 0.0) {
        return Err(CalibrateError::Input(format!(
            "the fit gives unphysical powers: electronics_w = {base}, motor_full_duty_w = {motor} (expected both >= 0)"
        )));
    }
    let new = rewrite_electrical(&text, base, motor, &p.note, &p.fitted)
        .map_err(|e| CalibrateError::file(&req.electrical, e))?;
    <sailbench_sensors::ElectricalParams as sailbench_params::ParamsFile>::from_toml_str(
        &new,
        "calibrated electrical file",
    )?;
    let warning = sailbench_params::provenance::check(&new, "calibrated electrical file")
        .err()
        .map(|e| e.to_string());
    if let Some(out) = &req.out {
        std::fs::write(out, &new).map_err(|e| CalibrateError::file(out, e))?;
    }
    Ok(Calibrated {
        electrical: new,
        report: p.report,
        warning,
    })
}

/// The table fit of `calibrate`, with its physics files, report and out-of-sample checks.
fn table_powers(
    req: &Request,
    table: &Path,
    progress: &dyn Fn(&str),
) -> Result<Powers, CalibrateError> {
    let Some(scenario) = &req.scenario else {
        return Err(CalibrateError::Input(
            "--table needs --scenario: the campaign whose runs are fitted".into(),
        ));
    };
    let reference = Reference::load(table)?;
    let campaign = Campaign::load(scenario)?;
    let free: String = req
        .fit
        .iter()
        .map(|p| format!(" --fit {}={}:{}", p.key, p.lo, p.hi))
        .collect();
    let command = format!(
        "sailbench calibrate --table {} --scenario {}{free}",
        table.display(),
        scenario.display(),
    );
    let fitted = table_provenance(&command, &campaign);
    let fit = fit_table(&campaign, &reference, &req.fit, req.jobs, progress)?;
    if let (Some(dir), false) = (&req.out_physics, fit.physics.is_empty()) {
        write_physics(dir, &campaign, &fit, &fitted)?;
    }
    let report = if req.json {
        serde_json::to_string_pretty(&fit).map_err(|e| CalibrateError::Input(e.to_string()))?
    } else {
        let mut checks = Vec::new();
        for path in &req.check_on {
            let c = Campaign::load(path)?;
            progress(&format!(
                "checking on {} ({} runs)",
                path.display(),
                c.runs.len()
            ));
            for (wind, rows) in check_on(&c, &fit, &reference, req.jobs)? {
                checks.push((format!("{} @{wind} m/s", c.scenario.name), rows));
            }
        }
        table_text(&fit, &checks)
    };
    let keys: String = fit.physics.iter().map(|(k, _)| format!(", {k}")).collect();
    let note = format!(
        "`{command}` fitted electronics_w and motor_full_duty_w{keys} \
         (in-sample rms residual: {:.2} % per loop, {:.2} % per tack)",
        100.0 * fit.rms_loop,
        100.0 * fit.rms_tack
    );
    Ok(Powers {
        base: fit.electronics_w,
        motor: fit.motor_full_duty_w,
        note,
        fitted,
        report,
    })
}

/// Writes the campaign's boat.toml and pool.toml (its own or the shipped ones) into `dir`
/// with the fitted physics values.
fn write_physics(
    dir: &Path,
    campaign: &Campaign,
    fit: &Fit,
    fitted: &str,
) -> Result<(), CalibrateError> {
    std::fs::create_dir_all(dir).map_err(|e| CalibrateError::file(dir, e))?;
    let src = campaign
        .scenario
        .boat
        .physics_dir
        .as_ref()
        .map(|d| campaign.file.parent().unwrap_or(Path::new(".")).join(d));
    for (file, shipped) in [
        ("boat", sailbench_physics::params::BOAT_TOML),
        ("pool", sailbench_physics::params::POOL_TOML),
    ] {
        let text = match &src {
            Some(d) => sailbench_params::read(&d.join(format!("{file}.toml")))?,
            None => shipped.to_string(),
        };
        let out = dir.join(format!("{file}.toml"));
        let new = rewrite_physics(&text, file, &fit.physics, fitted)
            .map_err(|e| CalibrateError::Input(format!("{file}.toml: {e}")))?;
        std::fs::write(&out, new).map_err(|e| CalibrateError::file(&out, e))?;
    }
    Ok(())
}

/// A table fit as text: the powers, the residual per angle, their RMS, the in-sample
/// fidelity, the side-by-side table and each out-of-sample check.
pub fn table_text(fit: &Fit, checks: &[(String, Vec<crate::fidelity::Row>)]) -> String {
    use std::fmt::Write as _;
    let mut r = String::new();
    let physics: String = fit
        .physics
        .iter()
        .map(|(k, v)| format!(", {k} = {v:.6}"))
        .collect();
    let _ = writeln!(
        r,
        "electronics_w = {:.4} W, motor_full_duty_w = {:.4} W{physics}",
        fit.electronics_w, fit.motor_full_duty_w
    );
    r.push_str(
        "theta  loop J (table)  loop J (model)  resid    tack J (table)  tack J (model)  resid\n",
    );
    for x in &fit.residuals {
        let _ = writeln!(
            r,
            "{:>5}  {:>14.1}  {:>14.1}  {:>+5.1} %  {:>14.2}  {:>14.2}  {:>+5.1} %",
            x.theta_deg,
            x.loop_j,
            x.model_loop_j,
            100.0 * (x.model_loop_j - x.loop_j) / x.loop_j,
            x.tack_j,
            x.model_tack_j,
            100.0 * (x.model_tack_j - x.tack_j) / x.tack_j
        );
    }
    let _ = writeln!(
        r,
        "rms residual: energy per loop {:.2} %, energy per tack {:.2} %",
        100.0 * fit.rms_loop,
        100.0 * fit.rms_tack
    );
    r.push_str("\nin sample:\n");
    r.push_str(&crate::fidelity::text(&fit.in_sample));
    r.push('\n');
    r.push_str(&side_by_side(fit, checks));
    for (label, rows) in checks {
        let _ = write!(r, "\n{label} (out of sample):\n");
        r.push_str(&crate::fidelity::text(rows));
    }
    r
}

/// The series fit of `calibrate`.
fn series_powers(req: &Request, series: &Path, exponent: f64) -> Result<Powers, CalibrateError> {
    let fit = fit_series(series, exponent)?;
    let report = if req.json {
        serde_json::to_string_pretty(&fit).map_err(|e| CalibrateError::Input(e.to_string()))?
    } else {
        format!(
            "electronics_w = {:.4} W, motor_full_duty_w = {:.4} W from {} samples; rms residual {:.4} W\n",
            fit.electronics_w, fit.motor_full_duty_w, fit.samples, fit.rms_w
        )
    };
    Ok(Powers {
        base: fit.electronics_w,
        motor: fit.motor_full_duty_w,
        note: format!(
            "`sailbench calibrate --series {}` fitted electronics_w and motor_full_duty_w (rms residual {:.4} W)",
            series.display(),
            fit.rms_w
        ),
        fitted: format!(
            "`sailbench calibrate --series {}` on the {} samples of that recorded run (power against motor duty)",
            series.display(),
            fit.samples
        ),
        report,
    })
}

/// A power log in the form [`fit_series`] reads (`t_s,motor_left,motor_right,power_w`): `rows`
/// one-second samples, the left motor at `duty` every fourth one and off between, the power
/// `electronics_w + motor_w * duty^exponent` with no noise, so a fit must give those back.
/// For tests of the fit and of the command (a known truth to recover).
#[doc(hidden)]
pub fn synthetic_series(
    rows: usize,
    duty: f64,
    electronics_w: f64,
    motor_w: f64,
    exponent: f64,
) -> String {
    use std::fmt::Write as _;
    let mut text = String::from("t_s,motor_left,motor_right,power_w\n");
    for i in 0..rows {
        let d = if i % 4 == 0 { duty } else { 0.0 };
        let _ = writeln!(
            text,
            "{i},{d},0,{}",
            electronics_w + motor_w * d.powf(exponent)
        );
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn electrical_rewrite_keeps_comments_and_other_keys() {
        let text = "[load]\nelectronics_w = 3.6   # W | estimate: a Pi | [0.5, 5] | Pi\n\
            rudder_idle_w = 0.1\nmotor_full_duty_w = 8.0 # W | estimate: k | [1, 50]\n";
        let out = rewrite_electrical(text, 3.25, 12.5, "test", "`cmd` on data").expect("rewrite");
        assert!(out.starts_with("# calibrated: test\n"));
        assert!(
            out.contains("electronics_w = 3.2500   # W | fitted: `cmd` on data | [0.5, 5] | Pi\n")
        );
        assert!(out.contains("motor_full_duty_w = 12.5000 # W | fitted: `cmd` on data | [1, 50]"));
        assert!(out.contains("rudder_idle_w = 0.1"));
        assert!(rewrite_electrical("[load]\n", 1.0, 1.0, "x", "y").is_err());
        let bare = "[load]\nelectronics_w = 1.0\nmotor_full_duty_w = 8.0\n";
        let e = rewrite_electrical(bare, 1.0, 1.0, "x", "y").expect_err("no annotation");
        assert!(e.contains("load.electronics_w has no annotation"), "{e}");
        let again = rewrite_electrical(&out, 1.0, 2.0, "second", "again").expect("rewrite");
        assert_eq!(again.matches("# calibrated:").count(), 1);
        assert!(again.contains("electronics_w = 1.0000   # W | fitted: again | [0.5, 5] | Pi"));
    }

    #[test]
    fn free_param_parses_and_rejects() {
        let p: FreeParam = "boat.hull.yaw_linear_n_m_s=0.01:0.05"
            .parse()
            .expect("parse");
        assert_eq!(
            (p.key.as_str(), p.lo, p.hi),
            ("boat.hull.yaw_linear_n_m_s", 0.01, 0.05)
        );
        assert!("boat.x=1".parse::<FreeParam>().is_err());
        assert!("boat.x=2:1".parse::<FreeParam>().is_err());
    }

    /// A request on the shipped electrical file (copied into `dir`).
    fn request(dir: &Path) -> Request {
        let electrical = dir.join("electrical.toml");
        let shipped = <sailbench_sensors::ElectricalParams as sailbench_params::ShippedFile>::TEXT;
        std::fs::write(&electrical, shipped).expect("write");
        Request {
            electrical,
            jobs: 1,
            ..Request::default()
        }
    }

    #[test]
    fn a_series_calibration_writes_the_fitted_powers_with_their_source() {
        let tmp = tempfile::tempdir().expect("tmp");
        let series = tmp.path().join("series.csv");
        std::fs::write(&series, synthetic_series(100, 0.6, 3.0, 12.0, 1.5)).expect("write");
        let out = tmp.path().join("calibrated.toml");
        let req = Request {
            series: Some(series),
            out: Some(out.clone()),
            ..request(tmp.path())
        };
        let c = calibrate(&req, &|_| {}).expect("calibrate");
        assert_eq!(std::fs::read_to_string(&out).expect("read"), c.electrical);
        assert!(c
            .electrical
            .starts_with("# calibrated: `sailbench calibrate --series"));
        assert!(c.report.contains("from 100 samples"), "{}", c.report);
        let e =
            <sailbench_sensors::ElectricalParams as sailbench_params::ParamsFile>::from_toml_str(
                &c.electrical,
                "calibrated",
            )
            .expect("valid");
        assert!((e.load.electronics_w - 3.0).abs() < 1e-3, "{e:?}");
        assert!((e.load.motor_full_duty_w - 12.0).abs() < 1e-3, "{e:?}");
    }

    #[test]
    fn a_calibration_without_its_inputs_says_which_are_missing() {
        let tmp = tempfile::tempdir().expect("tmp");
        let e = calibrate(&request(tmp.path()), &|_| {}).expect_err("nothing to fit");
        assert_eq!(
            e.to_string(),
            "give --table <file> --scenario <file>, or --series <file>"
        );
        let req = Request {
            table: Some(tmp.path().join("table.toml")),
            ..request(tmp.path())
        };
        let e = calibrate(&req, &|_| {}).expect_err("no scenario");
        assert!(e.to_string().starts_with("--table needs --scenario"), "{e}");
        let req = Request {
            electrical: tmp.path().join("missing.toml"),
            ..request(tmp.path())
        };
        let e = calibrate(&req, &|_| {}).expect_err("no electrical file");
        assert!(
            e.to_string()
                .contains("missing.toml: cannot read the electrical file: "),
            "{e}"
        );
    }
}
