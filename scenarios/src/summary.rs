//! Aggregates of a campaign per theta over its seeds (`summary.json`).

use std::collections::BTreeMap;

use sailbench_rigs::RunRecord;
use serde::{Deserialize, Serialize};

/// Mean and sample standard deviation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub sd: f64,
    /// Values aggregated.
    pub n: usize,
}

impl Stat {
    /// Of these values (all zero when empty).
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        if n == 0 {
            return Self::default();
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Self { mean, sd, n }
    }

    /// `mean ± sd`, both with `digits` decimals (the tables' way of writing a statistic).
    pub fn pm(&self, digits: usize) -> String {
        format!("{:.digits$} ± {:.digits$}", self.mean, self.sd)
    }
}

/// One theta's aggregate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThetaSummary {
    /// Runs at this theta.
    pub runs: usize,
    /// Energy per loop: per run the mean of its loops, then over runs, J.
    pub energy_per_loop_j: Stat,
    /// Every loop's energy, J (the box plot's data).
    pub loop_energies_j: Vec<f64>,
    /// Energy of the completed loops of a run, J.
    pub total_energy_j: Stat,
    /// Energy per tack: per run the mean of its tacks, then over runs, J.
    pub tacking_energy_j: Stat,
    /// The most common number of tacks in a loop (ties: the smaller).
    pub tacks_per_loop_mode: u32,
    /// Tacks per loop, mean over loops.
    pub tacks_per_loop: Stat,
    /// How many loops had each number of tacks (turns, the beam-reach turn included).
    #[serde(default)]
    pub tacks_per_loop_counts: BTreeMap<u32, usize>,
    /// The most common number of `±θ` switches in a loop (ties: the smaller).
    #[serde(default)]
    pub theta_switches_per_loop_mode: u32,
    /// How many loops had each number of `±θ` switches.
    #[serde(default)]
    pub theta_switches_per_loop_counts: BTreeMap<u32, usize>,
    /// Stop events per loop (close-hauled, stopped at least the logbook's `stop_min_s`).
    #[serde(default)]
    pub stop_events_per_loop: Stat,
    /// How many loops had each number of stop events.
    #[serde(default)]
    pub stop_events_per_loop_counts: BTreeMap<u32, usize>,
    /// Loops whose beat ended on the right (`+θ`) tack, of the loops that reached the upper bar.
    #[serde(default)]
    pub beat_end_right: usize,
    /// Loops that reached the upper bar.
    #[serde(default)]
    pub beat_end_loops: usize,
    /// Time from the upper bar to the loop's end, s.
    #[serde(default)]
    pub return_time_s: Stat,
    /// Loop time over every loop, s.
    pub loop_time_s: Stat,
    /// Stall time per run, s.
    pub stall_time_s: Stat,
    /// Distance sailed per loop, m.
    pub distance_per_loop_m: Stat,
    /// Motor-on time per loop, s.
    pub motor_per_loop_s: Stat,
    /// Wall contacts over all runs.
    pub left_pool: u32,
    /// Runs that sailed every loop.
    pub finished: usize,
}

/// A failed run, as the summary lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    /// Run id.
    pub id: String,
    /// What went wrong.
    pub reason: String,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Runs in the campaign.
    pub runs: usize,
    /// Per theta (keys: the angle as written, e.g. "40").
    pub by_theta: BTreeMap<String, ThetaSummary>,
    /// Per theta and wind speed, when the campaign sweeps the wind (keys "40@1.30").
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub by_condition: BTreeMap<String, ThetaSummary>,
    /// Per theta, motor duty and switch-off bound, when the runs have more than one
    /// (duty, bound) pair (keys from [`motor_key`], e.g. "40@d0.60@b30").
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub by_motor: BTreeMap<String, ThetaSummary>,
    /// Runs that failed or did not finish.
    pub failed: Vec<Failure>,
}

/// The key of a theta, duty and bound in `by_motor`: "40@d0.60@b30".
pub fn motor_key(theta: f64, duty: f64, bound_deg: f64) -> String {
    format!("{}@d{duty:.2}@b{bound_deg}", theta_key(theta))
}

/// A `by_motor` key read back: (theta, duty, bound); None for another key.
pub fn parse_motor_key(key: &str) -> Option<(f64, f64, f64)> {
    let mut it = key.split('@');
    let t = it.next()?.parse().ok()?;
    let d = it.next()?.strip_prefix('d')?.parse().ok()?;
    let b = it.next()?.strip_prefix('b')?.parse().ok()?;
    it.next().is_none().then_some((t, d, b))
}

/// Per theta, duty and bound (see [`Summary::by_motor`]); empty unless the results hold
/// more than one (duty, bound) pair.
fn by_motor(results: &[RunResult]) -> BTreeMap<String, ThetaSummary> {
    let mut groups: BTreeMap<String, Vec<&RunRecord>> = BTreeMap::new();
    let mut pairs: Vec<(f64, f64)> = Vec::new();
    for r in results {
        let (Some(d), Some(b)) = (r.motor_duty, r.motor_bound_deg) else {
            continue;
        };
        if !pairs.contains(&(d, b)) {
            pairs.push((d, b));
        }
        groups
            .entry(motor_key(r.record.theta_deg, d, b))
            .or_default()
            .push(&r.record);
    }
    if pairs.len() < 2 {
        return BTreeMap::new();
    }
    groups
        .into_iter()
        .map(|(k, v)| (k, aggregate(&v)))
        .collect()
}

/// The key of an angle in `by_theta`.
pub fn theta_key(theta: f64) -> String {
    format!("{theta}")
}

/// How many times each value occurs.
fn counts_of(values: impl Iterator<Item = u32>) -> BTreeMap<u32, usize> {
    let mut counts = BTreeMap::new();
    for v in values {
        *counts.entry(v).or_default() += 1;
    }
    counts
}

/// The most common value (ties: the smaller; none: 0).
fn mode_of(counts: &BTreeMap<u32, usize>) -> u32 {
    counts
        .iter()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
        .map_or(0, |(k, _)| *k)
}

/// A distribution as the tables write it: `3×32 4×8` (value × loops).
pub fn counts_text(counts: &BTreeMap<u32, usize>) -> String {
    counts
        .iter()
        .map(|(v, n)| format!("{v}×{n}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn aggregate(records: &[&RunRecord]) -> ThetaSummary {
    let per_loop: Vec<f64> = records
        .iter()
        .filter(|r| !r.loops.is_empty())
        .map(|r| r.total_energy_j / r.loops.len() as f64)
        .collect();
    let loops: Vec<_> = records.iter().flat_map(|r| r.loops.iter()).collect();
    let counts = counts_of(loops.iter().map(|l| l.tacks));
    let switches = counts_of(loops.iter().map(|l| l.theta_switches));
    let stops = counts_of(loops.iter().map(|l| l.stop_events));
    let beat_ends: Vec<sailbench_rigs::Side> = loops.iter().filter_map(|l| l.beat_end).collect();
    let finished: Vec<&&RunRecord> = records.iter().filter(|r| r.finished).collect();
    ThetaSummary {
        runs: records.len(),
        energy_per_loop_j: Stat::of(&per_loop),
        loop_energies_j: loops.iter().map(|l| l.energy_j).collect(),
        total_energy_j: Stat::of(
            &finished
                .iter()
                .map(|r| r.total_energy_j)
                .collect::<Vec<_>>(),
        ),
        tacking_energy_j: Stat::of(
            &records
                .iter()
                .filter(|r| !r.tack_energies_j.is_empty())
                .map(|r| r.tacking_energy_per_tack_j)
                .collect::<Vec<_>>(),
        ),
        tacks_per_loop_mode: mode_of(&counts),
        tacks_per_loop: Stat::of(&loops.iter().map(|l| f64::from(l.tacks)).collect::<Vec<_>>()),
        tacks_per_loop_counts: counts,
        theta_switches_per_loop_mode: mode_of(&switches),
        theta_switches_per_loop_counts: switches,
        stop_events_per_loop: Stat::of(
            &loops
                .iter()
                .map(|l| f64::from(l.stop_events))
                .collect::<Vec<_>>(),
        ),
        stop_events_per_loop_counts: stops,
        beat_end_right: beat_ends
            .iter()
            .filter(|s| **s == sailbench_rigs::Side::Right)
            .count(),
        beat_end_loops: beat_ends.len(),
        return_time_s: Stat::of(
            &loops
                .iter()
                .filter(|l| l.beat_end.is_some())
                .map(|l| l.return_s)
                .collect::<Vec<_>>(),
        ),
        loop_time_s: Stat::of(&loops.iter().map(|l| l.time_s).collect::<Vec<_>>()),
        stall_time_s: Stat::of(&records.iter().map(|r| r.stall_time_s).collect::<Vec<_>>()),
        distance_per_loop_m: Stat::of(&loops.iter().map(|l| l.distance_m).collect::<Vec<_>>()),
        motor_per_loop_s: Stat::of(&loops.iter().map(|l| l.motor_s).collect::<Vec<_>>()),
        left_pool: records.iter().map(|r| r.left_pool).sum(),
        finished: finished.len(),
    }
}

/// Failed runs `(id, reason)` as the commands print them: `  failed: <id>: <reason>`, a
/// line each.
pub fn failed_lines<I: std::fmt::Display, R: std::fmt::Display>(
    failed: impl IntoIterator<Item = (I, R)>,
) -> String {
    failed
        .into_iter()
        .map(|(id, reason)| format!("  failed: {id}: {reason}\n"))
        .collect()
}

/// A run's record with the campaign's labels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Run id.
    pub id: String,
    /// Mean wind speed of the run, m/s.
    pub wind_m_s: f64,
    /// Duty of the tack-assist motor (None in a record written before it was kept).
    #[serde(default)]
    pub motor_duty: Option<f64>,
    /// Switch-off bound of the tack-assist motor, degrees (None as `motor_duty`).
    #[serde(default)]
    pub motor_bound_deg: Option<f64>,
    /// The record.
    #[serde(flatten)]
    pub record: RunRecord,
}

impl Summary {
    /// The failed runs as the commands print them: `  failed: <id>: <reason>`, a line each.
    pub fn failed_lines(&self) -> String {
        failed_lines(self.failed.iter().map(|f| (&f.id, &f.reason)))
    }

    /// Aggregates `results` (and lists `errors`, runs that produced no record).
    pub fn of(
        scenario: &str,
        results: &[RunResult],
        errors: &[Failure],
        sweeps_wind: bool,
    ) -> Self {
        let mut thetas: Vec<f64> = Vec::new();
        for r in results {
            if !thetas.contains(&r.record.theta_deg) {
                thetas.push(r.record.theta_deg);
            }
        }
        let mut by_theta = BTreeMap::new();
        let mut by_condition = BTreeMap::new();
        for t in &thetas {
            let recs: Vec<&RunRecord> = results
                .iter()
                .filter(|r| r.record.theta_deg == *t)
                .map(|r| &r.record)
                .collect();
            by_theta.insert(theta_key(*t), aggregate(&recs));
            if sweeps_wind {
                let mut winds: Vec<f64> = Vec::new();
                for r in results.iter().filter(|r| r.record.theta_deg == *t) {
                    if !winds.contains(&r.wind_m_s) {
                        winds.push(r.wind_m_s);
                    }
                }
                for w in winds {
                    let recs: Vec<&RunRecord> = results
                        .iter()
                        .filter(|r| r.record.theta_deg == *t && r.wind_m_s == w)
                        .map(|r| &r.record)
                        .collect();
                    by_condition.insert(format!("{}@{w:.2}", theta_key(*t)), aggregate(&recs));
                }
            }
        }
        let mut failed: Vec<Failure> = errors.to_vec();
        for r in results.iter().filter(|r| !r.record.finished) {
            failed.push(Failure {
                id: r.id.clone(),
                reason: format!(
                    "did not finish: {}{} of its loops, stopped by {:?} at {:.1} s",
                    r.record
                        .faults
                        .iter()
                        .map(|f| format!("{f}; "))
                        .collect::<String>(),
                    r.record.loops.len(),
                    r.record.stop,
                    r.record.sim_s
                ),
            });
        }
        Self {
            scenario: scenario.to_string(),
            runs: results.len() + errors.len(),
            by_theta,
            by_condition,
            by_motor: by_motor(results),
            failed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stat_is_mean_and_sample_sd() {
        let s = Stat::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(s.mean, 5.0);
        assert!((s.sd - 2.138_089_935).abs() < 1e-9);
        assert_eq!(Stat::of(&[3.0]).sd, 0.0);
        assert_eq!(Stat::of(&[]).n, 0);
    }
}
