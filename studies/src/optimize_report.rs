//! What `sailbench optimize` leaves: `optimize.json` (the search, every point and seed),
//! `optimize.md` and a plot of the sampled points and the fitted surface
//! (`optimize.svg`/`.png`); with several gust strengths, `robustness.md` and
//! `robustness.svg`/`.png` (the optimum against the gust strength).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::chart::{color, colour_bar, e2s, heat, legend, line_key, plot_both, Frame};
use crate::optimize::{Outcome, Report};
use crate::report::{file_err, ReportError};

/// The search as Markdown: the optimum with its intervals, the runs, the stop, the points.
pub fn markdown(r: &Report) -> String {
    let o = &r.outcome;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# {}: optimum of the energy per loop (rig {}, gusts x{}: σ {:.3} m/s, {:.1}°)\n",
        r.scenario, r.rig, r.gust_scale, r.gust_sigma.0, r.gust_sigma.1
    );
    match &o.best {
        Some(b) => {
            let duty = b
                .motor_duty
                .map_or(String::new(), |d| format!(", duty {d}"));
            let _ = writeln!(
                md,
                "- optimum: θ {}°{duty}: {:.1} J per loop, 95 % interval {:.1} to {:.1} J \
                 over {} seeds",
                b.theta_deg, b.energy_j, b.energy_ci_j.0, b.energy_ci_j.1, b.seeds
            );
        }
        None => {
            let _ = writeln!(md, "- no run gave an energy per loop");
        }
    }
    let _ = writeln!(
        md,
        "- θ interval of the optimum on these seeds (where a grid on them can find it): \
         {}° to {}°{}",
        o.theta_interval.0,
        o.theta_interval.1,
        o.duty_interval.map_or(String::new(), |d| format!(
            "; duty interval {} to {}",
            d.0, d.1
        ))
    );
    let _ = writeln!(
        md,
        "- θ within the seeds' noise of the optimum (paired t, 95 %; more seeds could rank \
         them first): {}° to {}°",
        o.noise_theta_interval.0, o.noise_theta_interval.1
    );
    if let Some((t, d)) = o.fitted_minimum {
        let _ = writeln!(
            md,
            "- fitted quadratic's minimum (in-sample, from {} points): θ {t:.1}°{}",
            o.fit.as_ref().map_or(0, |f| f.points.len()),
            d.map_or(String::new(), |d| format!(", duty {d:.3}"))
        );
    }
    let _ = writeln!(
        md,
        "- runs: {} ({} sailed now, {} kept from before, {} failed); a full lattice on the \
         same seeds: {} runs",
        o.runs,
        r.sailed,
        r.kept,
        r.failed.len(),
        o.grid_runs
    );
    let _ = writeln!(md, "- stopped: {}\n", o.stop);
    let _ = writeln!(
        md,
        "| θ (deg) | duty | seeds | mean (J) | sd (J) | contender | within noise |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for s in &o.samples {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.1} | {:.1} | {} | {} |",
            s.theta_deg,
            s.motor_duty.map_or("–".into(), |d| d.to_string()),
            s.energies_j.iter().filter(|e| e.1.is_some()).count(),
            s.mean_j,
            s.sd_j,
            if s.contender { "yes" } else { "" },
            if s.within_noise { "yes" } else { "" }
        );
    }
    md
}

/// Writes `optimize.json`, `optimize.md` and the plot into `dir`.
pub fn write(dir: &Path, r: &Report, title: &str) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(dir).map_err(|e| file_err(dir)(e.to_string()))?;
    let mut written = Vec::new();
    let p = dir.join("optimize.json");
    let json = serde_json::to_vec_pretty(r).map_err(|e| file_err(&p)(e.to_string()))?;
    std::fs::write(&p, json).map_err(|e| file_err(&p)(e.to_string()))?;
    written.push(p);
    let p = dir.join("optimize.md");
    std::fs::write(&p, markdown(r)).map_err(|e| file_err(&p)(e.to_string()))?;
    written.push(p);
    let o = &r.outcome;
    if o.space.duty.is_some() {
        written.extend(plot_2d(dir, o, title)?);
    } else {
        written.extend(plot_1d(dir, o, title)?);
    }
    Ok(written)
}

/// The plotted range of a lattice axis: a step beyond each end. Plotters looks for tick
/// marks for ever on a range whose width is not finite, so such an axis is refused here
/// ([`crate::optimize::space_of`] keeps every step within its axis's range of values).
fn padded(dir: &Path, ax: crate::optimize::Axis) -> Result<(f64, f64), ReportError> {
    let (a, b) = (ax.lo - ax.step, ax.hi + ax.step);
    if (b - a).is_finite() && b > a {
        Ok((a, b))
    } else {
        Err(ReportError::Plot {
            figure: dir.join("optimize.svg").display().to_string(),
            message: format!(
                "axis {}..{} every {}: expected a finite range to plot",
                ax.lo, ax.hi, ax.step
            ),
        })
    }
}

/// Energy per loop against theta: every seed's run, the means with their 95 % intervals,
/// the fitted quadratic over the points it was fitted to, the optimum's theta interval.
fn plot_1d(dir: &Path, o: &Outcome, title: &str) -> Result<Vec<PathBuf>, ReportError> {
    let mut written = Vec::new();
    let t = o.space.theta;
    let (x0, x1) = padded(dir, t)?;
    let vals: Vec<f64> = o
        .samples
        .iter()
        .flat_map(|s| s.energies_j.iter().filter_map(|e| e.1))
        .collect();
    let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))
    } else {
        (0.0, 1.0)
    };
    plot_both!(dir, "optimize", (900, 520), written, |root| {
        let mut ch = Frame::new(title, 18, 60, ("θ (deg)", "energy per loop (J)")).on(
            &root,
            x0..x1,
            lo..hi,
        )?;
        for ((a, b), rgb, alpha, label) in [
            (
                o.noise_theta_interval,
                RGBColor(170, 200, 240),
                0.4,
                "θ within the seeds' noise",
            ),
            (
                o.theta_interval,
                RGBColor(255, 220, 120),
                0.5,
                "θ interval of the optimum on these seeds",
            ),
        ] {
            ch.draw_series([Rectangle::new(
                [(a - t.step / 2.0, lo), (b + t.step / 2.0, hi)],
                rgb.mix(alpha).filled(),
            )])
            .map_err(e2s)?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], rgb.filled()));
        }
        ch.draw_series(o.samples.iter().flat_map(|s| {
            s.energies_j.iter().filter_map(move |e| {
                e.1.map(|v| Circle::new((s.theta_deg, v), 2, RGBColor(150, 150, 150).filled()))
            })
        }))
        .map_err(e2s)?
        .label("one run (seed)")
        .legend(|(x, y)| Circle::new((x + 10, y), 2, RGBColor(150, 150, 150).filled()));
        ch.draw_series(o.samples.iter().filter(|s| s.mean_j.is_finite()).map(|s| {
            let n = s.energies_j.iter().filter(|e| e.1.is_some()).count();
            let half = if n > 1 {
                crate::optimize::t975(n - 1) * s.sd_j / (n as f64).sqrt()
            } else {
                0.0
            };
            ErrorBar::new_vertical(
                s.theta_deg,
                s.mean_j - half,
                s.mean_j,
                s.mean_j + half,
                color(4).filled(),
                6,
            )
        }))
        .map_err(e2s)?
        .label("mean, 95 % interval")
        .legend(|(x, y)| Circle::new((x + 10, y), 3, color(4).filled()));
        if let Some(f) = &o.fit {
            let (f0, f1) = f
                .points
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                    (l.min(p.0), h.max(p.0))
                });
            let n = 100;
            let curve = (0..=n).map(|i| {
                let x = f0 + (f1 - f0) * f64::from(i) / f64::from(n);
                (x, f.at(x, None))
            });
            ch.draw_series(LineSeries::new(curve, color(1).stroke_width(2)))
                .map_err(e2s)?
                .label("fitted quadratic (in-sample)")
                .legend(line_key(color(1)));
        }
        if let Some(b) = &o.best {
            ch.draw_series([Cross::new(
                (b.theta_deg, b.energy_j),
                9,
                color(2).stroke_width(3),
            )])
            .map_err(e2s)?
            .label("optimum")
            .legend(|(x, y)| Cross::new((x + 10, y), 5, color(2)));
        }
        legend(&mut ch, SeriesLabelPosition::UpperRight)?;
        Ok::<(), String>(())?;
    });
    Ok(written)
}

/// Theta against duty: the fitted surface as a heat map over the box of the points it was
/// fitted to, every sampled point coloured by its mean, the optimum and its interval.
fn plot_2d(dir: &Path, o: &Outcome, title: &str) -> Result<Vec<PathBuf>, ReportError> {
    let mut written = Vec::new();
    let (t, Some(d)) = (o.space.theta, o.space.duty) else {
        return Ok(written);
    };
    let (x0, x1) = padded(dir, t)?;
    let (y0, y1) = padded(dir, d)?;
    let means: Vec<f64> = o
        .samples
        .iter()
        .map(|s| s.mean_j)
        .filter(|m| m.is_finite())
        .collect();
    let lo = means.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = means.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    plot_both!(dir, "optimize", (860, 560), written, |root| {
        let (main, bar) = root.split_horizontally(760);
        let mut ch = Frame::new(title, 16, 50, ("θ (deg)", "motor duty"))
            .without_mesh()
            .on(&main, x0..x1, y0..y1)?;
        if let Some(f) = &o.fit {
            let (mut a0, mut a1, mut b0, mut b1) = (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            );
            for p in &f.points {
                a0 = a0.min(p.0);
                a1 = a1.max(p.0);
                let y = p.1.unwrap_or(d.lo);
                b0 = b0.min(y);
                b1 = b1.max(y);
            }
            let (nx, ny) = (40, 30);
            let (dx, dy) = ((a1 - a0) / nx as f64, (b1 - b0) / ny as f64);
            ch.draw_series((0..nx).flat_map(|i| {
                (0..ny).map(move |j| {
                    let (x, y) = (a0 + dx * i as f64, b0 + dy * j as f64);
                    let v = f.at(x + dx / 2.0, Some(y + dy / 2.0));
                    Rectangle::new(
                        [(x, y), (x + dx, y + dy)],
                        heat(v, lo, hi).mix(0.6).filled(),
                    )
                })
            }))
            .map_err(e2s)?;
        }
        if let (Some((a, b)), Some((c, e))) = (Some(o.theta_interval), o.duty_interval) {
            ch.draw_series([Rectangle::new(
                [
                    (a - t.step / 2.0, c - d.step / 2.0),
                    (b + t.step / 2.0, e + d.step / 2.0),
                ],
                BLACK.stroke_width(1),
            )])
            .map_err(e2s)?
            .label("interval of the optimum")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], BLACK));
        }
        ch.draw_series(o.samples.iter().filter(|s| s.mean_j.is_finite()).map(|s| {
            let n = s.energies_j.iter().filter(|e| e.1.is_some()).count() as i32;
            Circle::new(
                (s.theta_deg, s.motor_duty.unwrap_or(d.lo)),
                3 + n,
                heat(s.mean_j, lo, hi).filled(),
            )
        }))
        .map_err(e2s)?
        .label("sampled point (size: seeds)")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, BLACK));
        if let Some(b) = &o.best {
            ch.draw_series([Cross::new(
                (b.theta_deg, b.motor_duty.unwrap_or(d.lo)),
                9,
                BLACK.stroke_width(3),
            )])
            .map_err(e2s)?
            .label("optimum")
            .legend(|(x, y)| Cross::new((x + 10, y), 5, BLACK));
        }
        legend(&mut ch, SeriesLabelPosition::UpperRight)?;
        colour_bar(&bar, lo, hi)?;
        Ok::<(), String>(())?;
    });
    Ok(written)
}

/// Writes `robustness.md` and `robustness.svg`/`.png` into `out`: the optimum (with the
/// theta range within the seeds' noise of it) at each gust strength.
pub fn write_robustness(out: &Path, reports: &[Report]) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(out).map_err(|e| file_err(out)(e.to_string()))?;
    let mut written = Vec::new();
    let p = out.join("robustness.md");
    std::fs::write(&p, robustness_markdown(reports)).map_err(|e| file_err(&p)(e.to_string()))?;
    written.push(p);
    let pts: Vec<(f64, f64, f64, f64)> = reports
        .iter()
        .filter_map(|r| {
            let b = r.outcome.best?;
            Some((
                r.gust_scale,
                b.theta_deg,
                r.outcome.noise_theta_interval.0,
                r.outcome.noise_theta_interval.1,
            ))
        })
        .collect();
    let g1 = pts.iter().map(|p| p.0).fold(1.0, f64::max) * 1.1;
    let (t0, t1) = reports.first().map_or((30.0, 60.0), |r| {
        (
            r.outcome.space.theta.lo - 1.0,
            r.outcome.space.theta.hi + 1.0,
        )
    });
    plot_both!(out, "robustness", (700, 460), written, |root| {
        let mut ch = Frame::new(
            "Optimum θ against the gust strength",
            18,
            50,
            ("gust strength (factor on the gust sigmas)", "θ (deg)"),
        )
        .on(&root, -0.1..g1, t0..t1)?;
        ch.draw_series(
            pts.iter()
                .map(|p| ErrorBar::new_vertical(p.0, p.2, p.1, p.3, color(4).filled(), 8)),
        )
        .map_err(e2s)?
        .label("optimum; bar: θ within the seeds' noise")
        .legend(|(x, y)| Circle::new((x + 10, y), 3, color(4).filled()));
        legend(&mut ch, SeriesLabelPosition::UpperRight)?;
        Ok::<(), String>(())?;
    });
    Ok(written)
}

/// How the optimum moves with the gust strength, as Markdown.
pub fn robustness_markdown(reports: &[Report]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Optimum against the gust strength\n");
    let _ = writeln!(
        md,
        "| gusts | σ speed (m/s) | σ direction (deg) | optimum θ (deg) | duty | θ interval | θ within noise | energy per loop (J, 95 %) | runs | stop |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for r in reports {
        let o = &r.outcome;
        let (t, d, e) = o.best.map_or(("–".into(), "–".into(), "–".into()), |b| {
            (
                b.theta_deg.to_string(),
                b.motor_duty.map_or("–".into(), |d| d.to_string()),
                format!(
                    "{:.1} ({:.1} to {:.1})",
                    b.energy_j, b.energy_ci_j.0, b.energy_ci_j.1
                ),
            )
        });
        let _ = writeln!(
            md,
            "| x{} | {:.3} | {:.1} | {t} | {d} | {} to {} | {} to {} | {e} | {} | {:?} |",
            r.gust_scale,
            r.gust_sigma.0,
            r.gust_sigma.1,
            o.theta_interval.0,
            o.theta_interval.1,
            o.noise_theta_interval.0,
            o.noise_theta_interval.1,
            o.runs,
            o.stop
        );
    }
    md
}
