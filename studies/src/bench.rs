//! The work of `sailbench bench campaign`: real-time factors of a campaign in one process,
//! recorded, and of one of its runs on the process layouts, each against a baseline measured
//! in the same invocation, and whether every layout gives the same run record.
//!
//! Figures:
//! - `in_process`: the whole campaign, every service in one process, runs in parallel on
//!   `jobs` threads, no MCAP (the baseline of `recorded`).
//! - `recorded`: the same campaign with the time series and an MCAP file per run, as
//!   `sailbench campaign` runs by default (the main job).
//! - `iceoryx2_two_process`, `zenoh_two_process`, `iceoryx2_per_service`: one run (theta 40 or
//!   the first theta, the first seed) on the two-process layout of the `local-processes` rig
//!   over iceoryx2 and over zenoh on loopback, and with each service its own process over
//!   iceoryx2; process start-up included. Their baseline is the same run in one process,
//!   sailed here just before.
//!
//! `same_record` compares the whole record of a run (every field, as its JSON bytes) and its
//! time series with the record of the same run in one process; for `recorded`, every run of
//! the campaign with its unrecorded twin.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use sailbench_rigs::rig::Transport;
use sailbench_rigs::{Layout, SeriesRow};
use sailbench_runner::RunEnv;
use serde::Serialize;

use sailbench_scenarios::campaign::{self, sail_one, sail_one_on, Options};
use sailbench_scenarios::summary::RunResult;
use sailbench_scenarios::{Campaign, RunSpec};

/// What `campaign_bench` needs besides the scenario.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Runs at once for the whole-campaign figures.
    pub jobs: usize,
    /// Keep the time series in the unrecorded campaign too.
    pub series: bool,
    /// The `sailbench` program the process layouts run.
    pub exe: PathBuf,
    /// Longest wait for a participant or the clock.
    pub timeout: Duration,
}

/// One figure: sim time against wall time, and against its baseline.
#[derive(Debug, Clone, Serialize)]
pub struct Figure {
    /// Runs sailed.
    pub runs: usize,
    /// Processes per run.
    pub processes: usize,
    /// Sim time, s.
    pub sim_s: f64,
    /// Wall time, s.
    pub wall_s: f64,
    /// Sim time over wall time.
    pub real_time_factor: f64,
    /// Wall time over the baseline's wall time (absent for the baseline itself).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slowdown_vs_in_process: Option<f64>,
    /// The baseline's wall time, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline_wall_s: Option<f64>,
    /// Whether every run's whole record (and series) equals the baseline's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub same_record: Option<bool>,
}

impl Figure {
    fn new(runs: usize, processes: usize, sim_s: f64, wall_s: f64) -> Self {
        Self {
            runs,
            processes,
            sim_s,
            wall_s,
            real_time_factor: sim_s / wall_s,
            slowdown_vs_in_process: None,
            baseline_wall_s: None,
            same_record: None,
        }
    }

    fn against(mut self, baseline_wall_s: f64, same: bool) -> Self {
        self.slowdown_vs_in_process = Some(self.wall_s / baseline_wall_s);
        self.baseline_wall_s = Some(baseline_wall_s);
        self.same_record = Some(same);
        self
    }
}

/// Every figure of one invocation.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignBench {
    /// Threads of the whole-campaign figures.
    pub jobs: usize,
    /// The run of the process layouts.
    pub run: String,
    /// The campaign in one process, unrecorded.
    pub in_process: Figure,
    /// The campaign with series and MCAP.
    pub recorded: Figure,
    /// One run, PC side and boat devices as two processes over iceoryx2.
    pub iceoryx2_two_process: Figure,
    /// The same two processes over zenoh on loopback.
    pub zenoh_two_process: Figure,
    /// One run, every service its own process over iceoryx2.
    pub iceoryx2_per_service: Figure,
}

impl Figure {
    /// The figure as a line of `sailbench bench campaign`, `name` first.
    pub fn line(&self, name: &str) -> String {
        let mut l = format!(
            "{name:<22} {:>2} runs {:>2} proc {:>8.0} s sim in {:>7.3} s: {:>7.0}x real time",
            self.runs, self.processes, self.sim_s, self.wall_s, self.real_time_factor
        );
        if let (Some(s), Some(same)) = (self.slowdown_vs_in_process, self.same_record) {
            l.push_str(&format!(
                "; {s:.2}x the baseline's wall; same record: {}",
                if same { "yes" } else { "NO" }
            ));
        }
        l
    }
}

impl CampaignBench {
    /// The figures of campaign `scenario` as `sailbench bench campaign` prints them.
    pub fn text(&self, scenario: &Path) -> String {
        let mut t = format!(
            "campaign {} on {} threads; the process layouts sail {} (baseline: the same run in one process)\n",
            scenario.display(),
            self.jobs,
            self.run
        );
        for (name, f) in [
            ("in one process", &self.in_process),
            ("recorded (series+MCAP)", &self.recorded),
            ("iceoryx2, 2 processes", &self.iceoryx2_two_process),
            ("zenoh, 2 processes", &self.zenoh_two_process),
            ("iceoryx2, per service", &self.iceoryx2_per_service),
        ] {
            t.push_str(&f.line(name));
            t.push('\n');
        }
        t
    }
}

/// Why a benchmark could not finish.
pub type BenchError = crate::study::StudyError;

fn run_error(what: &str, reason: impl std::fmt::Display) -> BenchError {
    BenchError::Run {
        what: what.to_string(),
        reason: reason.to_string(),
    }
}

/// Whether two runs gave the same whole record and series, byte for byte as JSON (so a NaN
/// compares equal to itself and a sign of zero counts).
pub fn same_run(a: &(RunResult, Vec<SeriesRow>), b: &(RunResult, Vec<SeriesRow>)) -> bool {
    let bytes = |r: &(RunResult, Vec<SeriesRow>)| serde_json::to_vec(r).ok();
    matches!((bytes(a), bytes(b)), (Some(x), Some(y)) if x == y)
}

fn results_by_id(results: &[RunResult]) -> Vec<(&str, Vec<u8>)> {
    let mut v: Vec<(&str, Vec<u8>)> = results
        .iter()
        .map(|r| (r.id.as_str(), serde_json::to_vec(r).unwrap_or_default()))
        .collect();
    v.sort();
    v
}

fn whole_campaign(
    c: &Campaign,
    jobs: usize,
    what: &str,
) -> Result<(Figure, Vec<RunResult>), BenchError> {
    let dir = tempfile::tempdir()?;
    let start = Instant::now();
    let o = campaign::run(
        c,
        dir.path(),
        Options {
            jobs,
            progress: false,
            ..Options::default()
        },
    )?;
    let wall = start.elapsed().as_secs_f64();
    if let Some(e) = o.errors.first() {
        return Err(run_error(
            what,
            format!("{} runs failed: {}", o.errors.len(), e.reason),
        ));
    }
    Ok((Figure::new(o.ran, 1, o.sim_s, wall), o.results))
}

/// A TCP port on loopback that was free a moment ago.
fn free_port() -> std::io::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

/// A fresh iceoryx2 root directory: on tmpfs (`/dev/shm`) where there is one. iceoryx2
/// writes a file per service, port and node there and syncs it; on a disk file system that
/// was a third of a two-process run's start-up (BENCHMARKS.md). Elsewhere the system's
/// temporary directory.
fn iox_root() -> std::io::Result<tempfile::TempDir> {
    let shm = Path::new("/dev/shm");
    if shm.is_dir() {
        if let Ok(d) = tempfile::Builder::new()
            .prefix("sailbench-iox")
            .tempdir_in(shm)
        {
            return Ok(d);
        }
    }
    tempfile::tempdir()
}

/// One run of `spec` on `layout`, its own iceoryx2 prefix and root.
fn on_layout(
    spec: &RunSpec,
    layout: &Layout,
    opts: &BenchOptions,
    tag: &str,
) -> Result<(f64, (RunResult, Vec<SeriesRow>)), BenchError> {
    let root = iox_root()?;
    let mut env = RunEnv {
        processes: sailbench_runner::ProcessSettings {
            exe: Some(opts.exe.clone()),
            iox_prefix: Some(format!("bc{}{tag}_", std::process::id())),
            iox_root: Some(root.path().to_path_buf()),
            bus_rig: Some(format!("bench{}{tag}", std::process::id())),
            timeout: opts.timeout,
            ..sailbench_runner::ProcessSettings::default()
        },
        ..RunEnv::default()
    };
    let start = Instant::now();
    let out = sail_one_on(spec, Some(layout), &mut env).map_err(|e| run_error(layout.name(), e))?;
    Ok((start.elapsed().as_secs_f64(), out))
}

/// Runs every figure of `sailbench bench campaign` for the scenario file `scenario`.
pub fn campaign_bench(scenario: &Path, opts: &BenchOptions) -> Result<CampaignBench, BenchError> {
    let mut plain = Campaign::load(scenario)?;
    let mut recorded = plain.clone();
    if !opts.series {
        plain.runs.edit(|r| r.plan.report.series_every_steps = None);
    }
    plain.scenario.outputs.record = false;
    recorded.scenario.outputs.record = true;

    let (in_process, plain_results) = whole_campaign(&plain, opts.jobs, "in one process")?;
    let (rec, rec_results) = whole_campaign(&recorded, opts.jobs, "recorded")?;
    let same = results_by_id(&plain_results) == results_by_id(&rec_results);
    let rec = rec.against(in_process.wall_s, same);

    // One run: theta 40 (or the first), the first seed, with the scenario's series setting.
    let theta = if plain.scenario.runs.theta_deg.contains(&40.0) {
        40.0
    } else {
        plain
            .scenario
            .runs
            .theta_deg
            .first()
            .copied()
            .unwrap_or(40.0)
    };
    let spec = recorded
        .runs
        .iter()
        .find(|r| r.theta_deg == theta)
        .ok_or_else(|| run_error("one run", "the scenario has no runs"))?;
    let t = Instant::now();
    let single = sail_one(&spec).map_err(|e| run_error("the run in one process", e))?;
    let single_wall = t.elapsed().as_secs_f64();

    let two = Layout::resolve("local-processes")?;
    let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    let layouts = [
        ("iox2", two.clone()),
        ("zen2", two.over(Transport::Zenoh, &endpoint)?),
        (
            "ioxs",
            Layout::per_service(Transport::Iceoryx2, "tcp/127.0.0.1:7447")?,
        ),
    ];
    let mut figures = Vec::new();
    for (tag, layout) in &layouts {
        let (wall, out) = on_layout(&spec, layout, opts, tag)?;
        let fig = Figure::new(1, layout.processes.len(), out.0.record.sim_s, wall)
            .against(single_wall, same_run(&out, &single));
        figures.push(fig);
    }
    let [iox2, zen2, ioxs]: [Figure; 3] = figures
        .try_into()
        .map_err(|_| run_error("layouts", "expected three figures"))?;
    Ok(CampaignBench {
        jobs: opts.jobs,
        run: spec.id.clone(),
        in_process,
        recorded: rec,
        iceoryx2_two_process: iox2,
        zenoh_two_process: zen2,
        iceoryx2_per_service: ioxs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_against_its_baseline_says_how_much_slower_and_whether_the_record_is_the_same() {
        let f = Figure::new(2, 1, 1000.0, 0.5);
        assert_eq!(
            f.line("in one process"),
            "in one process          2 runs  1 proc     1000 s sim in   0.500 s:    2000x real time"
        );
        let g = Figure::new(1, 2, 100.0, 1.0).against(0.5, false);
        assert!(
            g.line("x")
                .ends_with("; 2.00x the baseline's wall; same record: NO"),
            "{}",
            g.line("x")
        );
    }

    use sailbench_rigs::RunRecord;

    fn result(energy: f64) -> (RunResult, Vec<SeriesRow>) {
        let record: RunRecord = serde_json::from_value(serde_json::json!({
            "theta_deg": 40.0, "seed": 1, "loops": [], "total_energy_j": energy,
            "tacking_energy_per_tack_j": 0.0, "tack_energies_j": [], "tacks_completed": 0,
            "left_pool": 0, "stall_time_s": 0.0, "distance_m": 3.0, "finished": true,
            "sim_s": 10.0, "stop": "done",
        }))
        .unwrap_or_else(|e| panic!("record: {e}"));
        (
            RunResult {
                id: "theta40_s1".into(),
                wind_m_s: 1.0,
                motor_duty: None,
                motor_bound_deg: None,
                record,
            },
            Vec::new(),
        )
    }

    #[test]
    fn same_run_compares_every_field() {
        let a = result(12.5);
        assert!(same_run(&a, &a.clone()));
        assert!(!same_run(&a, &result(12.500000000000002)));
        let mut b = a.clone();
        b.0.record.seed = 2;
        assert!(!same_run(&a, &b), "a field besides energy and sim time");
        let mut c = a.clone();
        c.1.push(SeriesRow {
            t_s: 0.0,
            x_m: 0.0,
            y_m: 0.0,
            heading_deg: 0.0,
            speed_m_s: 0.0,
            setpoint_deg: 0.0,
            leg: 0,
            loop_index: 0,
            rudder_deg: 0.0,
            sail_deg: 0.0,
            motor_left: 0.0,
            motor_right: 0.0,
            power_w: 0.0,
            energy_j: 0.0,
        });
        assert!(!same_run(&a, &c), "the series count too");
    }

    #[test]
    fn a_layout_over_zenoh_keeps_its_processes() {
        let two = Layout::resolve("local-processes").unwrap_or_else(|e| panic!("{e}"));
        let z = two
            .over(Transport::Zenoh, "tcp/127.0.0.1:7999")
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(z.transport(), Transport::Zenoh);
        assert_eq!(z.processes, two.processes);
        assert_eq!(
            z.rig.spec.zenoh.as_ref().map(|s| s.endpoint.as_str()),
            Some("tcp/127.0.0.1:7999")
        );
    }
}
