//! `sailbench calibrate`: the electrical model's two powers (and named physics parameters)
//! fitted to a measured table or to a recorded run.

use std::path::PathBuf;

use anyhow::{bail, Context as _};
use clap::Args;
use sailbench_params::ParamsFile;
use sailbench_scenarios::calibrate::{self, FreeParam};
use sailbench_scenarios::report::Reference;
use sailbench_scenarios::Campaign;

/// `sailbench calibrate`.
#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Measured table (energy per loop and per tack per heading angle, the format of the
    /// paper's Table I); needs --scenario.
    #[arg(long, conflicts_with = "series")]
    pub table: Option<PathBuf>,
    /// The campaign whose runs are fitted to the table.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// A recorded run's series CSV (columns motor_left, motor_right, power_w), fitted sample
    /// by sample.
    #[arg(long)]
    pub series: Option<PathBuf>,
    /// Electrical file to start from and rewrite (default: the shipped one).
    #[arg(long, default_value = "services/sensors/params/electrical.toml")]
    pub electrical: PathBuf,
    /// Where the calibrated electrical file goes (default: print it).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also fit a physics parameter: KEY=LO:HI, e.g. boat.hull.yaw_linear_n_m_s=0.01:0.05
    /// (repeatable; needs --table).
    #[arg(long = "fit")]
    pub fit: Vec<FreeParam>,
    /// Directory for the rewritten boat.toml / pool.toml when --fit is given.
    #[arg(long)]
    pub out_physics: Option<PathBuf>,
    /// After a table fit, also sail this campaign (runs the fit never saw: other seeds, other
    /// winds) with the fitted values and print its residuals next to the in-sample ones
    /// (repeatable; needs --table).
    #[arg(long = "check-on")]
    pub check_on: Vec<PathBuf>,
    /// Runs at once.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Print the fit as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `sailbench calibrate ...`.
pub fn calibrate_cmd(a: CalibrateArgs) -> anyhow::Result<()> {
    let text = sailbench_params::read_text(&a.electrical).with_context(|| {
        format!(
            "{}: cannot read the electrical file",
            a.electrical.display()
        )
    })?;
    let electrical = sailbench_sensors::ElectricalParams::from_toml_str(
        &text,
        &a.electrical.display().to_string(),
    )?;
    let (base, motor, note, fitted, report) = match (&a.table, &a.series) {
        (Some(table), None) => {
            let Some(scenario) = &a.scenario else {
                bail!("--table needs --scenario: the campaign whose runs are fitted");
            };
            let reference = Reference::load(table)?;
            let campaign = Campaign::load(scenario)?;
            let command = format!(
                "sailbench calibrate --table {} --scenario {}{}",
                table.display(),
                scenario.display(),
                a.fit
                    .iter()
                    .map(|p| format!(" --fit {}={}:{}", p.key, p.lo, p.hi))
                    .collect::<String>()
            );
            let fitted = calibrate::table_provenance(&command, &campaign);
            let jobs = a.jobs.unwrap_or_else(super::campaign::cores);
            let fit = calibrate::fit_table(&campaign, &reference, &a.fit, jobs, &|m| {
                eprintln!("calibrate: {m}")
            })?;
            if let (Some(dir), false) = (&a.out_physics, fit.physics.is_empty()) {
                std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
                let src = campaign.scenario.boat.physics_dir.as_ref().map(|d| {
                    campaign
                        .file
                        .parent()
                        .unwrap_or(std::path::Path::new("."))
                        .join(d)
                });
                for (file, shipped) in [
                    ("boat", sailbench_physics::params::BOAT_TOML),
                    ("pool", sailbench_physics::params::POOL_TOML),
                ] {
                    let text = match &src {
                        Some(d) => sailbench_params::read(&d.join(format!("{file}.toml")))?,
                        None => shipped.to_string(),
                    };
                    let out = dir.join(format!("{file}.toml"));
                    let new = calibrate::rewrite_physics(&text, file, &fit.physics, &fitted)
                        .map_err(|e| anyhow::anyhow!("{file}.toml: {e}"))?;
                    std::fs::write(&out, new).with_context(|| out.display().to_string())?;
                }
            }
            let mut r = String::new();
            if a.json {
                r = serde_json::to_string_pretty(&fit)?;
            } else {
                r.push_str(&format!(
                    "electronics_w = {:.4} W, motor_full_duty_w = {:.4} W{}\n",
                    fit.electronics_w,
                    fit.motor_full_duty_w,
                    fit.physics
                        .iter()
                        .map(|(k, v)| format!(", {k} = {v:.6}"))
                        .collect::<String>()
                ));
                r.push_str("theta  loop J (table)  loop J (model)  resid    tack J (table)  tack J (model)  resid\n");
                for x in &fit.residuals {
                    r.push_str(&format!(
                        "{:>5}  {:>14.1}  {:>14.1}  {:>+5.1} %  {:>14.2}  {:>14.2}  {:>+5.1} %\n",
                        x.theta_deg,
                        x.loop_j,
                        x.model_loop_j,
                        100.0 * (x.model_loop_j - x.loop_j) / x.loop_j,
                        x.tack_j,
                        x.model_tack_j,
                        100.0 * (x.model_tack_j - x.tack_j) / x.tack_j
                    ));
                }
                r.push_str(&format!(
                    "rms residual: energy per loop {:.2} %, energy per tack {:.2} %\n",
                    100.0 * fit.rms_loop,
                    100.0 * fit.rms_tack
                ));
                let mut checks = Vec::new();
                for path in &a.check_on {
                    let c = Campaign::load(path)?;
                    eprintln!(
                        "calibrate: checking on {} ({} runs)",
                        path.display(),
                        c.runs.len()
                    );
                    for (wind, rows) in calibrate::check_on(&c, &fit, &reference, jobs)? {
                        checks.push((format!("{} @{wind} m/s", c.scenario.name), rows));
                    }
                }
                r.push_str("\nin sample:\n");
                r.push_str(&sailbench_scenarios::fidelity::text(&fit.in_sample));
                r.push('\n');
                r.push_str(&calibrate::side_by_side(&fit, &checks));
                for (label, rows) in &checks {
                    r.push_str(&format!("\n{label} (out of sample):\n"));
                    r.push_str(&sailbench_scenarios::fidelity::text(rows));
                }
            }
            let note = format!(
                "`{command}` fitted electronics_w and motor_full_duty_w{} \
                 (in-sample rms residual: {:.2} % per loop, {:.2} % per tack)",
                fit.physics
                    .iter()
                    .map(|(k, _)| format!(", {k}"))
                    .collect::<String>(),
                100.0 * fit.rms_loop,
                100.0 * fit.rms_tack
            );
            (fit.electronics_w, fit.motor_full_duty_w, note, fitted, r)
        }
        (None, Some(series)) => {
            let fit = calibrate::fit_series(series, electrical.load.motor_exponent)?;
            let r = if a.json {
                serde_json::to_string_pretty(&fit)?
            } else {
                format!(
                    "electronics_w = {:.4} W, motor_full_duty_w = {:.4} W from {} samples; rms residual {:.4} W\n",
                    fit.electronics_w, fit.motor_full_duty_w, fit.samples, fit.rms_w
                )
            };
            let note = format!(
                "`sailbench calibrate --series {}` fitted electronics_w and motor_full_duty_w (rms residual {:.4} W)",
                series.display(),
                fit.rms_w
            );
            let fitted = format!(
                "`sailbench calibrate --series {}` on the {} samples of that recorded run (power against motor duty)",
                series.display(),
                fit.samples
            );
            (fit.electronics_w, fit.motor_full_duty_w, note, fitted, r)
        }
        _ => bail!("give --table <file> --scenario <file>, or --series <file>"),
    };
    if !(base.is_finite() && motor.is_finite() && base >= 0.0 && motor >= 0.0) {
        bail!("the fit gives unphysical powers: electronics_w = {base}, motor_full_duty_w = {motor} (expected both >= 0)");
    }
    let new = calibrate::rewrite_electrical(&text, base, motor, &note, &fitted)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.electrical.display()))?;
    sailbench_sensors::ElectricalParams::from_toml_str(&new, "calibrated electrical file")?;
    if let Err(e) = sailbench_params::provenance::check(&new, "calibrated electrical file") {
        eprintln!("calibrate: WARNING: {e}");
    }
    match &a.out {
        Some(out) => {
            std::fs::write(out, &new).with_context(|| out.display().to_string())?;
            print!("{report}");
            eprintln!("calibrate: wrote {}", out.display());
        }
        None => {
            eprint!("{report}");
            print!("{new}");
        }
    }
    Ok(())
}
