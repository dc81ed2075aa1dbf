//! How a campaign compares with a measured table (the paper's Table I): per angle the
//! energies, tacks and their residuals, and the paper's claims about the order of the
//! energies. The model never reads the table; this module only compares with it.
//!
//! The claims are those of the paper's Section IV: 40 degrees costs the least; 35 costs more
//! than 40 (it stalls in the no-go zone); from 40 on the energy rises with the angle (45, 50,
//! 55). [`order_failures`] checks exactly these, on the table's angles, against the table's
//! own cheapest angle.

use serde::Serialize;

use crate::report::Reference;
use sailbench_scenarios::summary::{theta_key, RunResult, Summary};

/// One angle of a campaign next to the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Heading angle, degrees.
    pub theta_deg: f64,
    /// Model energy per loop (mean over runs), J.
    pub loop_j: f64,
    /// Its sample standard deviation over runs, J.
    pub loop_sd_j: f64,
    /// Table energy per loop, J.
    pub table_loop_j: f64,
    /// Model energy per tack, J.
    pub tack_j: f64,
    /// Table energy per tack, J.
    pub table_tack_j: f64,
    /// Most frequent tacks per loop of the model.
    pub tacks_per_loop: u32,
    /// Table tacks per loop, when the table gives them.
    pub table_tacks_per_loop: Option<f64>,
    /// Mean loop time, s.
    pub loop_time_s: f64,
    /// Mean stall time per run, s.
    pub stall_s: f64,
    /// Runs, and of those how many sailed every loop and how many touched a wall.
    pub runs: usize,
    /// Runs that sailed every loop.
    pub finished: usize,
    /// Wall contacts over the runs.
    pub left_pool: u32,
}

/// A model's energies beside the measured ones, and their relative residuals.
pub trait Residuals {
    /// `[(model, measured)]` energy per loop, then per tack, J.
    fn energies(&self) -> [(f64, f64); 2];

    /// Relative residual of the energy per loop, model over measured minus 1.
    fn loop_residual(&self) -> f64 {
        let [(model, measured), _] = self.energies();
        (model - measured) / measured
    }

    /// Relative residual of the energy per tack, model over measured minus 1.
    fn tack_residual(&self) -> f64 {
        let [_, (model, measured)] = self.energies();
        (model - measured) / measured
    }
}

impl Residuals for Row {
    fn energies(&self) -> [(f64, f64); 2] {
        [
            (self.loop_j, self.table_loop_j),
            (self.tack_j, self.table_tack_j),
        ]
    }
}

/// The table's angles the campaign sailed, in the table's order.
pub fn rows(results: &[RunResult], table: &Reference) -> Vec<Row> {
    let s = Summary::of("fidelity", results, &[], false);
    table
        .heading_angle_deg
        .iter()
        .enumerate()
        .filter_map(|(i, t)| {
            let th = s.by_theta.get(&theta_key(*t))?;
            Some(Row {
                theta_deg: *t,
                loop_j: th.energy_per_loop_j.mean,
                loop_sd_j: th.energy_per_loop_j.sd,
                table_loop_j: *table.energy_per_loop_j.get(i)?,
                tack_j: th.tacking_energy_j.mean,
                table_tack_j: *table.tacking_energy_j.get(i)?,
                tacks_per_loop: th.tacks_per_loop_mode,
                table_tacks_per_loop: table.tacks_per_loop.get(i).copied(),
                loop_time_s: th.loop_time_s.mean,
                stall_s: th.stall_time_s.mean,
                runs: th.runs,
                finished: th.finished,
                left_pool: th.left_pool,
            })
        })
        .collect()
}

/// [`rows`] per wind speed of `results`, ascending: `(wind, rows)`.
pub fn by_wind(results: &[RunResult], table: &Reference) -> Vec<(f64, Vec<Row>)> {
    let mut winds: Vec<f64> = results.iter().map(|r| r.wind_m_s).collect();
    winds.sort_by(f64::total_cmp);
    winds.dedup();
    winds
        .into_iter()
        .map(|w| {
            let of: Vec<RunResult> = results
                .iter()
                .filter(|r| r.wind_m_s == w)
                .cloned()
                .collect();
            (w, rows(&of, table))
        })
        .collect()
}

/// RMS of the relative residuals of energy per loop.
pub fn rms_loop(rows: &[Row]) -> f64 {
    rms(rows.iter().map(Row::loop_residual))
}

/// RMS of the relative residuals of energy per tack.
pub fn rms_tack(rows: &[Row]) -> f64 {
    rms(rows.iter().map(Row::tack_residual))
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (s / n.max(1) as f64).sqrt()
}

/// The angle of least energy per loop, of `(theta, energy)` pairs.
pub fn argmin(e: &[(f64, f64)]) -> Option<f64> {
    e.iter().min_by(|a, b| a.1.total_cmp(&b.1)).map(|p| p.0)
}

/// The paper's claims on the order of the energies that `e` (`(theta, energy per loop)`,
/// ascending theta) breaks, in words; empty when it keeps them all. `best` is the table's
/// cheapest angle: it must be the cheapest of `e`, every smaller angle must cost more than it,
/// and from it on the energy must rise with every step of the angle.
pub fn order_failures(e: &[(f64, f64)], best: f64) -> Vec<String> {
    let mut out = Vec::new();
    let Some(b) = e.iter().position(|p| p.0 == best) else {
        return vec![format!("no run at {best} deg")];
    };
    if let Some(m) = argmin(e).filter(|m| *m != best) {
        out.push(format!("the cheapest angle is {m} deg, not {best} deg"));
    }
    for (t, v) in &e[..b] {
        if *v <= e[b].1 {
            out.push(format!(
                "E{t} = {v:.1} J does not exceed E{best} = {:.1} J",
                e[b].1
            ));
        }
    }
    for w in e[b..].windows(2) {
        if w[1].1 <= w[0].1 {
            out.push(format!(
                "E{} = {:.1} J does not exceed E{} = {:.1} J",
                w[1].0, w[1].1, w[0].0, w[0].1
            ));
        }
    }
    out
}

/// True when `e` ranks the angles exactly as the table does (all pairs, not only the claims
/// of [`order_failures`]).
pub fn same_ranking(e: &[(f64, f64)], table: &Reference) -> bool {
    let rank = |v: &[(f64, f64)]| {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|a, b| v[*a].1.total_cmp(&v[*b].1));
        idx.into_iter().map(|i| v[i].0).collect::<Vec<_>>()
    };
    let t: Vec<(f64, f64)> = e
        .iter()
        .filter_map(|(th, _)| Some((*th, table.energy_per_loop_j[table.index_of(*th)?])))
        .collect();
    t.len() == e.len() && rank(e) == rank(&t)
}

/// The energies per loop of `rows`, as `(theta, J)`.
pub fn energies(rows: &[Row]) -> Vec<(f64, f64)> {
    rows.iter().map(|r| (r.theta_deg, r.loop_j)).collect()
}

/// The table's cheapest angle.
pub fn table_best(table: &Reference) -> Option<f64> {
    argmin(
        &table
            .heading_angle_deg
            .iter()
            .copied()
            .zip(table.energy_per_loop_j.iter().copied())
            .collect::<Vec<_>>(),
    )
}

/// A plain-text table of `rows`, one line per angle.
pub fn text(rows: &[Row]) -> String {
    let mut s = String::from(
        "theta  J/loop (table)   resid  J/tack (table)   resid  tacks (table)  loop s  stall s  done\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{:>5}  {:>6.1} ({:>5.1})  {:>+5.1} %  {:>5.2} ({:>5.2})  {:>+5.1} %  {:>5} ({:>5})  {:>6.1}  {:>7.2}  {}/{}{}\n",
            r.theta_deg,
            r.loop_j,
            r.table_loop_j,
            100.0 * r.loop_residual(),
            r.tack_j,
            r.table_tack_j,
            100.0 * r.tack_residual(),
            r.tacks_per_loop,
            r.table_tacks_per_loop
                .map_or_else(|| "-".to_owned(), |t| format!("{t}")),
            r.loop_time_s,
            r.stall_s,
            r.finished,
            r.runs,
            if r.left_pool > 0 {
                format!(", {} wall contacts", r.left_pool)
            } else {
                String::new()
            }
        ));
    }
    s.push_str(&format!(
        "rms residual: {:.2} % per loop, {:.2} % per tack\n",
        100.0 * rms_loop(rows),
        100.0 * rms_tack(rows)
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_failures_are_the_papers_claims() {
        let paper = [
            (35.0, 255.0),
            (40.0, 234.0),
            (45.0, 269.0),
            (50.0, 275.0),
            (55.0, 289.0),
        ];
        assert!(order_failures(&paper, 40.0).is_empty());
        let mut e = paper;
        e[0].1 = 230.0;
        let f = order_failures(&e, 40.0);
        assert_eq!(f.len(), 2, "{f:?}");
        assert!(f[0].contains("cheapest angle is 35"), "{f:?}");
        let mut e = paper;
        e[3].1 = 290.0;
        let f = order_failures(&e, 40.0);
        assert_eq!(f, ["E55 = 289.0 J does not exceed E50 = 290.0 J"]);
        assert_eq!(order_failures(&paper[..1], 40.0), ["no run at 40 deg"]);
    }
}
