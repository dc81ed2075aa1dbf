//! Running a campaign: every run fully emulated, in parallel up to `jobs`, into a directory
//! that keeps each finished run, so an interrupted campaign resumes where it stopped.
//!
//! Layout of the directory:
//! - `campaign.json`: scenario name, file and fingerprint, the run ids;
//! - `runs/<id>/record.json`: the run (written last: its presence marks the run done),
//!   with `loops.csv`, `tacks.csv`, `series.csv` and the MCAP recording `run.mcap` beside
//!   it, or `error.txt` for a run that failed;
//! - `results.csv`, `results.json`: one row per run; `summary.json`: per theta over seeds;
//! - `shard.json` in a shard's directory ([`crate::shard`]): which share of the runs it sails;
//! - `campaign.lock` ([`crate::lock`]): held by the process sailing into the directory.
//!
//! Every file is read back through the one bounded reader of regular files
//! ([`sailbench_params::read_text_up_to`]), and every record is checked against the plan
//! before it is kept ([`crate::record_check`]).

use std::io::Write as _;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use crate::plan::{Campaign, RunSpec};
use crate::summary::{Failure, RunResult, Summary};

/// Why a campaign could not run (a single failed run is not one of these: it is reported
/// and the rest continue).
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// Writing or reading the output directory failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The directory holds another campaign.
    #[error(
        "{path}: holds the campaign '{found_name}' with fingerprint {found}, not '{name}' with \
         fingerprint {expected} (the scenario or a file it reads changed); use a new --out \
         directory or remove this one"
    )]
    Foreign {
        /// campaign.json.
        path: PathBuf,
        /// Its scenario name.
        found_name: String,
        /// Its fingerprint.
        found: String,
        /// This scenario's name.
        name: String,
        /// This scenario's fingerprint.
        expected: String,
    },
    /// The directory is another shard than the one asked for, or a shard asked for is
    /// not one of this campaign's.
    #[error("{path}: {message}")]
    Shard {
        /// `shard.json`, or the scenario file.
        path: PathBuf,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A file of the directory does not parse.
    #[error("{path}: {message}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A run's record is not the run the plan sails under its id ([`crate::record_check`]).
    #[error(
        "{path}: record refused: {reason}; it is not the run the plan sails under this id \
         (remove its run directory to sail it again)"
    )]
    Refused {
        /// The record.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// Another process sails or merges into the directory.
    #[error(transparent)]
    Locked(#[from] crate::lock::LockError),
}

/// The most a campaign-wide file (`campaign.json`, `shard.json`, `summary.json`) may hold,
/// bytes: they grow with the runs (some 20 bytes per run id, more per loop in the summary).
pub const MAX_CAMPAIGN_FILE_BYTES: u64 = 256 << 20;

/// Reads a file of the campaign directory that may be missing: None when it is; a FIFO, a
/// device or a file over `max` bytes is refused, naming it.
pub fn read_file(path: &Path, max: u64) -> Result<Option<String>, CampaignError> {
    match sailbench_params::read_text_up_to(path, max) {
        Ok(t) => Ok(Some(t)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io(path)(e)),
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CampaignError + '_ {
    move |source| CampaignError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `value` to `path` as pretty JSON, atomically ([`write_atomic`]).
fn write_json(path: &Path, value: &impl Serialize) -> Result<(), CampaignError> {
    let json = serde_json::to_vec_pretty(value).map_err(|e| CampaignError::Corrupt {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_atomic(path, &json)
}

/// Writes `bytes` to `path` through a temporary file and a rename, so a reader (or a resumed
/// campaign) never sees half a file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CampaignError> {
    let tmp = path.with_extension("tmp");
    {
        let mut f = std::fs::File::create(&tmp).map_err(io(&tmp))?;
        f.write_all(bytes).map_err(io(&tmp))?;
        f.sync_all().map_err(io(&tmp))?;
    }
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// `campaign.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CampaignFile {
    /// Scenario name.
    pub scenario: String,
    /// The scenario file.
    pub file: String,
    /// Fingerprint of its inputs.
    pub fingerprint: String,
    /// Whether it sweeps the wind.
    pub sweeps_wind: bool,
    /// Run ids in campaign order.
    pub runs: Vec<String>,
    /// Course geometry of the runs (bars and start point), for the report's figures.
    pub course: sailbench_control::CourseConfig,
    /// Pool size (width, length), m.
    pub pool_m: (f64, f64),
    /// The rig the runs sailed on (the scenario's, or `--rig`'s), for a merge that derives
    /// the plan again (absent in a file written before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rig: Option<String>,
}

impl CampaignFile {
    /// The file of `campaign`, as its directory holds it.
    pub fn of(campaign: &Campaign) -> Self {
        let first = campaign.runs.get(0);
        Self {
            scenario: campaign.scenario.name.clone(),
            file: campaign.file.display().to_string(),
            fingerprint: campaign.fingerprint.clone(),
            sweeps_wind: campaign.scenario.runs.wind_speed_m_s.is_some(),
            runs: campaign.runs.keys().map(|k| k.id).collect(),
            course: first
                .as_ref()
                .map(|r| r.setup.boat.controller.course.clone())
                .unwrap_or_default(),
            pool_m: first.as_ref().map_or((8.0, 12.0), |r| {
                (
                    r.setup.physics.env.pool.width_m,
                    r.setup.physics.env.pool.length_m,
                )
            }),
            rig: Some(campaign.scenario.rig.clone()),
        }
    }
}

/// What a campaign did.
#[derive(Debug)]
pub struct Outcome {
    /// Every run with a record (kept from before and new).
    pub results: Vec<RunResult>,
    /// Runs that failed without a record.
    pub errors: Vec<Failure>,
    /// Runs kept from an earlier, interrupted campaign.
    pub skipped: usize,
    /// Runs sailed now.
    pub ran: usize,
    /// Sim seconds sailed now.
    pub sim_s: f64,
    /// The summary written.
    pub summary: Summary,
}

impl Outcome {
    /// The closing lines of `sailbench campaign`: what was sailed of `campaign` into `out`
    /// (shard `shard` of it) in `wall_s` seconds, then each failed run.
    pub fn text(
        &self,
        campaign: &Campaign,
        shard: Option<crate::shard::Shard>,
        wall_s: f64,
        out: &Path,
    ) -> String {
        let share = shard.map_or(String::new(), |s| format!(" shard {s}"));
        format!(
            "campaign '{}'{share} on rig '{}': {} runs sailed now, {} kept from before, {} failed; {:.0} s sim \
             in {:.2} s ({:.0}x real time); results in {}\n{}",
            campaign.scenario.name,
            campaign.layout.name(),
            self.ran,
            self.skipped,
            self.summary.failed.len(),
            self.sim_s,
            wall_s,
            if wall_s > 0.0 { self.sim_s / wall_s } else { 0.0 },
            out.display(),
            self.summary.failed_lines()
        )
    }

    /// Whether the campaign succeeded: `Err` with why not (stopped by a signal, failed
    /// runs), `Ok` with a note for a shard whose failed runs are recorded for the merge.
    pub fn verdict(&self, shard: bool, stopped: bool) -> Result<Option<String>, String> {
        if stopped {
            Err("stopped by a signal: the finished runs are kept, `campaign` again resumes".into())
        } else if !self.errors.is_empty() && shard {
            // The shard's task succeeds: its failed runs are recorded and the merge reports
            // them, as one machine's campaign would.
            Ok(Some(format!(
                "{} runs failed; recorded for `campaign merge`, which reports them",
                self.errors.len()
            )))
        } else if !self.errors.is_empty() {
            Err(failed_runs(self.errors.len()))
        } else {
            Ok(None)
        }
    }
}

/// The error of a campaign (or a merge) with `n` failed runs, listed before it.
pub fn failed_runs(n: usize) -> String {
    format!("{n} runs failed (listed above)")
}

/// `sailbench scenario check`'s line: the scenario `file`'s campaign, its runs and its
/// fingerprint.
pub fn check_text(c: &Campaign, file: &Path) -> String {
    let s = &c.scenario;
    let faults: Vec<&str> = s.faults.iter().map(|f| f.kind()).collect();
    format!(
        "{}: ok: scenario '{}' on {}, {} runs ({} theta x {} wind x {} duty x {} bound x {} seeds), \
         {} loops each, time limit {} s, faults: {}; fingerprint {}",
        file.display(),
        s.name,
        s.rig,
        c.runs.len(),
        s.runs.theta_deg.len(),
        s.runs.wind_speed_m_s.as_ref().map_or(1, Vec::len),
        s.runs.motor_duty.as_ref().map_or(1, Vec::len),
        s.runs.motor_bound_deg.as_ref().map_or(1, Vec::len),
        s.seeds().len(),
        s.runs.loops,
        s.stop.time_limit_s,
        if faults.is_empty() { "none".to_string() } else { faults.join(", ") },
        c.fingerprint
    )
}

/// Options of [`run`].
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// Runs sailed at once (process rigs sail one at a time).
    pub jobs: usize,
    /// Draw a progress bar (on stderr, when it is a terminal).
    pub progress: bool,
    /// Stop after this many new runs (the rest stay for a resume); None: all.
    pub max_runs: Option<usize>,
    /// The processes of a process rig.
    pub processes: sailbench_runner::ProcessSettings,
    /// Set by Ctrl-C: the campaign stops between or inside runs (an interrupted run is
    /// reported, not kept).
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Sail only this shard's runs ([`crate::shard`]); `out` is then the shard's directory.
    pub shard: Option<crate::shard::Shard>,
    /// The wall clock (Unix ns), read at each recorded run's start for its recording's
    /// metadata; None: recordings note no wall-clock start.
    pub wall_clock: Option<fn() -> u64>,
}

/// A run's directory.
pub fn run_dir(out: &Path, id: &str) -> PathBuf {
    out.join("runs").join(id)
}

/// Reads a finished run back, or None when it is not finished; unchecked (see
/// [`read_checked`]).
pub fn read_result(out: &Path, id: &str) -> Result<Option<RunResult>, CampaignError> {
    let path = run_dir(out, id).join("record.json");
    let Some(text) = read_file(&path, sailbench_params::MAX_FILE_BYTES)? else {
        return Ok(None);
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| CampaignError::Corrupt {
            path,
            message: format!("not a run record: {e}"),
        })
}

/// Reads run `i` of `runs` back from `out`, or None when it is not finished, and checks the
/// record against the plan's run ([`crate::record_check::check`]): the one reader of records
/// on a resume and in a merge.
pub fn read_checked(
    out: &Path,
    runs: &crate::plan::Runs,
    i: usize,
) -> Result<Option<RunResult>, CampaignError> {
    let Some(id) = runs.id(i) else {
        return Ok(None);
    };
    let Some(r) = read_result(out, &id)? else {
        return Ok(None);
    };
    let refused = |reason: String| CampaignError::Refused {
        path: run_dir(out, &id).join("record.json"),
        reason,
    };
    let spec = runs
        .get(i)
        .ok_or_else(|| refused("the plan has no such run".into()))?;
    crate::record_check::check(&r, &spec).map_err(refused)?;
    Ok(Some(r))
}

fn csv_bytes<T: Serialize>(rows: &[T]) -> Result<Vec<u8>, String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| e.to_string())?;
    }
    w.into_inner().map_err(|e| e.to_string())
}

fn save_run(
    dir: &Path,
    result: &RunResult,
    series: &[sailbench_rigs::SeriesRow],
) -> Result<(), CampaignError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let err = |path: PathBuf| move |message: String| CampaignError::Corrupt { path, message };
    let csv = |name: &str, bytes: Result<Vec<u8>, String>| {
        let path = dir.join(name);
        write_atomic(&path, &bytes.map_err(err(path.clone()))?)
    };
    csv("loops.csv", csv_bytes(&result.record.loops))?;
    csv(
        sailbench_rigs::TACKS_FILE,
        csv_bytes(&result.record.tack_log),
    )?;
    csv(sailbench_rigs::LEGS_FILE, csv_bytes(&result.record.legs))?;
    if !series.is_empty() {
        csv("series.csv", csv_bytes(series))?;
    }
    let json = serde_json::to_vec_pretty(result)
        .map_err(|e| err(dir.join("record.json"))(e.to_string()))?;
    write_atomic(&dir.join("record.json"), &json)
}

/// The progress bar of a long job on stderr (hidden when `shown` is false): `len` items of
/// `what` (`runs`, `draws`) to go, saying first how many finished ones a resumed job kept.
pub fn progress_bar(shown: bool, len: usize, what: &str, kept: usize) -> indicatif::ProgressBar {
    if !shown {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(len as u64);
    let template = format!(
        "{{bar:40}} {{pos}}/{{len}} {what}  {{elapsed_precise}} elapsed  ETA {{eta}}  {{msg}}"
    );
    b.set_style(
        indicatif::ProgressStyle::with_template(&template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    if kept > 0 {
        b.println(format!("resuming: {kept} finished {what} kept"));
    }
    b
}

/// Maps `f` over `items` on `jobs` threads; results in input order.
pub fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    jobs: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<(usize, R)>> = Mutex::new(Vec::with_capacity(items.len()));
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1).min(items.len().max(1)) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(item) = items.get(i) else { break };
                let r = f(item);
                out.lock().unwrap_or_else(|p| p.into_inner()).push((i, r));
            });
        }
    });
    let mut v = out.into_inner().unwrap_or_else(|p| p.into_inner());
    v.sort_by_key(|e| e.0);
    v.into_iter().map(|e| e.1).collect()
}

/// Sails one run with the rig's services in this process, catching a panic as a failure
/// so the campaign goes on.
pub fn sail_one(spec: &RunSpec) -> Result<(RunResult, Vec<sailbench_rigs::SeriesRow>), String> {
    sail_one_on(spec, None, &mut sailbench_runner::RunEnv::default())
}

/// Sails one run on `layout` (None: the rig's services in this process), with `env`
/// (recording, processes, Ctrl-C), catching a panic as a failure.
pub fn sail_one_on(
    spec: &RunSpec,
    layout: Option<&sailbench_rigs::Layout>,
    env: &mut sailbench_runner::RunEnv<'_>,
) -> Result<(RunResult, Vec<sailbench_rigs::SeriesRow>), String> {
    let out = std::panic::catch_unwind(AssertUnwindSafe(|| match layout {
        Some(l) => sailbench_runner::sail_run(l, &spec.setup, &spec.plan, env),
        None => sailbench_runner::run_services(
            &spec.services,
            &spec.setup,
            &spec.plan,
            env.mcap
                .as_deref()
                .map(|p| (p, env.wall_clock_start_unix_ns)),
        ),
    }));
    match out {
        Ok(Ok(o)) => Ok((
            RunResult {
                id: spec.id.clone(),
                wind_m_s: spec.wind_m_s,
                motor_duty: Some(spec.motor_duty),
                motor_bound_deg: Some(spec.motor_bound_deg),
                record: o.record,
            },
            o.series,
        )),
        Ok(Err(e)) => Err(e.to_string()),
        Err(p) => Err(format!(
            "panicked: {}",
            p.downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| p.downcast_ref::<&str>().copied())
                .unwrap_or("(no message)")
        )),
    }
}

/// Runs `campaign` into `out`.
pub fn run(campaign: &Campaign, out: &Path, opts: Options) -> Result<Outcome, CampaignError> {
    std::fs::create_dir_all(out.join("runs")).map_err(io(out))?;
    let _lock = crate::lock::DirLock::take(out)?;
    let sweeps_wind = campaign.scenario.runs.wind_speed_m_s.is_some();
    let meta = CampaignFile::of(campaign);
    let meta_path = out.join("campaign.json");
    let selected = select_shard(campaign, out, opts.shard, meta_path.exists())?;
    match read_file(&meta_path, MAX_CAMPAIGN_FILE_BYTES)? {
        Some(text) => {
            let found: CampaignFile =
                serde_json::from_str(&text).map_err(|e| CampaignError::Corrupt {
                    path: meta_path.clone(),
                    message: format!("not a campaign file: {e}"),
                })?;
            if found.fingerprint != meta.fingerprint {
                return Err(CampaignError::Foreign {
                    path: meta_path,
                    found_name: found.scenario,
                    found: found.fingerprint,
                    name: meta.scenario,
                    expected: meta.fingerprint,
                });
            }
            if found.runs != meta.runs {
                // The same inputs with other runs: `sailbench optimize` adds the points it
                // chooses to its directory as it goes. The runs kept stay valid.
                write_json(&meta_path, &meta)?;
            }
        }
        None => {
            write_json(&meta_path, &meta)?;
        }
    }

    let mut done: Vec<Option<RunResult>> = Vec::with_capacity(campaign.runs.len());
    for i in 0..campaign.runs.len() {
        let mine = selected.as_ref().is_none_or(|s| s.contains(&i));
        done.push(if mine {
            read_checked(out, &campaign.runs, i)?
        } else {
            None
        });
    }
    let skipped = done.iter().filter(|d| d.is_some()).count();
    let mut todo: Vec<usize> = (0..campaign.runs.len())
        .filter(|i| done[*i].is_none() && selected.as_ref().is_none_or(|s| s.contains(i)))
        .collect();
    if let Some(max) = opts.max_runs {
        todo.truncate(max);
    }

    let bar = progress_bar(opts.progress, todo.len(), "runs", skipped);
    let io_error: Mutex<Option<CampaignError>> = Mutex::new(None);
    let layout = &campaign.layout;
    let real_hw = layout.real_devices() || layout.real_star();
    let first_new = std::sync::atomic::AtomicBool::new(true);
    let stopped = |o: &Options| o.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst));
    let sail_at = |i: &usize| -> Result<RunResult, String> {
        let spec = &campaign.runs.get(*i).ok_or("no such run")?;
        if stopped(&opts) {
            return Err("not sailed: the campaign was stopped".into());
        }
        let dir = run_dir(out, &spec.id);
        let mcap = dir.join("run.mcap");
        let record = campaign.scenario.outputs.record.then_some(mcap.clone());
        if record.is_some() {
            let _ = std::fs::create_dir_all(&dir);
        }
        if real_hw && !first_new.swap(false, Ordering::SeqCst) {
            between_runs(&campaign.scenario.between_runs, &spec.id, &bar);
        }
        let mut env = sailbench_runner::RunEnv {
            processes: opts.processes.clone(),
            // For the recording's metadata only: nothing the run computes reads it.
            wall_clock_start_unix_ns: record.as_ref().and(opts.wall_clock).map(|now| now()),
            mcap: record,
            stop: opts.stop.clone(),
            ..sailbench_runner::RunEnv::default()
        };
        let loops = spec.plan.loops;
        if !layout.in_process() {
            let bar = bar.clone();
            let id = spec.id.clone();
            env.on_poll = Some(Box::new(move |p: sailbench_runner::Progress| {
                bar.set_message(format!(
                    "{id}: loop {} of {loops}, t = {:.0} s",
                    (p.loops_done + 1).min(loops),
                    p.now_ns as f64 * 1e-9
                ));
            }));
        }
        let res = match sail_one_on(spec, Some(layout), &mut env) {
            Ok((result, series)) => {
                let _ = std::fs::remove_file(dir.join("error.txt"));
                match save_run(&dir, &result, &series) {
                    Ok(()) => Ok(result),
                    Err(e) => {
                        let msg = e.to_string();
                        io_error
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .get_or_insert(e);
                        Err(msg)
                    }
                }
            }
            Err(msg) if stopped(&opts) => {
                // Stopped by the operator: reported, not kept, sailed again on a resume.
                bar.println(format!("run {}: {msg}", spec.id));
                Err(msg)
            }
            Err(msg) => {
                let _ = std::fs::create_dir_all(&dir);
                let _ = write_atomic(&dir.join("error.txt"), msg.as_bytes());
                bar.println(format!("run {} failed: {msg}", spec.id));
                Err(msg)
            }
        };
        bar.set_message(spec.id.clone());
        bar.inc(1);
        res
    };
    // Runs of a process rig share its ports, prefixes and hardware: one at a time.
    let jobs = if layout.in_process() { opts.jobs } else { 1 };
    let new = parallel_map(&todo, jobs, sail_at);
    bar.finish_and_clear();
    if let Some(e) = io_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    let mut errors = Vec::new();
    let mut sim_s = 0.0;
    let ran = new.len();
    for (&i, res) in todo.iter().zip(new) {
        sim_s += res.as_ref().map_or(0.0, |r| r.record.sim_s);
        match res {
            Ok(r) => done[i] = Some(r),
            Err(reason) => errors.push(Failure {
                id: campaign.runs.id(i).unwrap_or_default(),
                reason,
            }),
        }
    }
    errors.sort_by(|a, b| a.id.cmp(&b.id));
    let results: Vec<RunResult> = done.into_iter().flatten().collect();
    let summary = write_outputs(out, &campaign.scenario.name, &results, &errors, sweeps_wind)?;
    Ok(Outcome {
        results,
        errors,
        skipped,
        ran,
        sim_s,
        summary,
    })
}

/// The runs (campaign indices) of `shard`, after checking the directory is that shard (or
/// new), writing its `shard.json`; None for a whole campaign, in a directory that is no
/// shard. `had_campaign`: the directory held a campaign before.
fn select_shard(
    campaign: &Campaign,
    out: &Path,
    shard: Option<crate::shard::Shard>,
    had_campaign: bool,
) -> Result<Option<std::collections::HashSet<usize>>, CampaignError> {
    use crate::shard::{Assignment, ShardFile, SHARD_FILE};
    let path = out.join(SHARD_FILE);
    let found = ShardFile::read(out).map_err(|e| CampaignError::Corrupt {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let Some(shard) = shard else {
        return match found {
            Some(f) => Err(CampaignError::Shard {
                path,
                message: format!(
                    "this directory is shard {} of campaign '{}': sail it with --shard {}, or \
                     merge the shards with `campaign merge`",
                    f.shard, f.scenario, f.shard
                ),
            }),
            None => Ok(None),
        };
    };
    let assignment =
        Assignment::of(campaign, shard.count).map_err(|message| CampaignError::Shard {
            path: campaign.file.clone(),
            message: format!("--shard {shard}: {message}"),
        })?;
    let file = ShardFile {
        scenario: campaign.scenario.name.clone(),
        fingerprint: campaign.fingerprint.clone(),
        shard,
        assignment,
    };
    match found {
        Some(f) if f.fingerprint != file.fingerprint => {} // campaign.json refuses it next
        Some(f) if f.shard != shard => {
            return Err(CampaignError::Shard {
                path,
                message: format!(
                    "this directory is shard {} of the campaign, not {shard}; use --shard {} \
                     or another --out",
                    f.shard, f.shard
                ),
            })
        }
        Some(f) if f.assignment != file.assignment => {
            return Err(CampaignError::Shard {
                path,
                message: "its assignment of runs to shards differs from the one this \
                          sailbench computes (another version?); use another --out"
                    .into(),
            })
        }
        Some(_) => {}
        None if had_campaign => {
            return Err(CampaignError::Shard {
                path: out.join("campaign.json"),
                message: format!(
                    "the directory holds a whole campaign (it has no {SHARD_FILE}), not a \
                     shard; use another --out for shard {shard}"
                ),
            })
        }
        None => {
            write_json(&path, &file)?;
        }
    }
    let mine: std::collections::HashSet<&str> = file.assignment.shards[shard.index]
        .iter()
        .map(String::as_str)
        .collect();
    Ok(Some(
        campaign
            .runs
            .keys()
            .enumerate()
            .filter(|(_, k)| mine.contains(k.id.as_str()))
            .map(|(i, _)| i)
            .collect(),
    ))
}

/// Puts the boat back to its start before the run `id` on a rig with real hardware, as the
/// scenario says: the operator's Enter, then a settle time.
fn between_runs(b: &crate::format::BetweenRuns, id: &str, bar: &indicatif::ProgressBar) {
    if b.wait_for_operator {
        bar.suspend(|| {
            eprintln!("campaign: put the boat at its start for run {id}, then press Enter");
            let mut line = String::new();
            let _ = std::io::stdin().read_line(&mut line);
        });
    }
    if b.settle_s > 0.0 {
        bar.println(format!(
            "campaign: {:.0} s for the water to settle before run {id}",
            b.settle_s
        ));
        std::thread::sleep(std::time::Duration::from_secs_f64(b.settle_s));
    }
}

#[derive(Serialize)]
struct ResultRow<'a> {
    id: &'a str,
    theta_deg: f64,
    wind_m_s: f64,
    motor_duty: Option<f64>,
    motor_bound_deg: Option<f64>,
    seed: u64,
    finished: bool,
    stop: String,
    loops: usize,
    total_energy_j: f64,
    energy_per_loop_j: f64,
    tacking_energy_per_tack_j: f64,
    tacks: u32,
    tacks_per_loop: f64,
    loop_time_s: f64,
    stall_time_s: f64,
    distance_m: f64,
    left_pool: u32,
    sim_s: f64,
}

/// Writes `results.csv`, `results.json` and `summary.json`.
pub fn write_outputs(
    out: &Path,
    scenario: &str,
    results: &[RunResult],
    errors: &[Failure],
    sweeps_wind: bool,
) -> Result<Summary, CampaignError> {
    let rows: Vec<ResultRow> = results
        .iter()
        .map(|r| {
            let rec = &r.record;
            let n = rec.loops.len().max(1) as f64;
            ResultRow {
                id: &r.id,
                theta_deg: rec.theta_deg,
                wind_m_s: r.wind_m_s,
                motor_duty: r.motor_duty,
                motor_bound_deg: r.motor_bound_deg,
                seed: rec.seed,
                finished: rec.finished,
                stop: format!("{:?}", rec.stop),
                loops: rec.loops.len(),
                total_energy_j: rec.total_energy_j,
                energy_per_loop_j: rec.total_energy_j / n,
                tacking_energy_per_tack_j: rec.tacking_energy_per_tack_j,
                tacks: rec.tacks_completed,
                tacks_per_loop: rec.loops.iter().map(|l| f64::from(l.tacks)).sum::<f64>() / n,
                loop_time_s: rec.loops.iter().map(|l| l.time_s).sum::<f64>() / n,
                stall_time_s: rec.stall_time_s,
                distance_m: rec.distance_m,
                left_pool: rec.left_pool,
                sim_s: rec.sim_s,
            }
        })
        .collect();
    let corrupt = |path: PathBuf| move |message: String| CampaignError::Corrupt { path, message };
    let p = out.join("results.csv");
    write_atomic(&p, &csv_bytes(&rows).map_err(corrupt(p.clone()))?)?;
    let p = out.join("results.json");
    let json = serde_json::to_vec_pretty(results).map_err(|e| corrupt(p.clone())(e.to_string()))?;
    write_atomic(&p, &json)?;
    let summary = Summary::of(scenario, results, errors, sweeps_wind);
    let p = out.join("summary.json");
    let json =
        serde_json::to_vec_pretty(&summary).map_err(|e| corrupt(p.clone())(e.to_string()))?;
    write_atomic(&p, &json)?;
    Ok(summary)
}
