//! A campaign split into shards, one per machine or per task of a job array, and merged
//! back into the campaign a single machine would have written.
//!
//! **The assignment.** Shard `K/N` is shard `K` of `N`, numbered from 0 as
//! `SLURM_ARRAY_TASK_ID` and `JOB_COMPLETION_INDEX` are. Each run gets an expected sim
//! time ([`expected_sim_s`]); the runs, longest expected first (ties in campaign order),
//! each go to the shard with the least expected time so far (ties: fewer runs, then the
//! lower index). Within a shard the runs keep campaign order. Where every run expects
//! the same time this is round-robin: run `i` of the campaign goes to shard `i mod N`.
//! The assignment depends only on the campaign's runs, so every task computes the same one;
//! each shard writes all of it into its `shard.json`, so a merge can name the shard that
//! owed a missing run even when that shard's directory never appeared.
//!
//! **A shard directory** is a campaign directory (`campaign.json` lists every run of the
//! campaign) plus `shard.json`, holding only its own runs' `runs/<id>/`; its
//! `results.*` and `summary.json` cover its runs. It resumes like any campaign directory,
//! so a requeued task carries on where it stopped.
//!
//! **The merge** ([`merge`]) checks that every shard comes from the same campaign
//! (fingerprint, shard count and assignment), that each shard is there once, that no run
//! is missing and none doubled, then links the runs into one directory and writes
//! `campaign.json`, `results.*` and `summary.json` exactly as one machine would have.
//! [`status`] reads the same directories while the shards are still sailing.
//!
//! **Nothing a shard wrote is trusted for what the plan fixes.** Status and merge load the
//! scenario again (the file `campaign.json` names, on its rig, or the one given) and
//! require its fingerprint; each shard's `campaign.json` must be the plan's, its
//! assignment the one [`Assignment::of`] derives from the plan (recomputed, so an
//! assignment edited alike in every `shard.json` is refused too), and every record passes
//! [`crate::record_check`] against the plan's run of its id. A refused file is named with
//! the reason. The merge holds the lock of its `--out` ([`crate::lock`]).

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::campaign::{
    read_checked, read_file, run_dir, write_atomic, write_outputs, CampaignFile,
    MAX_CAMPAIGN_FILE_BYTES,
};
use crate::plan::{Campaign, RunSpec};
use crate::summary::{Failure, RunResult, Summary};

/// The most shards a campaign is split into.
pub const MAX_SHARDS: usize = 100_000;

/// The file that makes a campaign directory a shard.
pub const SHARD_FILE: &str = "shard.json";

/// The boat's speed over its course as a fraction of the mean wind speed: about 70 s per
/// loop of the paper's course (bars 9.6 m apart, theta 40, 1.3 m/s), as the campaigns sail.
const COURSE_SPEED_PER_WIND: f64 = 0.25;

/// Shard `index` of `count`, numbered from 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which shard, 0..count.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// Parses `K/N`.
    fn from_str(s: &str) -> Result<Self, String> {
        let expected = "K/N: shard K of N, numbered from 0 like SLURM_ARRAY_TASK_ID and \
                        JOB_COMPLETION_INDEX (e.g. 0/4 .. 3/4)";
        let Some((k, n)) = s.split_once('/') else {
            return Err(format!("{s:?}: expected {expected}"));
        };
        let num = |part: &str, what: &str| {
            part.trim().parse::<usize>().map_err(|_| {
                format!("{s:?}: {what} {part:?} is not a whole number; expected {expected}")
            })
        };
        let (index, count) = (num(k, "K")?, num(n, "N")?);
        if count == 0 || count > MAX_SHARDS {
            return Err(format!(
                "{s:?}: N = {count}; expected 1..={MAX_SHARDS} shards"
            ));
        }
        if index >= count {
            return Err(format!(
                "{s:?}: K = {index} is not below N = {count}; the shards of {count} are \
                 0/{count} .. {}/{count}",
                count - 1
            ));
        }
        Ok(Self { index, count })
    }
}

/// The sim time a run is expected to take, s: its loops at the course speed its wind gives
/// (the close-hauled leg up between the lower and upper bars at theta, the run back), at
/// most its time limit. Used only to balance the shards.
pub fn expected_sim_s(spec: &RunSpec) -> f64 {
    let c = &spec.setup.boat.controller.course;
    let span = (c.upper_bar_y_m - c.lower_bar_y_m).abs();
    let up = span / spec.theta_deg.to_radians().cos().max(0.05);
    let speed = spec.wind_m_s * COURSE_SPEED_PER_WIND;
    let limit = spec.plan.time_limit_s;
    if speed > 0.0 && speed.is_finite() {
        (f64::from(spec.plan.loops) * (up + span) / speed).min(limit)
    } else {
        limit
    }
}

/// Which shard sails which run.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Assignment {
    /// Per shard, its run ids in campaign order.
    pub shards: Vec<Vec<String>>,
}

impl Assignment {
    /// The runs of `campaign` split into `count` shards (see the module's documentation).
    pub fn of(campaign: &Campaign, count: usize) -> Result<Self, String> {
        let weights: Vec<(String, f64)> = campaign
            .runs
            .iter()
            .map(|r| (r.id.clone(), expected_sim_s(&r)))
            .collect();
        Self::balance(&campaign.scenario.name, &weights, count)
    }

    /// `runs` (id and expected sim time, in campaign order) split into `count` shards.
    pub fn balance(scenario: &str, runs: &[(String, f64)], count: usize) -> Result<Self, String> {
        if count == 0 || count > runs.len() {
            return Err(format!(
                "{count} shards of campaign '{scenario}', which has {} runs: expected 1..={} \
                 shards (a shard sails at least one run)",
                runs.len(),
                runs.len().max(1)
            ));
        }
        let mut order: Vec<usize> = (0..runs.len()).collect();
        order.sort_by(|a, b| runs[*b].1.total_cmp(&runs[*a].1).then(a.cmp(b)));
        let mut load = vec![0.0f64; count];
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); count];
        for i in order {
            let s = (0..count)
                .min_by(|a, b| {
                    load[*a]
                        .total_cmp(&load[*b])
                        .then(members[*a].len().cmp(&members[*b].len()))
                        .then(a.cmp(b))
                })
                .unwrap_or(0);
            load[s] += runs[i].1;
            members[s].push(i);
        }
        Ok(Self {
            shards: members
                .into_iter()
                .map(|mut m| {
                    m.sort_unstable();
                    m.into_iter().map(|i| runs[i].0.clone()).collect()
                })
                .collect(),
        })
    }

    /// The shard that owes run `id`.
    pub fn owner(&self, id: &str) -> Option<usize> {
        self.shards.iter().position(|s| s.iter().any(|r| r == id))
    }
}

/// `shard.json`: which shard a directory is and the whole assignment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardFile {
    /// Scenario name.
    pub scenario: String,
    /// The campaign's fingerprint.
    pub fingerprint: String,
    /// This shard.
    pub shard: Shard,
    /// Every shard's runs.
    pub assignment: Assignment,
}

impl ShardFile {
    /// Reads `dir/shard.json`, checking what it says against itself (never its counts).
    pub fn read(dir: &Path) -> Result<Option<Self>, ShardError> {
        let path = dir.join(SHARD_FILE);
        let text = match sailbench_params::read_text_up_to(&path, MAX_CAMPAIGN_FILE_BYTES) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(ShardError::Io { path, source }),
        };
        let f: Self = serde_json::from_str(&text).map_err(|e| ShardError::Corrupt {
            path: path.clone(),
            message: format!("not a shard file: {e}"),
        })?;
        let bad = |message: String| ShardError::Corrupt {
            path: path.clone(),
            message,
        };
        if f.shard.count == 0 || f.shard.index >= f.shard.count {
            return Err(bad(format!(
                "shard {}: expected an index below the count",
                f.shard
            )));
        }
        if f.assignment.shards.len() != f.shard.count {
            return Err(bad(format!(
                "assignment: {} lists of runs for {} shards",
                f.assignment.shards.len(),
                f.shard.count
            )));
        }
        let mut seen = BTreeMap::new();
        for (s, runs) in f.assignment.shards.iter().enumerate() {
            for id in runs {
                if let Some(first) = seen.insert(id.as_str(), s) {
                    return Err(bad(format!(
                        "assignment: run {id} is given to shard {first} and to shard {s}"
                    )));
                }
            }
        }
        Ok(Some(f))
    }
}

/// Why shards could not be read, checked or merged.
#[derive(Debug, thiserror::Error)]
pub enum ShardError {
    /// Reading or writing failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A file does not parse or contradicts itself.
    #[error("{path}: {message}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A directory given is no shard and holds none.
    #[error(
        "{path}: not a shard directory (no {SHARD_FILE}) and no shard in it (<K>/{SHARD_FILE} or \
         shards/<K>/{SHARD_FILE}); expected the --out of `campaign --shard K/N`, or a directory \
         holding such"
    )]
    NotAShard {
        /// The directory.
        path: PathBuf,
    },
    /// No directory was given.
    #[error("no shard directory given")]
    NoDirs,
    /// Two shards come from different campaigns.
    #[error(
        "{b} is {b_is}, but {a} is {a_is}: every shard must come from the same scenario and \
         files"
    )]
    Foreign {
        /// The first shard's directory.
        a: PathBuf,
        /// What it is: shard, campaign name and fingerprint.
        a_is: String,
        /// The other's directory.
        b: PathBuf,
        /// What that is.
        b_is: String,
    },
    /// Two shards of one campaign disagree on the split.
    #[error("{b}/{SHARD_FILE}: {message} than {a}/{SHARD_FILE}; every shard must be of one split")]
    Split {
        /// The first shard's directory.
        a: PathBuf,
        /// The other's.
        b: PathBuf,
        /// How they differ.
        message: String,
    },
    /// The same shard was given twice.
    #[error("shard {shard} is given twice, as {a} and as {b}: its runs would be doubled")]
    Twice {
        /// The shard.
        shard: Shard,
        /// One directory.
        a: PathBuf,
        /// The other.
        b: PathBuf,
    },
    /// A path given is no directory.
    #[error(
        "{path}: not a directory; expected the --out of `campaign --shard K/N`, or a \
         directory holding such"
    )]
    NotADirectory {
        /// The path.
        path: PathBuf,
    },
    /// The plan the shards are checked against could not be derived.
    #[error("{path}: cannot check the shards against their plan: {message}")]
    Plan {
        /// The scenario file.
        path: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
    /// A shard holds a record of a run its campaign does not have.
    #[error(
        "{dir}/runs/{id}/record.json: a record of run {id}, which is no run of this campaign \
         (no shard owes it); remove it, or give the shards of the campaign it belongs to"
    )]
    Stray {
        /// The run directory's name.
        id: String,
        /// The shard directory holding it.
        dir: PathBuf,
    },
    /// A run has a record in a shard that does not owe it.
    #[error(
        "run {id} is doubled: {dir} (shard {shard}) holds a record of it, but the assignment \
         gives it to shard {owner}"
    )]
    Doubled {
        /// The run.
        id: String,
        /// The shard directory holding it.
        dir: PathBuf,
        /// That shard.
        shard: Shard,
        /// The shard that owes it.
        owner: usize,
    },
    /// Runs are neither done nor failed.
    #[error("{} of {total} runs missing:\n{}", missing.len(), missing.iter().map(|m| format!("  {m}")).collect::<Vec<_>>().join("\n"))]
    Missing {
        /// Each missing run.
        missing: Vec<MissingRun>,
        /// Runs of the campaign.
        total: usize,
    },
    /// The merge would write into a shard.
    #[error(
        "{path}: is shard {shard}; merge into a directory of its own (e.g. the shards' parent)"
    )]
    IntoAShard {
        /// The --out directory.
        path: PathBuf,
        /// Its shard.
        shard: Shard,
    },
    /// The output directory holds another campaign.
    #[error(transparent)]
    Campaign(#[from] crate::campaign::CampaignError),
}

/// A run neither done nor failed, and the shard that owed it.
#[derive(Debug, Clone, PartialEq)]
pub struct MissingRun {
    /// Run id.
    pub id: String,
    /// The shard that owes it.
    pub shard: Shard,
    /// That shard's directory, when one was given.
    pub dir: Option<PathBuf>,
}

impl fmt::Display for MissingRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.dir {
            Some(d) => write!(
                f,
                "{}: owed by shard {} ({}), not sailed yet",
                self.id,
                self.shard,
                d.display()
            ),
            None => write!(
                f,
                "{}: owed by shard {}, whose directory is not among those given (never started?)",
                self.id, self.shard
            ),
        }
    }
}

/// One shard as found on disk.
#[derive(Debug, Clone)]
pub struct ShardState {
    /// The shard.
    pub shard: Shard,
    /// Its directory, when one was given.
    pub dir: Option<PathBuf>,
    /// Its runs (the assignment's).
    pub owed: Vec<String>,
    /// Its runs with a record.
    pub done: Vec<RunResult>,
    /// Its runs that failed (`error.txt`, no record).
    pub failed: Vec<Failure>,
    /// Its runs neither done nor failed.
    pub pending: Vec<String>,
}

/// Every shard of a campaign as found on disk.
#[derive(Debug, Clone)]
pub struct Survey {
    /// `campaign.json` of the shards (every run, campaign order).
    pub campaign: CampaignFile,
    /// The split.
    pub assignment: Assignment,
    /// Every shard, in index order (also those whose directory was not given).
    pub shards: Vec<ShardState>,
}

impl Survey {
    /// Runs neither done nor failed, each with its shard.
    pub fn missing(&self) -> Vec<MissingRun> {
        let mut m: Vec<MissingRun> = self
            .shards
            .iter()
            .flat_map(|s| {
                s.pending.iter().map(|id| MissingRun {
                    id: id.clone(),
                    shard: s.shard,
                    dir: s.dir.clone(),
                })
            })
            .collect();
        let order: BTreeMap<&str, usize> = self
            .campaign
            .runs
            .iter()
            .enumerate()
            .map(|(i, id)| (id.as_str(), i))
            .collect();
        m.sort_by_key(|r| order.get(r.id.as_str()).copied().unwrap_or(usize::MAX));
        m
    }

    /// Runs that sailed every loop, over all shards.
    pub fn done(&self) -> usize {
        self.shards.iter().map(ShardState::finished).sum()
    }

    /// Failed runs (no record, or a record that did not finish), over all shards.
    pub fn failed(&self) -> usize {
        self.shards.iter().map(|s| s.failures().len()).sum()
    }
}

impl ShardState {
    /// Its runs that sailed every loop.
    pub fn finished(&self) -> usize {
        self.done.iter().filter(|r| r.record.finished).count()
    }

    /// Its failed runs as the campaign's summary lists them: without a record, then those
    /// that did not finish.
    pub fn failures(&self) -> Vec<Failure> {
        let unfinished = Summary::of("", &self.done, &[], false).failed;
        self.failed.iter().cloned().chain(unfinished).collect()
    }
}

/// The status table: runs done, failed and pending per shard, and the failures.
impl fmt::Display for Survey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let count = self.shards.len();
        let pending: usize = self.shards.iter().map(|s| s.pending.len()).sum();
        writeln!(
            f,
            "campaign '{}' (fingerprint {}): {} runs in {count} shards: {} done, {} failed, {} \
             missing",
            self.campaign.scenario,
            self.campaign.fingerprint,
            self.campaign.runs.len(),
            self.done(),
            self.failed(),
            pending
        )?;
        writeln!(
            f,
            "{:<9} {:>5} {:>5} {:>7} {:>8}  directory",
            "shard", "runs", "done", "failed", "missing"
        )?;
        for s in &self.shards {
            writeln!(
                f,
                "{:<9} {:>5} {:>5} {:>7} {:>8}  {}",
                s.shard.to_string(),
                s.owed.len(),
                s.finished(),
                s.failures().len(),
                s.pending.len(),
                s.dir
                    .as_ref()
                    .map_or("(not found: not started?)".to_string(), |d| d
                        .display()
                        .to_string())
            )?;
        }
        for s in &self.shards {
            for e in &s.failures() {
                let first = e.reason.lines().next().unwrap_or("");
                writeln!(f, "failed: {} (shard {}): {first}", e.id, s.shard)?;
            }
        }
        Ok(())
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ShardError + '_ {
    move |source| ShardError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The shard directories `dirs` name: each is a shard (it has `shard.json`) or holds
/// shards, as `<K>/` or as `shards/<K>/`.
pub fn shard_dirs(dirs: &[PathBuf]) -> Result<Vec<PathBuf>, ShardError> {
    if dirs.is_empty() {
        return Err(ShardError::NoDirs);
    }
    let mut out = Vec::new();
    for d in dirs {
        match std::fs::metadata(d) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => return Err(ShardError::NotADirectory { path: d.clone() }),
            Err(e) => return Err(io(d)(e)),
        }
        if d.join(SHARD_FILE).exists() {
            out.push(d.clone());
            continue;
        }
        let mut found = Vec::new();
        for sub in [d.join("shards"), d.clone()] {
            match std::fs::read_dir(&sub) {
                Ok(rd) => found.extend(
                    rd.flatten()
                        .map(|e| e.path())
                        .filter(|p| p.join(SHARD_FILE).exists()),
                ),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(io(&sub)(e)),
            }
        }
        if found.is_empty() {
            return Err(ShardError::NotAShard { path: d.clone() });
        }
        found.sort();
        out.extend(found);
    }
    Ok(out)
}

fn read_campaign_file(dir: &Path) -> Result<CampaignFile, ShardError> {
    let path = dir.join("campaign.json");
    let text =
        sailbench_params::read_text_up_to(&path, MAX_CAMPAIGN_FILE_BYTES).map_err(io(&path))?;
    serde_json::from_str(&text).map_err(|e| ShardError::Corrupt {
        path,
        message: format!("not a campaign file: {e}"),
    })
}

fn read_error(dir: &Path, id: &str) -> Result<Option<String>, ShardError> {
    let path = run_dir(dir, id).join("error.txt");
    Ok(read_file(&path, sailbench_params::MAX_FILE_BYTES)?)
}

/// The plan the shards of `dir` were sailed from, derived again: the scenario `scenario`,
/// or the file its `campaign.json` (`cf`) names, on the rig it names; refused unless its
/// fingerprint is theirs.
fn load_plan(
    dir: &Path,
    cf: &CampaignFile,
    scenario: Option<&Path>,
) -> Result<Campaign, ShardError> {
    let path = scenario.map_or_else(|| PathBuf::from(&cf.file), Path::to_path_buf);
    let given = if scenario.is_some() {
        "the scenario given"
    } else {
        "the scenario campaign.json names"
    };
    let plan = Campaign::load_on(&path, cf.rig.as_deref()).map_err(|e| ShardError::Plan {
        path: path.clone(),
        message: format!(
            "{given} does not load ({e}); give the scenario file the shards sailed with \
             --scenario"
        ),
    })?;
    if plan.fingerprint != cf.fingerprint {
        return Err(ShardError::Plan {
            path,
            message: format!(
                "{given} has fingerprint {}, but the shards of {} were sailed from fingerprint \
                 {} (another scenario, a file it reads changed, or another sailbench build); \
                 give the scenario they sailed with --scenario and merge with their build",
                plan.fingerprint,
                dir.display(),
                cf.fingerprint
            ),
        });
    }
    Ok(plan)
}

/// The first field in which `found` (a shard's `campaign.json`) differs from the plan's.
fn differs_from_plan(found: &CampaignFile, plan: &CampaignFile) -> Option<&'static str> {
    if found.scenario != plan.scenario {
        Some("scenario")
    } else if found.fingerprint != plan.fingerprint {
        Some("fingerprint")
    } else if found.sweeps_wind != plan.sweeps_wind {
        Some("sweeps_wind")
    } else if found.runs != plan.runs {
        Some("runs")
    } else if found.course != plan.course {
        Some("course")
    } else if found.pool_m != plan.pool_m {
        Some("pool_m")
    } else {
        None
    }
}

/// The first run `found` gives to another shard than `plan` does: (run, found's, plan's).
fn first_reassigned(found: &Assignment, plan: &Assignment) -> Option<(String, String, String)> {
    let shard = |a: &Assignment, id: &str| a.owner(id).map_or("none".into(), |s| s.to_string());
    for (i, runs) in plan.shards.iter().enumerate() {
        for id in runs {
            let f = shard(found, id);
            if f != i.to_string() {
                return Some((id.clone(), f, i.to_string()));
            }
        }
    }
    found
        .shards
        .iter()
        .flatten()
        .find(|id| plan.owner(id).is_none())
        .map(|id| (id.clone(), shard(found, id), "none".into()))
}

/// Reads every shard of `dirs` (see [`shard_dirs`]), checks that they are of one campaign
/// and one split, each shard at most once, and that no shard holds a record of a run it
/// does not owe; then checks them against their plan, derived again from the scenario
/// `campaign.json` names (see the module's documentation). Shards not found are listed
/// with all their runs pending.
pub fn survey(dirs: &[PathBuf]) -> Result<Survey, ShardError> {
    survey_with(dirs, None)
}

/// As [`survey`], with the plan derived from `scenario` when given.
pub fn survey_with(dirs: &[PathBuf], scenario: Option<&Path>) -> Result<Survey, ShardError> {
    survey_planned(dirs, scenario, &mut None)
}

/// As [`survey_with`], deriving the plan only when `plan` holds none yet.
fn survey_planned(
    dirs: &[PathBuf],
    scenario: Option<&Path>,
    plan: &mut Option<Campaign>,
) -> Result<Survey, ShardError> {
    let dirs = shard_dirs(dirs)?;
    let mut first: Option<(PathBuf, ShardFile, CampaignFile)> = None;
    let mut found: BTreeMap<usize, PathBuf> = BTreeMap::new();
    let mut files = Vec::new();
    for d in &dirs {
        let Some(sf) = ShardFile::read(d)? else {
            return Err(ShardError::NotAShard { path: d.clone() });
        };
        let cf = read_campaign_file(d)?;
        if cf.fingerprint != sf.fingerprint {
            return Err(ShardError::Corrupt {
                path: d.join(SHARD_FILE),
                message: format!(
                    "fingerprint {} differs from campaign.json's {}",
                    sf.fingerprint, cf.fingerprint
                ),
            });
        }
        let mut listed: Vec<&String> = sf.assignment.shards.iter().flatten().collect();
        let mut runs: Vec<&String> = cf.runs.iter().collect();
        listed.sort();
        runs.sort();
        if listed != runs {
            return Err(ShardError::Corrupt {
                path: d.join(SHARD_FILE),
                message: "the assignment's runs are not those of campaign.json".into(),
            });
        }
        match &first {
            None => first = Some((d.clone(), sf.clone(), cf.clone())),
            Some((a, f0, _)) => {
                if f0.fingerprint != sf.fingerprint {
                    let is = |f: &ShardFile| {
                        format!(
                            "shard {} of campaign '{}' (fingerprint {})",
                            f.shard, f.scenario, f.fingerprint
                        )
                    };
                    return Err(ShardError::Foreign {
                        a: a.clone(),
                        a_is: is(f0),
                        b: d.clone(),
                        b_is: is(&sf),
                    });
                }
                if f0.shard.count != sf.shard.count {
                    return Err(ShardError::Split {
                        a: a.clone(),
                        b: d.clone(),
                        message: format!(
                            "it is split into {} shards, not {}",
                            sf.shard.count, f0.shard.count
                        ),
                    });
                }
                if f0.assignment != sf.assignment {
                    return Err(ShardError::Split {
                        a: a.clone(),
                        b: d.clone(),
                        message: "it assigns the runs to other shards".into(),
                    });
                }
            }
        }
        let same = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
        if let Some(prev) = found.get(&sf.shard.index) {
            return Err(ShardError::Twice {
                shard: sf.shard,
                a: prev.clone(),
                b: d.clone(),
            });
        }
        if found.values().any(|p| same(p) == same(d)) {
            return Err(ShardError::Corrupt {
                path: d.join(SHARD_FILE),
                message: "the directory is given twice".into(),
            });
        }
        found.insert(sf.shard.index, d.clone());
        files.push((d.clone(), sf, cf));
    }
    let Some((d0, f0, cf0)) = first else {
        return Err(ShardError::NoDirs);
    };
    // The plan, derived again: what every shard's files must say.
    let plan: &Campaign = match plan {
        Some(p) => p,
        None => plan.insert(load_plan(&d0, &cf0, scenario)?),
    };
    let campaign = CampaignFile::of(plan);
    let planned = Assignment::of(plan, f0.shard.count).map_err(|message| ShardError::Corrupt {
        path: d0.join(SHARD_FILE),
        message: format!("shard {}: {message}", f0.shard),
    })?;
    for (d, sf, cf) in &files {
        if let Some(field) = differs_from_plan(cf, &campaign) {
            return Err(ShardError::Corrupt {
                path: d.join("campaign.json"),
                message: format!(
                    "its {field} is not the plan's (the plan derived again from {})",
                    plan.file.display()
                ),
            });
        }
        if let Some((id, here, by_plan)) = first_reassigned(&sf.assignment, &planned) {
            return Err(ShardError::Corrupt {
                path: d.join(SHARD_FILE),
                message: format!(
                    "its assignment of runs to shards is not the one the scenario's plan \
                     derives for {} shards (run {id}: shard {here} here, shard {by_plan} by \
                     the plan, recomputed from {})",
                    sf.shard.count,
                    plan.file.display()
                ),
            });
        }
    }
    let plan_index: std::collections::HashMap<String, usize> = plan
        .runs
        .keys()
        .enumerate()
        .map(|(i, k)| (k.id, i))
        .collect();
    // A record of a run the shard does not owe: sailed twice, or copied in.
    for (d, sf, _) in &files {
        let runs = d.join("runs");
        let entries = match std::fs::read_dir(&runs) {
            Ok(rd) => rd,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(io(&runs)(e)),
        };
        let own = &sf.assignment.shards[sf.shard.index];
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if own.contains(&name) || !e.path().join("record.json").exists() {
                continue;
            }
            let Some(owner) = sf.assignment.owner(&name) else {
                return Err(ShardError::Stray {
                    id: name,
                    dir: d.clone(),
                });
            };
            return Err(ShardError::Doubled {
                owner,
                id: name,
                dir: d.clone(),
                shard: sf.shard,
            });
        }
    }
    let assignment = f0.assignment.clone();
    let count = f0.shard.count;
    let mut shards = Vec::with_capacity(count);
    for (index, owed) in assignment.shards.iter().enumerate() {
        let shard = Shard { index, count };
        let dir = found.get(&index).cloned();
        let mut st = ShardState {
            shard,
            dir: dir.clone(),
            owed: owed.clone(),
            done: Vec::new(),
            failed: Vec::new(),
            pending: Vec::new(),
        };
        for id in owed {
            let Some(d) = &dir else {
                st.pending.push(id.clone());
                continue;
            };
            let Some(&i) = plan_index.get(id) else {
                return Err(ShardError::Corrupt {
                    path: d.join(SHARD_FILE),
                    message: format!("run {id} is no run of the plan"),
                });
            };
            if let Some(r) = read_checked(d, &plan.runs, i)? {
                st.done.push(r);
            } else if let Some(reason) = read_error(d, id)? {
                st.failed.push(Failure {
                    id: id.clone(),
                    reason,
                });
            } else {
                st.pending.push(id.clone());
            }
        }
        shards.push(st);
    }
    Ok(Survey {
        campaign,
        assignment,
        shards,
    })
}

/// [`survey`] of shards that may still be sailing: what they have done so far.
pub fn status(dirs: &[PathBuf]) -> Result<Survey, ShardError> {
    survey(dirs)
}

/// As [`status`], with the plan derived from `scenario` when given.
pub fn status_with(dirs: &[PathBuf], scenario: Option<&Path>) -> Result<Survey, ShardError> {
    survey_with(dirs, scenario)
}

/// What a merge wrote.
#[derive(Debug)]
pub struct Merged {
    /// The shards merged.
    pub shards: usize,
    /// Runs with a record.
    pub results: usize,
    /// Runs that failed without a record.
    pub errors: Vec<Failure>,
    /// The summary written.
    pub summary: Summary,
}

impl Merged {
    /// `campaign merge`'s closing lines: the shards merged into `out`, then each failed run.
    pub fn text(&self, out: &Path) -> String {
        format!(
            "campaign '{}': {} shards merged, {} runs with a record, {} failed; results in {}\n{}",
            self.summary.scenario,
            self.shards,
            self.results,
            self.summary.failed.len(),
            out.display(),
            self.summary.failed_lines()
        )
    }

    /// The merge's verdict: `Err` (as [`crate::campaign::failed_runs`]) when runs failed.
    pub fn verdict(&self) -> Result<(), String> {
        if self.errors.is_empty() {
            Ok(())
        } else {
            Err(crate::campaign::failed_runs(self.errors.len()))
        }
    }
}

/// Hard-links (or, across file systems, copies) the files of run directory `src` into
/// `dst`, which is emptied first.
fn link_run(src: &Path, dst: &Path) -> Result<(), ShardError> {
    if dst.exists() {
        std::fs::remove_dir_all(dst).map_err(io(dst))?;
    }
    std::fs::create_dir_all(dst).map_err(io(dst))?;
    for e in std::fs::read_dir(src).map_err(io(src))?.flatten() {
        let from = e.path();
        if !from.is_file() || from.extension().is_some_and(|x| x == "tmp") {
            continue;
        }
        let to = dst.join(e.file_name());
        if std::fs::hard_link(&from, &to).is_err() {
            std::fs::copy(&from, &to).map_err(io(&to))?;
        }
    }
    Ok(())
}

/// Merges the shards of `dirs` (see [`shard_dirs`]) into `out`: refused unless every run
/// of the campaign is done or failed in exactly one shard of it. `out` then holds what a
/// campaign on one machine writes: `campaign.json`, `runs/<id>/` (linked), `results.*` and
/// `summary.json`, the failed runs listed in it as there.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Merged, ShardError> {
    let s = survey(dirs)?;
    merge_survey(&s, out)
}

/// As [`merge`] (with the plan derived from `scenario` when given), first waiting up to
/// `wait` for shards that are still sailing (polling every `poll`); after that, what is
/// still missing is refused as by [`merge`].
pub fn merge_when_done(
    dirs: &[PathBuf],
    out: &Path,
    scenario: Option<&Path>,
    wait: Duration,
    poll: Duration,
) -> Result<Merged, ShardError> {
    let start = Instant::now();
    let mut plan = None;
    loop {
        let last = start.elapsed() >= wait;
        match survey_planned(dirs, scenario, &mut plan) {
            Ok(s) if s.missing().is_empty() || last => return merge_survey(&s, out),
            // No shard has started yet.
            Err(ShardError::NotAShard { .. }) | Err(ShardError::Io { .. }) if !last => {}
            Err(e) => return Err(e),
            Ok(_) => {}
        }
        std::thread::sleep(poll.min(wait.saturating_sub(start.elapsed())));
    }
}

fn merge_survey(s: &Survey, out: &Path) -> Result<Merged, ShardError> {
    let missing = s.missing();
    if !missing.is_empty() {
        return Err(ShardError::Missing {
            missing,
            total: s.campaign.runs.len(),
        });
    }
    if let Some(sf) = ShardFile::read(out)? {
        return Err(ShardError::IntoAShard {
            path: out.to_path_buf(),
            shard: sf.shard,
        });
    }
    std::fs::create_dir_all(out.join("runs")).map_err(io(out))?;
    let _lock = crate::lock::DirLock::take(out).map_err(crate::campaign::CampaignError::from)?;
    let meta_path = out.join("campaign.json");
    if meta_path.exists() {
        let found = read_campaign_file(out)?;
        if found.fingerprint != s.campaign.fingerprint {
            return Err(crate::campaign::CampaignError::Foreign {
                path: meta_path,
                found_name: found.scenario,
                found: found.fingerprint,
                name: s.campaign.scenario.clone(),
                expected: s.campaign.fingerprint.clone(),
            }
            .into());
        }
    }
    let json = serde_json::to_vec_pretty(&s.campaign).map_err(|e| ShardError::Corrupt {
        path: meta_path.clone(),
        message: e.to_string(),
    })?;
    write_atomic(&meta_path, &json)?;
    let mut by_id: BTreeMap<&str, RunResult> = BTreeMap::new();
    let mut errors = Vec::new();
    for sh in &s.shards {
        let Some(dir) = &sh.dir else { continue };
        for r in &sh.done {
            link_run(&run_dir(dir, &r.id), &run_dir(out, &r.id))?;
            by_id.insert(r.id.as_str(), r.clone());
        }
        for f in &sh.failed {
            link_run(&run_dir(dir, &f.id), &run_dir(out, &f.id))?;
            errors.push(f.clone());
        }
    }
    // Campaign order, failures by id: as `campaign::run` hands them to the outputs.
    let results: Vec<RunResult> = s
        .campaign
        .runs
        .iter()
        .filter_map(|id| by_id.remove(id.as_str()))
        .collect();
    errors.sort_by(|a, b| a.id.cmp(&b.id));
    let summary = write_outputs(
        out,
        &s.campaign.scenario,
        &results,
        &errors,
        s.campaign.sweeps_wind,
    )?;
    Ok(Merged {
        shards: s.shards.len(),
        results: results.len(),
        errors,
        summary,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runs(w: &[f64]) -> Vec<(String, f64)> {
        w.iter()
            .enumerate()
            .map(|(i, w)| (format!("r{i}"), *w))
            .collect()
    }

    #[test]
    fn shard_specs_parse_or_say_what_was_expected() {
        assert_eq!("0/3".parse::<Shard>(), Ok(Shard { index: 0, count: 3 }));
        assert_eq!("2/3".parse::<Shard>(), Ok(Shard { index: 2, count: 3 }));
        for (bad, says) in [
            ("3/3", "K = 3 is not below N = 3"),
            ("x/y", "\"x\" is not a whole number"),
            ("1/0", "N = 0"),
            ("3", "expected K/N"),
            ("-1/3", "\"-1\" is not a whole number"),
            ("1/3/4", "\"3/4\" is not a whole number"),
            ("", "expected K/N"),
        ] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn equal_runs_go_round_robin_and_every_run_once() {
        let a = Assignment::balance("s", &runs(&[1.0; 7]), 3).unwrap();
        assert_eq!(
            a.shards,
            vec![vec!["r0", "r3", "r6"], vec!["r1", "r4"], vec!["r2", "r5"]]
        );
        assert_eq!(a.owner("r4"), Some(1));
        assert_eq!(a.owner("nope"), None);
    }

    #[test]
    fn unequal_runs_are_balanced_by_expected_time() {
        // One long run and six short ones: the long run's shard gets fewer of the others.
        let a = Assignment::balance("s", &runs(&[6.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]), 2).unwrap();
        assert_eq!(a.shards[0], vec!["r0"]);
        assert_eq!(a.shards[1].len(), 6);
        let a = Assignment::balance("s", &runs(&[5.0, 4.0, 3.0, 3.0, 2.0, 2.0, 1.0]), 3).unwrap();
        let w = [5.0, 4.0, 3.0, 3.0, 2.0, 2.0, 1.0];
        let loads: Vec<f64> = a
            .shards
            .iter()
            .map(|s| {
                s.iter()
                    .map(|id| w[id[1..].parse::<usize>().unwrap()])
                    .sum()
            })
            .collect();
        let (lo, hi) = loads
            .iter()
            .fold((f64::MAX, 0.0f64), |(l, h), x| (l.min(*x), h.max(*x)));
        assert!(hi - lo <= 1.0, "{loads:?}");
    }

    #[test]
    fn more_shards_than_runs_is_refused() {
        let e = Assignment::balance("small", &runs(&[1.0; 4]), 5).unwrap_err();
        assert!(
            e.contains("5 shards") && e.contains("4 runs") && e.contains("1..=4"),
            "{e}"
        );
        assert!(Assignment::balance("small", &runs(&[1.0; 4]), 0).is_err());
    }

    #[test]
    fn a_shard_file_that_contradicts_itself_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let f = ShardFile {
            scenario: "s".into(),
            fingerprint: "f".into(),
            shard: Shard { index: 1, count: 2 },
            assignment: Assignment {
                shards: vec![vec!["a".into()], vec!["b".into()]],
            },
        };
        let write = |f: &ShardFile| {
            std::fs::write(tmp.path().join(SHARD_FILE), serde_json::to_vec(f).unwrap()).unwrap()
        };
        write(&f);
        assert_eq!(ShardFile::read(tmp.path()).unwrap(), Some(f.clone()));
        let mut g = f.clone();
        g.shard.count = 3;
        write(&g);
        let e = ShardFile::read(tmp.path()).unwrap_err().to_string();
        assert!(e.contains("2 lists of runs for 3 shards"), "{e}");
        let mut g = f.clone();
        g.assignment.shards[1] = vec!["a".into()];
        write(&g);
        let e = ShardFile::read(tmp.path()).unwrap_err().to_string();
        assert!(
            e.contains("run a is given to shard 0 and to shard 1"),
            "{e}"
        );
        let mut g = f;
        g.shard.index = 2;
        write(&g);
        assert!(ShardFile::read(tmp.path()).is_err());
    }
}
