//! The report's figures of a campaign that sweeps the tack-assist motor (`runs.motor_duty`,
//! `runs.motor_bound_deg`): the energy per loop over theta and duty as a heat map, and
//! Fig. 12 (energy per loop against theta) with one curve per duty. One pair per bound when
//! the bound is swept too.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::chart::{color, colour_bar, e2s, heat, legend, line_key, plot_both, Frame};
use crate::report::ReportError;
use sailbench_scenarios::summary::{parse_motor_key, Summary};

/// Mean energy per loop and its sd per (theta, duty), for one bound.
type Grid = BTreeMap<(u64, u64), (f64, f64, f64, f64)>;

/// `by_motor` per bound: (theta, duty) -> (theta, duty, mean, sd), keyed by bit patterns so
/// the map sorts as the numbers do (all positive).
fn grids(summary: &Summary) -> BTreeMap<u64, (f64, Grid)> {
    let mut out: BTreeMap<u64, (f64, Grid)> = BTreeMap::new();
    for (k, s) in &summary.by_motor {
        let Some((t, d, b)) = parse_motor_key(k) else {
            continue;
        };
        if s.energy_per_loop_j.n == 0 {
            continue;
        }
        out.entry(b.to_bits())
            .or_insert_with(|| (b, Grid::new()))
            .1
            .insert(
                (t.to_bits(), d.to_bits()),
                (t, d, s.energy_per_loop_j.mean, s.energy_per_loop_j.sd),
            );
    }
    out
}

/// The energy per loop per theta (rows) and duty (columns), per bound, as Markdown; empty
/// without a motor sweep.
pub(crate) fn table_markdown(summary: &Summary) -> String {
    let mut md = String::new();
    for (b, g) in grids(summary).values() {
        let duties = axis(g.values().map(|v| v.1));
        let thetas = axis(g.values().map(|v| v.0));
        let _ = writeln!(
            md,
            "\nEnergy per loop (J, mean ± sd over seeds) by θ and motor duty, switch-off bound {b}°:\n"
        );
        let _ = writeln!(
            md,
            "| θ (deg) | {} |",
            duties
                .iter()
                .map(|d| format!("duty {d}"))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(md, "|---|{}", "---|".repeat(duties.len()));
        for t in &thetas {
            let cells: Vec<String> = duties
                .iter()
                .map(|d| {
                    g.get(&(t.to_bits(), d.to_bits()))
                        .map_or("–".into(), |v| format!("{:.1} ± {:.1}", v.2, v.3))
                })
                .collect();
            let _ = writeln!(md, "| {t} | {} |", cells.join(" | "));
        }
    }
    md
}

fn axis(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = v.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// Writes `fig13_energy_theta_duty[_b<bound>]` (heat map) and
/// `fig12_energy_vs_theta_per_duty[_b<bound>]` into `out`.
pub(crate) fn figures(
    out: &Path,
    summary: &Summary,
    written: &mut Vec<PathBuf>,
) -> Result<(), ReportError> {
    let all = grids(summary);
    let several = all.len() > 1;
    for (b, g) in all.values() {
        let suffix = if several {
            format!("_b{b}")
        } else {
            String::new()
        };
        let thetas = axis(g.values().map(|v| v.0));
        let duties = axis(g.values().map(|v| v.1));
        let (elo, ehi) = g
            .values()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(v.2), h.max(v.2))
            });
        let cell = |a: &[f64]| {
            a.windows(2)
                .map(|w| w[1] - w[0])
                .fold(f64::INFINITY, f64::min)
                .min(1e9)
        };
        let (dt, dd) = (
            cell(&thetas).clamp(1e-3, 5.0),
            cell(&duties).clamp(1e-3, 0.2),
        );
        let (t0, t1) = (thetas[0] - dt / 2.0, thetas[thetas.len() - 1] + dt / 2.0);
        let (d0, d1) = (duties[0] - dd / 2.0, duties[duties.len() - 1] + dd / 2.0);
        let best = g
            .values()
            .min_by(|a, b| a.2.total_cmp(&b.2))
            .map(|v| (v.0, v.1));
        plot_both!(
            out,
            &format!("fig13_energy_theta_duty{suffix}"),
            (760, 520),
            written,
            |root| {
                let (main, bar) = root.split_horizontally(660);
                let mut ch = Frame::new(
                    &format!("Energy per loop (J) by θ and motor duty, bound {b}°"),
                    18,
                    50,
                    ("θ (deg)", "motor duty"),
                )
                .without_mesh()
                .on(&main, t0..t1, d0..d1)?;
                ch.draw_series(g.values().map(|v| {
                    Rectangle::new(
                        [
                            (v.0 - dt / 2.0, v.1 - dd / 2.0),
                            (v.0 + dt / 2.0, v.1 + dd / 2.0),
                        ],
                        heat(v.2, elo, ehi).filled(),
                    )
                }))
                .map_err(e2s)?;
                if let Some(p) = best {
                    ch.draw_series([Cross::new(p, 8, BLACK.stroke_width(2))])
                        .map_err(e2s)?
                        .label("lowest mean")
                        .legend(|(x, y)| Cross::new((x, y), 6, BLACK));
                    legend(&mut ch, SeriesLabelPosition::UpperRight)?;
                }
                colour_bar(&bar, elo, ehi)?;
                Ok::<(), String>(())?;
            }
        );
        let e_hi = g.values().map(|v| v.2 + v.3).fold(1.0, f64::max);
        plot_both!(
            out,
            &format!("fig12_energy_vs_theta_per_duty{suffix}"),
            (800, 480),
            written,
            |root| {
                let mut ch = Frame::new(
                    &format!("Energy per loop against θ per motor duty, bound {b}°"),
                    18,
                    55,
                    ("θ (deg)", "energy per loop (J)"),
                )
                .on(&root, t0 - dt..t1 + dt, 0.0..e_hi * 1.1)?;
                for (i, d) in duties.iter().enumerate() {
                    let col = color(i);
                    let pts: Vec<&(f64, f64, f64, f64)> =
                        g.values().filter(|v| v.1 == *d).collect();
                    ch.draw_series(pts.iter().map(|v| {
                        ErrorBar::new_vertical(v.0, v.2 - v.3, v.2, v.2 + v.3, col.filled(), 6)
                    }))
                    .map_err(e2s)?;
                    ch.draw_series(LineSeries::new(pts.iter().map(|v| (v.0, v.2)), col))
                        .map_err(e2s)?
                        .label(format!("duty {d}"))
                        .legend(line_key(col));
                }
                legend(&mut ch, SeriesLabelPosition::LowerRight)?;
                Ok::<(), String>(())?;
            }
        );
    }
    Ok(())
}
