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

use crate::campaign::{parallel_map, sail_one};
use crate::plan::{Campaign, RunSpec};
use crate::report::Reference;
use crate::summary::{RunResult, Summary};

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
                .get(&crate::summary::theta_key(*t))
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
    let check = per_theta(&sail_all(&with_powers(runs, base, motor), jobs)?, table);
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
        rms_loop: rms(&|r| (r.model_loop_j - r.loop_j) / r.loop_j),
        rms_tack: rms(&|r| (r.model_tack_j - r.tack_j) / r.tack_j),
        residuals,
    })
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

/// Sets `path` of `doc` to the number written as `repr`, keeping the comments around it.
fn set_number(doc: &mut toml_edit::DocumentMut, path: &[&str], repr: &str) -> Result<(), String> {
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
    let decor = value.decor().clone();
    let mut new: toml_edit::Value = repr.parse().map_err(|e| format!("{repr}: {e}"))?;
    *new.decor_mut() = decor;
    *value = new;
    Ok(())
}

/// `text` of an electrical file with the two powers replaced (comments and every other line
/// kept), headed by a note of where they came from.
pub fn rewrite_electrical(text: &str, base: f64, motor: f64, note: &str) -> Result<String, String> {
    let body: String = text
        .lines()
        .skip_while(|l| l.starts_with("# calibrated:"))
        .map(|l| format!("{l}\n"))
        .collect();
    let mut doc: toml_edit::DocumentMut = body.parse().map_err(|e| format!("{e}"))?;
    let expected =
        |e: String| format!("{e}: expected the keys load.electronics_w and load.motor_full_duty_w");
    set_number(&mut doc, &["load", "electronics_w"], &format!("{base:.4}")).map_err(expected)?;
    set_number(
        &mut doc,
        &["load", "motor_full_duty_w"],
        &format!("{motor:.4}"),
    )
    .map_err(expected)?;
    Ok(format!("# calibrated: {note}\n{doc}"))
}

/// A physics file's text with fitted keys (`<file>.<section>.<key>`) replaced, comments kept.
pub fn rewrite_physics(text: &str, file: &str, fitted: &[(String, f64)]) -> Result<String, String> {
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e| format!("{e}"))?;
    for (key, v) in fitted {
        if let Some(rest) = key.strip_prefix(&format!("{file}.")) {
            let path: Vec<&str> = rest.split('.').collect();
            set_number(&mut doc, &path, &format!("{v:.6}"))?;
        }
    }
    Ok(doc.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn electrical_rewrite_keeps_comments_and_other_keys() {
        let text = "[load]\nelectronics_w = 3.6   # Pi\nrudder_idle_w = 0.1\nmotor_full_duty_w = 8.0 # k\n";
        let out = rewrite_electrical(text, 3.25, 12.5, "test").expect("rewrite");
        assert!(out.starts_with("# calibrated: test\n"));
        assert!(out.contains("electronics_w = 3.2500") && out.contains("# Pi"));
        assert!(out.contains("motor_full_duty_w = 12.5000") && out.contains("rudder_idle_w = 0.1"));
        assert!(rewrite_electrical("[load]\n", 1.0, 1.0, "x").is_err());
        let again = rewrite_electrical(&out, 1.0, 2.0, "second").expect("rewrite");
        assert_eq!(again.matches("# calibrated:").count(), 1);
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
}
