//! `sailbench explore`: a search anyone can rerun. A ranges file names values of the run
//! setup (boat and pool physics, controller, course bars, electrical powers) by a dotted key,
//! each with a `[lo, hi]` inside its frozen plausible range (`scenarios/ranges/plausible.toml`)
//! and a scale; every draw is generated up front from the seed, and each draw sails the
//! scenario's whole sweep (every θ and repetition). `draws.csv` holds every drawn value,
//! `results.csv` per draw the energies, both tack counts, beat ends, wall contacts,
//! unfinished runs, stall and stop figures per θ and the cheapest θ. The directory resumes
//! like a campaign's: a manifest written first names the inputs, a rerun sails only the
//! draws not yet in `results.csv`, and a directory made from other inputs is refused.
//!
//! Keys: `boat.<section>.<key>` (the boat file), `pool.<section>.<key>` (the pool file),
//! `controller.<section>.<key>`, `electrical.<section>.<key>`: the key as its file writes it.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sha2::Digest as _;

use crate::study::StudyError;
use sailbench_control::{ForceMap, SailChooser};
use sailbench_params::{ParamsError, ParamsFile as _};
use sailbench_scenarios::campaign::{parallel_map, read_file, sail_one, write_atomic};
use sailbench_scenarios::plan::{Campaign, RunSpec};
use sailbench_scenarios::summary::{theta_key, Failure, RunResult, Summary};

/// The most bytes a ranges, plausible, manifest or result file of an explore directory may
/// hold: a result row is well under 1 kB, so this is millions of draws.
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// The most draws one request may ask for: at a few seconds of CPU per run and a sweep of
/// tens of runs per draw, 100 000 draws are already months of CPU; more is a typo.
pub const MAX_DRAWS: usize = 100_000;

/// How a value is drawn between `lo` and `hi`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// Uniform in the value.
    Uniform,
    /// Uniform in the logarithm of the value (`lo` > 0).
    Log,
}

/// One value a ranges file draws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// Dotted key (see the module's documentation).
    pub key: String,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// How it is drawn.
    pub scale: Scale,
}

/// A ranges file: `[[draw]]` tables, drawn in file order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangesFile {
    /// What the family is.
    #[serde(default)]
    pub description: String,
    /// The values drawn.
    pub draw: Vec<Range>,
}

/// One value's plausible range, as the frozen plausible file gives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plausible {
    /// Dotted key.
    pub key: String,
    /// Lower bound, inclusive.
    pub lo: f64,
    /// Upper bound, inclusive.
    pub hi: f64,
    /// Unit.
    pub unit: String,
    /// Where the range comes from.
    pub source: String,
    /// What the value is.
    #[serde(default)]
    pub note: String,
}

/// The frozen plausible-ranges file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlausibleFile {
    /// Every value a ranges file may draw.
    pub value: Vec<Plausible>,
}

fn invalid(file: &Path, key: &str, value: impl std::fmt::Display, expected: &str) -> ParamsError {
    ParamsError::Invalid {
        file: file.display().to_string(),
        key: key.to_owned(),
        value: value.to_string(),
        expected: expected.to_owned(),
    }
}

fn read_text(path: &Path) -> Result<String, StudyError> {
    read_file(path, MAX_FILE_BYTES)?
        .ok_or_else(|| StudyError::Input(format!("{}: no such file", path.display())))
}

/// `key` as a setup path: (file, path inside it); None for another first part.
fn split_key(key: &str) -> Option<(&str, &str)> {
    key.split_once('.').filter(|(f, rest)| {
        matches!(*f, "boat" | "pool" | "controller" | "electrical") && !rest.is_empty()
    })
}

/// Sets `path` (dotted) of `x` to `value` through its serde form (the names are those of its
/// file), then reads it back.
fn set_in<T: Serialize + DeserializeOwned>(
    x: &mut T,
    path: &str,
    value: f64,
) -> Result<(), String> {
    let mut v = serde_json::to_value(&*x).map_err(|e| e.to_string())?;
    let mut slot = &mut v;
    for part in path.split('.') {
        slot = slot
            .get_mut(part)
            .ok_or_else(|| format!("the setup has no key {part:?}"))?;
    }
    if !slot.is_number() {
        return Err("the setup's value there is not a number".into());
    }
    *slot = serde_json::json!(value);
    *x = serde_json::from_value(v).map_err(|e| e.to_string())?;
    Ok(())
}

/// Sets one drawn value in a run.
fn apply(spec: &mut RunSpec, key: &str, value: f64) -> Result<(), String> {
    let (file, path) = split_key(key).ok_or_else(|| {
        format!("{key}: expected boat., pool., controller. or electrical. and a key")
    })?;
    let s = &mut spec.setup;
    match file {
        "boat" => set_in(&mut s.physics.boat, path, value),
        "pool" => {
            set_in(&mut s.physics.env, path, value)?;
            spec.wind_m_s = s.physics.env.wind.mean_speed_m_s;
            Ok(())
        }
        "controller" => {
            set_in(&mut s.boat.controller, path, value)?;
            spec.motor_duty = s.boat.controller.motor.assist_duty;
            spec.motor_bound_deg = s.boat.controller.motor.bound_deg;
            Ok(())
        }
        _ => set_in(&mut s.electrical, path, value),
    }
}

/// The checks a run's setup gets when it is read from files, on a run with drawn values.
fn validate(spec: &RunSpec, label: &str) -> Result<(), String> {
    let s = &spec.setup;
    s.physics.validate().map_err(|e| e.to_string())?;
    s.boat
        .controller
        .validate(label)
        .map_err(|e| e.to_string())?;
    s.electrical.validate(label).map_err(|e| e.to_string())?;
    sailbench_rigs::check_wind_agrees(&s.physics, label, &s.boat.controller, label)
        .map_err(|e| e.to_string())
}

/// The keys the scenario sets in every run itself, so that a drawn value would be overwritten
/// or would overwrite its sweep: (key, why).
fn swept_keys(campaign: &Campaign) -> Vec<(&'static str, &'static str)> {
    let r = &campaign.scenario.runs;
    let mut v = vec![(
        "controller.course.theta_deg",
        "the scenario sweeps it (runs.theta_deg)",
    )];
    if r.wind_speed_m_s.is_some() {
        v.push((
            "pool.wind.mean_speed_m_s",
            "the scenario sweeps it (runs.wind_speed_m_s)",
        ));
    }
    if r.motor_duty.is_some() {
        v.push((
            "controller.motor.assist_duty",
            "the scenario sweeps it (runs.motor_duty)",
        ));
    }
    if r.motor_bound_deg.is_some() {
        v.push((
            "controller.motor.bound_deg",
            "the scenario sweeps it (runs.motor_bound_deg)",
        ));
    }
    v
}

/// Reads a ranges file and checks every range against the plausible file and the scenario,
/// before anything is sailed. Each error names the file, the key and the value.
pub fn load_ranges(
    path: &Path,
    plausible_path: &Path,
    campaign: &Campaign,
) -> Result<(RangesFile, PlausibleFile), StudyError> {
    let plausible: PlausibleFile = sailbench_params::parse(
        &read_text(plausible_path)?,
        &plausible_path.display().to_string(),
    )?;
    let text = read_text(path)?;
    let ranges: RangesFile = sailbench_params::parse(&text, &path.display().to_string())?;
    check_ranges(&ranges, path, &plausible, plausible_path, campaign)?;
    Ok((ranges, plausible))
}

/// The checks of [`load_ranges`] on parsed files.
pub fn check_ranges(
    ranges: &RangesFile,
    path: &Path,
    plausible: &PlausibleFile,
    plausible_path: &Path,
    campaign: &Campaign,
) -> Result<(), ParamsError> {
    if ranges.draw.is_empty() {
        return Err(invalid(path, "draw", "none", "at least one [[draw]] table"));
    }
    let probe = campaign
        .runs
        .get(0)
        .ok_or_else(|| invalid(&campaign.file, "runs", "none", "at least one run"))?;
    let swept = swept_keys(campaign);
    let mut seen = BTreeSet::new();
    for (i, r) in ranges.draw.iter().enumerate() {
        let at = format!("draw[{i}] ({})", r.key);
        let range = format!("[{}, {}]", r.lo, r.hi);
        if !seen.insert(r.key.as_str()) {
            return Err(invalid(path, &at, &r.key, "a key drawn once"));
        }
        if !(r.lo.is_finite() && r.hi.is_finite()) {
            return Err(invalid(path, &at, &range, "finite lo and hi"));
        }
        if r.lo >= r.hi {
            return Err(invalid(
                path,
                &at,
                &range,
                "lo < hi (a range, not empty or inverted)",
            ));
        }
        if r.scale == Scale::Log && r.lo <= 0.0 {
            return Err(invalid(path, &at, &range, "lo > 0 on scale \"log\""));
        }
        let Some(p) = plausible.value.iter().find(|p| p.key == r.key) else {
            return Err(invalid(
                path,
                &at,
                &r.key,
                &format!(
                    "a key of {} (boat.<section>.<key>, pool.<section>.<key>, \
                     controller.<section>.<key> or electrical.<section>.<key>)",
                    plausible_path.display()
                ),
            ));
        };
        if let Some((_, why)) = swept.iter().find(|(k, _)| *k == r.key) {
            return Err(invalid(
                path,
                &at,
                &r.key,
                &format!(
                    "a key the scenario does not set itself ({} sets it in every run: {why})",
                    campaign.file.display()
                ),
            ));
        }
        let mut trial = probe.clone();
        if let Err(e) = apply(&mut trial, &r.key, r.lo) {
            return Err(invalid(
                path,
                &at,
                &r.key,
                &format!("a key the scenario {} reads ({e})", campaign.file.display()),
            ));
        }
        if r.lo < p.lo || r.hi > p.hi {
            return Err(invalid(
                path,
                &at,
                &range,
                &format!(
                    "a range inside the plausible [{}, {}] {} of {} ({})",
                    p.lo,
                    p.hi,
                    p.unit,
                    plausible_path.display(),
                    p.source
                ),
            ));
        }
    }
    Ok(())
}

/// The first `n` draws of `seed`: per draw one value per range, in file order. Draw `i` is the
/// same whatever `n` (every draw takes one number per range from one stream), so a longer
/// search extends a shorter one.
pub fn draws(ranges: &RangesFile, seed: u64, n: usize) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            ranges
                .draw
                .iter()
                .map(|r| {
                    // 53 random bits: uniform in [0, 1).
                    let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                    match r.scale {
                        Scale::Uniform => r.lo + u * (r.hi - r.lo),
                        Scale::Log => (r.lo.ln() + u * (r.hi.ln() - r.lo.ln())).exp(),
                    }
                })
                .collect()
        })
        .collect()
}

/// What a result directory was made from; a rerun with other inputs is refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The ranges file, as given.
    pub ranges_file: String,
    /// SHA-256 of its contents.
    pub ranges_sha256: String,
    /// SHA-256 of the plausible file's contents.
    pub plausible_sha256: String,
    /// The scenario, as given.
    pub scenario_file: String,
    /// The campaign's fingerprint (the scenario and every file it reads, the values every run
    /// reads and the program's build).
    pub scenario_fingerprint: String,
    /// The program's version and build id.
    pub build: String,
    /// The seed of the draws.
    pub seed: u64,
    /// The most draws asked for so far (draw `i` does not depend on it).
    pub draws: usize,
    /// The scenario's angles, ascending.
    pub theta_deg: Vec<f64>,
    /// The keys drawn, in order.
    pub keys: Vec<String>,
}

impl Manifest {
    /// The first input that differs from `other`'s, in words.
    fn mismatch(&self, other: &Manifest) -> Option<String> {
        // The build first: the scenario's fingerprint holds it too.
        let pairs = [
            ("build", &self.build, &other.build),
            (
                "ranges file contents (SHA-256)",
                &self.ranges_sha256,
                &other.ranges_sha256,
            ),
            (
                "plausible file contents (SHA-256)",
                &self.plausible_sha256,
                &other.plausible_sha256,
            ),
            (
                "scenario fingerprint",
                &self.scenario_fingerprint,
                &other.scenario_fingerprint,
            ),
        ];
        if let Some((what, a, b)) = pairs.iter().find(|(_, a, b)| a != b) {
            return Some(format!("{what}: {a} there, {b} now"));
        }
        (self.seed != other.seed).then(|| format!("seed: {} there, {} now", self.seed, other.seed))
    }
}

fn sha256(text: &str) -> String {
    sha2::Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// `sailbench explore`'s request.
#[derive(Debug, Clone)]
pub struct Request {
    /// The scenario whose sweep every draw sails.
    pub scenario: PathBuf,
    /// The ranges file.
    pub ranges: PathBuf,
    /// The frozen plausible ranges.
    pub plausible: PathBuf,
    /// Draws.
    pub draws: usize,
    /// Seed of the draws.
    pub seed: u64,
    /// The result directory.
    pub out: PathBuf,
    /// Runs at once.
    pub jobs: usize,
    /// A progress bar on stderr.
    pub progress: bool,
}

/// What a search did.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Draws found in `results.csv` and kept.
    pub kept: usize,
    /// Draws sailed now.
    pub sailed: usize,
    /// Draws in `results.csv` now.
    pub total: usize,
}

/// A float as the result files write it: fixed decimals, so reruns are byte-identical.
fn fixed(x: f64, digits: usize) -> String {
    format!("{x:.digits$}")
}

/// The columns of `results.csv` for these angles.
fn header(thetas: &[f64]) -> Vec<String> {
    let mut h = vec!["draw".to_owned()];
    for t in thetas {
        let k = theta_key(*t);
        for c in [
            "energy_per_loop_j",
            "tacks_mode",
            "switches_mode",
            "beat_end_right",
            "beat_end_loops",
            "wall_contacts",
            "unfinished",
            "stall_s",
            "stop_events_per_loop",
        ] {
            h.push(format!("t{k}_{c}"));
        }
    }
    h.push("argmin_deg".into());
    if let [a, b, ..] = thetas {
        h.push(format!("e{}_minus_e{}_j", theta_key(*a), theta_key(*b)));
    }
    h
}

/// One draw's row of `results.csv` from its runs' results (`errors`: runs with no record).
fn row(draw: usize, thetas: &[f64], results: &[RunResult], errors: &[Failure]) -> Vec<String> {
    let s = Summary::of("explore", results, &[], false);
    let mut cells = vec![draw.to_string()];
    let mut energies = Vec::new();
    for t in thetas {
        let k = theta_key(*t);
        let failed = errors
            .iter()
            .filter(|f| f.id.starts_with(&format!("theta{k}_")))
            .count();
        match s.by_theta.get(&k) {
            Some(th) => {
                let e = th.energy_per_loop_j;
                let energy = if e.n > 0 {
                    energies.push((*t, e.mean));
                    fixed(e.mean, 4)
                } else {
                    String::new()
                };
                cells.extend([
                    energy,
                    th.tacks_per_loop_mode.to_string(),
                    th.theta_switches_per_loop_mode.to_string(),
                    th.beat_end_right.to_string(),
                    th.beat_end_loops.to_string(),
                    th.left_pool.to_string(),
                    (th.runs - th.finished + failed).to_string(),
                    fixed(th.stall_time_s.mean, 3),
                    fixed(th.stop_events_per_loop.mean, 4),
                ]);
            }
            None => {
                cells.extend(std::iter::repeat_n(String::new(), 6));
                cells.push(failed.to_string());
                cells.extend([String::new(), String::new()]);
            }
        }
    }
    cells.push(crate::fidelity::argmin(&energies).map_or(String::new(), theta_key));
    if let [a, b, ..] = thetas {
        let e = |t: f64| energies.iter().find(|p| p.0 == t).map(|p| p.1);
        cells.push(match (e(*a), e(*b)) {
            (Some(x), Some(y)) => fixed(x - y, 4),
            _ => String::new(),
        });
    }
    cells
}

/// The rows of an existing `results.csv` (draw index, cells). A last row cut short by an
/// interruption is dropped; any other bad row, a foreign header or a draw index twice or out
/// of range is an error naming the file and line.
fn read_results(
    path: &Path,
    header: &[String],
    max_draw: usize,
) -> Result<BTreeMap<usize, Vec<String>>, StudyError> {
    let Some(text) = read_file(path, MAX_FILE_BYTES)? else {
        return Ok(BTreeMap::new());
    };
    let file = path.display();
    let bad = |line: usize, m: String| StudyError::Input(format!("{file}: line {line}: {m}"));
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(text.as_bytes());
    let got: Vec<String> = r
        .headers()
        .map_err(|e| bad(1, e.to_string()))?
        .iter()
        .map(str::to_owned)
        .collect();
    if got != header {
        return Err(bad(
            1,
            format!(
                "the columns are not those of this search (expected {})",
                header.join(",")
            ),
        ));
    }
    let records: Vec<_> = r.records().collect();
    let last = records.len();
    let mut rows = BTreeMap::new();
    for (i, rec) in records.into_iter().enumerate() {
        let line = i + 2;
        // A last row without its line end was cut short by an interruption: it is sailed
        // again.
        if i + 1 == last && !text.ends_with('\n') {
            break;
        }
        let rec = match rec {
            Ok(rec) if rec.len() == header.len() => rec,
            Ok(rec) => {
                return Err(bad(
                    line,
                    format!("{} fields, expected {}", rec.len(), header.len()),
                ))
            }
            Err(e) => return Err(bad(line, e.to_string())),
        };
        let d: usize = rec[0]
            .parse()
            .map_err(|_| bad(line, format!("draw {:?}: expected a draw index", &rec[0])))?;
        if d >= max_draw {
            return Err(bad(
                line,
                format!("draw {d}: expected an index below the manifest's {max_draw} draws"),
            ));
        }
        if rows
            .insert(d, rec.iter().map(str::to_owned).collect())
            .is_some()
        {
            return Err(bad(line, format!("draw {d} a second time")));
        }
    }
    Ok(rows)
}

/// A header and rows as CSV.
fn csv_text(header: &[String], rows: impl Iterator<Item = Vec<String>>) -> Result<Vec<u8>, String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in std::iter::once(header.to_vec()).chain(rows) {
        w.write_record(&r).map_err(|e| e.to_string())?;
    }
    w.into_inner().map_err(|e| e.to_string())
}

/// `sailbench explore`: checks the request and the ranges, writes the manifest and
/// `draws.csv`, sails every draw not yet in `results.csv` (appending each as it finishes)
/// and leaves `results.csv` in draw order.
pub fn run(req: &Request) -> Result<Outcome, StudyError> {
    let input = StudyError::Input;
    if req.draws == 0 || req.draws > MAX_DRAWS {
        return Err(input(format!(
            "--draws {}: expected 1 to {MAX_DRAWS}",
            req.draws
        )));
    }
    let campaign = Campaign::load(&req.scenario)?;
    let (ranges, _) = load_ranges(&req.ranges, &req.plausible, &campaign)?;
    let mut thetas = campaign.scenario.runs.theta_deg.clone();
    thetas.sort_by(f64::total_cmp);
    thetas.dedup();
    let mut manifest = Manifest {
        ranges_file: req.ranges.display().to_string(),
        ranges_sha256: sha256(&read_text(&req.ranges)?),
        plausible_sha256: sha256(&read_text(&req.plausible)?),
        scenario_file: req.scenario.display().to_string(),
        scenario_fingerprint: campaign.fingerprint.clone(),
        build: sailbench_scenarios::build::id().to_owned(),
        seed: req.seed,
        draws: req.draws,
        theta_deg: thetas.clone(),
        keys: ranges.draw.iter().map(|r| r.key.clone()).collect(),
    };
    std::fs::create_dir_all(&req.out).map_err(|e| {
        input(format!(
            "{}: cannot create the directory: {e}",
            req.out.display()
        ))
    })?;
    let manifest_path = req.out.join("manifest.json");
    if let Some(text) = read_file(&manifest_path, MAX_FILE_BYTES)? {
        let old: Manifest = serde_json::from_str(&text).map_err(|e| {
            input(format!(
                "{}: not an explore manifest: {e}",
                manifest_path.display()
            ))
        })?;
        if let Some(m) = old.mismatch(&manifest) {
            return Err(input(format!(
                "{}: made by another search ({m}); refusing to mix its results: use another --out",
                req.out.display()
            )));
        }
        manifest.draws = manifest.draws.max(old.draws);
    }
    let json = serde_json::to_vec_pretty(&manifest).map_err(|e| input(e.to_string()))?;
    write_atomic(&manifest_path, &json)?;

    // Every draw up front, each checked on every run of the sweep before anything is sailed.
    let all = draws(&ranges, req.seed, manifest.draws);
    let base: Vec<RunSpec> = campaign
        .runs
        .iter()
        .map(|mut r| {
            r.plan.report.series_every_steps = None;
            r
        })
        .collect();
    let regenerate_map = campaign.scenario.boat.force_map.is_none()
        && ranges
            .draw
            .iter()
            .any(|r| r.key.starts_with("boat.") || r.key.starts_with("pool."));
    let label = req.ranges.display().to_string();
    let check_draw = |values: &[f64]| -> Result<(), String> {
        for spec in &base {
            let mut spec = spec.clone();
            for (r, v) in ranges.draw.iter().zip(values) {
                apply(&mut spec, &r.key, *v)?;
            }
            validate(&spec, &label)?;
        }
        Ok(())
    };
    for (i, values) in all.iter().enumerate() {
        check_draw(values).map_err(|e| {
            input(format!(
                "{}: draw {i} ({}) gives an invalid setup: {e}",
                req.ranges.display(),
                ranges
                    .draw
                    .iter()
                    .zip(values)
                    .map(|(r, v)| format!("{} = {v}", r.key))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
    }
    let mut draws_header = vec!["draw".to_owned()];
    draws_header.extend(manifest.keys.iter().cloned());
    let draws_csv = csv_text(
        &draws_header,
        all.iter().enumerate().map(|(i, v)| {
            std::iter::once(i.to_string())
                .chain(v.iter().map(|x| x.to_string()))
                .collect()
        }),
    )
    .map_err(input)?;
    write_atomic(&req.out.join("draws.csv"), &draws_csv)?;

    let header = header(&thetas);
    let results_path = req.out.join("results.csv");
    let kept = read_results(&results_path, &header, manifest.draws)?;
    // The kept rows, in order, as the file to append to.
    let text = csv_text(&header, kept.values().cloned()).map_err(input)?;
    write_atomic(&results_path, &text)?;
    let todo: Vec<usize> = (0..req.draws).filter(|d| !kept.contains_key(d)).collect();

    let bar =
        sailbench_scenarios::campaign::progress_bar(req.progress, todo.len(), "draws", kept.len());
    let file = std::fs::OpenOptions::new()
        .append(true)
        .open(&results_path)
        .map_err(|e| input(format!("{}: {e}", results_path.display())))?;
    let writer = Mutex::new(file);
    // Each draw's runs are sailed in parallel with the next draws' (one list of runs), and a
    // draw's row is appended when its last run finishes.
    let per_draw = base.len();
    struct Pending {
        results: Vec<RunResult>,
        errors: Vec<Failure>,
        left: usize,
    }
    let pending: Mutex<BTreeMap<usize, Pending>> = Mutex::new(BTreeMap::new());
    let maps: Mutex<BTreeMap<usize, std::sync::Arc<SailChooser>>> = Mutex::new(BTreeMap::new());
    let failure: Mutex<Option<String>> = Mutex::new(None);
    let items: Vec<(usize, usize)> = todo
        .iter()
        .flat_map(|d| (0..per_draw).map(move |j| (*d, j)))
        .collect();
    parallel_map(&items, req.jobs, |&(d, j)| {
        if failure.lock().unwrap_or_else(|p| p.into_inner()).is_some() {
            return;
        }
        let sailed = (|| -> Result<Result<RunResult, Failure>, String> {
            let mut spec = base[j].clone();
            for (r, v) in ranges.draw.iter().zip(&all[d]) {
                apply(&mut spec, &r.key, *v)?;
            }
            if regenerate_map {
                let map = {
                    let m = maps.lock().unwrap_or_else(|p| p.into_inner());
                    m.get(&d).cloned()
                };
                let map = match map {
                    Some(m) => m,
                    None => {
                        let csv = sailbench_physics::force_map::generate(&spec.setup.physics)
                            .to_csv("generated from the draw's physics");
                        let m = std::sync::Arc::new(SailChooser::new(
                            ForceMap::from_csv_str(&csv, "generated force map")
                                .map_err(|e| e.to_string())?,
                        ));
                        maps.lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .insert(d, m.clone());
                        m
                    }
                };
                spec.setup.boat.sail = (*map).clone();
            }
            Ok(sail_one(&spec).map(|r| r.0).map_err(|reason| Failure {
                id: spec.id.clone(),
                reason,
            }))
        })();
        let done = {
            let mut p = pending.lock().unwrap_or_else(|p| p.into_inner());
            let entry = p.entry(d).or_insert_with(|| Pending {
                results: Vec::new(),
                errors: Vec::new(),
                left: per_draw,
            });
            match sailed {
                Ok(Ok(r)) => entry.results.push(r),
                Ok(Err(f)) => entry.errors.push(f),
                Err(e) => {
                    *failure.lock().unwrap_or_else(|p| p.into_inner()) =
                        Some(format!("draw {d}: {e}"));
                    return;
                }
            }
            entry.left -= 1;
            if entry.left == 0 {
                p.remove(&d)
            } else {
                None
            }
        };
        let Some(mut done) = done else { return };
        maps.lock().unwrap_or_else(|p| p.into_inner()).remove(&d);
        // The runs in campaign order, whatever order they finished in.
        done.results.sort_by(|a, b| a.id.cmp(&b.id));
        for f in &done.errors {
            bar.println(format!("draw {d}: run {} failed: {}", f.id, f.reason));
        }
        let cells = row(d, &thetas, &done.results, &done.errors);
        let written = csv_text(&cells, std::iter::empty()).and_then(|line| {
            let mut f = writer.lock().unwrap_or_else(|p| p.into_inner());
            f.write_all(&line)
                .and_then(|()| f.flush())
                .map_err(|e| format!("{}: {e}", results_path.display()))
        });
        if let Err(e) = written {
            *failure.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
        }
        bar.inc(1);
    });
    bar.finish_and_clear();
    if let Some(e) = failure.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(input(e));
    }
    let rows = read_results(&results_path, &header, manifest.draws)?;
    let text = csv_text(&header, rows.values().cloned()).map_err(input)?;
    write_atomic(&results_path, &text)?;
    Ok(Outcome {
        kept: kept.len(),
        sailed: todo.len(),
        total: rows.len(),
    })
}

/// What `sailbench explore summarize` reads of a result directory.
#[derive(Debug, Clone, PartialEq)]
pub struct Tally {
    /// The manifest.
    pub manifest: Manifest,
    /// Draws in `results.csv`.
    pub draws: usize,
    /// Per angle: draws whose cheapest angle it is.
    pub argmin: Vec<(f64, usize)>,
    /// Draws with no cheapest angle (no angle finished a loop).
    pub no_argmin: usize,
    /// As `argmin`, over the draws whose runs all finished (none cut by the time limit or a
    /// stall): the cheapest angle of boats that sailed the whole course at every angle.
    pub argmin_finished: Vec<(f64, usize)>,
    /// Those draws.
    pub finished: usize,
    /// The column of the energy difference and its values, ascending.
    pub difference: Option<(String, Vec<f64>)>,
    /// Draws whose modal tacks per loop (turns, the beam-reach turn included) at every angle
    /// of the reference equal the reference's.
    pub paper_turns: usize,
    /// As `paper_turns`, counting ±θ switches only.
    pub paper_switches: usize,
    /// The reference's cheapest angle, if it has energies.
    pub reference_best: Option<f64>,
    /// Draws with the reference's tack counts (turns) whose cheapest angle is the reference's.
    pub paper_turns_and_best: usize,
    /// As `paper_turns_and_best`, counting ±θ switches only.
    pub paper_switches_and_best: usize,
    /// Draws with an unfinished run at any angle.
    pub unfinished: usize,
    /// Draws with a wall contact at any angle.
    pub wall_contacts: usize,
}

/// Reads `DIR/manifest.json` and `DIR/results.csv`; the reference's tack counts are only
/// compared with.
pub fn tally(dir: &Path, reference: &crate::report::Reference) -> Result<Tally, StudyError> {
    let input = StudyError::Input;
    let manifest_path = dir.join("manifest.json");
    let manifest: Manifest = serde_json::from_str(&read_text(&manifest_path)?).map_err(|e| {
        input(format!(
            "{}: not an explore manifest: {e}",
            manifest_path.display()
        ))
    })?;
    let header = header(&manifest.theta_deg);
    let path = dir.join("results.csv");
    let rows = read_results(&path, &header, manifest.draws)?;
    let col = |name: &str| header.iter().position(|h| h == name);
    let num = |row: &[String], name: &str, d: usize| -> Result<Option<f64>, StudyError> {
        let Some(c) = col(name) else { return Ok(None) };
        let cell = row.get(c).map_or("", String::as_str);
        if cell.is_empty() {
            return Ok(None);
        }
        cell.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .map(Some)
            .ok_or_else(|| {
                input(format!(
                    "{}: draw {d}: column {name} = {cell:?}: expected a finite number",
                    path.display()
                ))
            })
    };
    let thetas = &manifest.theta_deg;
    let mut argmin: Vec<(f64, usize)> = thetas.iter().map(|t| (*t, 0)).collect();
    let mut argmin_finished = argmin.clone();
    let mut finished = 0;
    let diff_col = header.last().filter(|h| h.contains("_minus_")).cloned();
    let mut diffs = Vec::new();
    let (mut no_argmin, mut turns, mut switches, mut unfinished, mut walls) = (0, 0, 0, 0, 0);
    let (mut turns_best, mut switches_best) = (0, 0);
    let best = crate::fidelity::table_best(reference);
    let paper: Vec<(f64, f64)> = reference
        .heading_angle_deg
        .iter()
        .copied()
        .zip(reference.tacks_per_loop.iter().copied())
        .filter(|(t, _)| thetas.contains(t))
        .collect();
    for (d, row) in &rows {
        let cheapest = num(row, "argmin_deg", *d)?;
        match cheapest {
            Some(a) => match argmin.iter_mut().find(|p| p.0 == a) {
                Some(p) => p.1 += 1,
                None => {
                    return Err(input(format!(
                        "{}: draw {d}: argmin_deg {a}: expected one of the manifest's angles",
                        path.display()
                    )))
                }
            },
            None => no_argmin += 1,
        }
        if let Some(c) = &diff_col {
            if let Some(v) = num(row, c, *d)? {
                diffs.push(v);
            }
        }
        let matches = |what: &str| -> Result<bool, StudyError> {
            for (t, n) in &paper {
                let got = num(row, &format!("t{}_{what}", theta_key(*t)), *d)?;
                if got != Some(*n) {
                    return Ok(false);
                }
            }
            Ok(!paper.is_empty())
        };
        let (t, w) = (matches("tacks_mode")?, matches("switches_mode")?);
        let at_best = best.is_some() && cheapest == best;
        turns += usize::from(t);
        switches += usize::from(w);
        turns_best += usize::from(t && at_best);
        switches_best += usize::from(w && at_best);
        let any = |what: &str| -> Result<bool, StudyError> {
            for t in thetas {
                if num(row, &format!("t{}_{what}", theta_key(*t)), *d)?.unwrap_or(0.0) > 0.0 {
                    return Ok(true);
                }
            }
            Ok(false)
        };
        let cut = any("unfinished")?;
        unfinished += usize::from(cut);
        if !cut {
            finished += 1;
            if let Some(p) = argmin_finished.iter_mut().find(|p| Some(p.0) == cheapest) {
                p.1 += 1;
            }
        }
        walls += usize::from(any("wall_contacts")?);
    }
    diffs.sort_by(f64::total_cmp);
    Ok(Tally {
        draws: rows.len(),
        manifest,
        argmin,
        no_argmin,
        argmin_finished,
        finished,
        difference: diff_col.map(|c| (c, diffs)),
        paper_turns: turns,
        paper_switches: switches,
        reference_best: best,
        paper_turns_and_best: turns_best,
        paper_switches_and_best: switches_best,
        unfinished,
        wall_contacts: walls,
    })
}

/// The `q` quantile of ascending `v` (linear between the neighbouring values).
fn quantile(v: &[f64], q: f64) -> Option<f64> {
    let last = v.len().checked_sub(1)?;
    let pos = q * last as f64;
    let (i, f) = (pos.floor() as usize, pos.fract());
    let a = v[i.min(last)];
    let b = v[(i + 1).min(last)];
    Some(a + f * (b - a))
}

/// The tally as Markdown: P(argmin = θ), the spread of the energy difference, the share of
/// draws with the reference's tack counts under each definition, with unfinished runs and
/// with wall contacts.
pub fn markdown(t: &Tally, reference_file: &str) -> String {
    let n = t.draws.max(1) as f64;
    let share = |k: usize| format!("{k}/{} ({:.1} %)", t.draws, 100.0 * k as f64 / n);
    let m = &t.manifest;
    let best = t.reference_best.map_or("-".into(), |b| format!("{b}"));
    let mut s = format!(
        "{} draws of {} (seed {}) on {}\n\n| θ |",
        t.draws, m.ranges_file, m.seed, m.scenario_file
    );
    for (a, _) in &t.argmin {
        s.push_str(&format!(" {a} |"));
    }
    s.push_str("\n|---|");
    for _ in &t.argmin {
        s.push_str("---|");
    }
    s.push_str("\n| P(argmin = θ) |");
    for (_, k) in &t.argmin {
        s.push_str(&format!(" {:.3} |", *k as f64 / n));
    }
    s.push_str(&format!(
        "\n| P(argmin = θ), the {} draws whose runs all finished |",
        t.finished
    ));
    for (_, k) in &t.argmin_finished {
        let p = *k as f64 / t.finished.max(1) as f64;
        s.push_str(&format!(" {p:.3} |"));
    }
    s.push('\n');
    if t.no_argmin > 0 {
        s.push_str(&format!(
            "\nno argmin (no loop finished): {}\n",
            share(t.no_argmin)
        ));
    }
    if let Some((c, v)) = &t.difference {
        s.push_str(&format!(
            "\n| {c} | min | 10 % | 50 % | 90 % | max |\n|---|---|---|---|---|---|\n| J ({} draws) |",
            v.len()
        ));
        for q in [0.0, 0.1, 0.5, 0.9, 1.0] {
            s.push_str(&quantile(v, q).map_or(" - |".into(), |x| format!(" {x:.1} |")));
        }
        s.push('\n');
    }
    s.push_str(&format!(
        "\n| share of draws | |\n|---|---|\n\
         | modal tacks per loop = {reference_file}'s (turns, beam-reach turn included) | {} |\n\
         | modal ±θ switches per loop = {reference_file}'s | {} |\n\
         | both: turns as the reference's and argmin = its {best} | {} |\n\
         | both: ±θ switches as the reference's and argmin = its {best} | {} |\n\
         | with an unfinished run | {} |\n\
         | with a wall contact | {} |\n",
        share(t.paper_turns),
        share(t.paper_switches),
        share(t.paper_turns_and_best),
        share(t.paper_switches_and_best),
        share(t.unfinished),
        share(t.wall_contacts),
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_params::testing::assert_mentions;

    fn repo() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    /// The smoke scenario and the frozen plausible file.
    fn setup() -> (Campaign, PlausibleFile, PathBuf) {
        let c = Campaign::load(&repo().join("scenarios/explore/smoke/scenario.toml"))
            .expect("the smoke scenario");
        let pf = repo().join("scenarios/ranges/plausible.toml");
        let text = std::fs::read_to_string(&pf).expect("the plausible file");
        let p = sailbench_params::parse(&text, "plausible.toml").expect("it parses");
        (c, p, pf)
    }

    /// The error of checking a ranges file of one `[[draw]]` table (`body`).
    fn refused(body: &str) -> String {
        let (c, p, pf) = setup();
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, format!("[[draw]]\n{body}\n")).expect("written");
        let text = std::fs::read_to_string(&path).expect("read");
        let parsed: Result<RangesFile, _> =
            sailbench_params::parse(&text, &path.display().to_string());
        let e = match parsed {
            Err(e) => e.to_string(),
            Ok(r) => check_ranges(&r, &path, &p, &pf, &c)
                .expect_err("refused")
                .to_string(),
        };
        assert!(e.contains("bad.toml"), "names the file: {e}");
        e
    }

    #[test]
    fn a_good_range_is_taken() {
        let (c, p, pf) = setup();
        let r = RangesFile {
            description: String::new(),
            draw: vec![Range {
                key: "controller.course.middle_bar_x_m".into(),
                lo: 4.0,
                hi: 5.0,
                scale: Scale::Uniform,
            }],
        };
        check_ranges(&r, Path::new("r.toml"), &p, &pf, &c).expect("a range in its plausible range");
    }

    #[test]
    fn a_bad_range_is_refused_naming_its_key_and_why() {
        let range = |key: &str, lo: &str, hi: &str, scale: &str| {
            format!("key = \"{key}\"\nlo = {lo}\nhi = {hi}\nscale = \"{scale}\"")
        };
        let yaw = "boat.hull.yaw_linear_n_m_s";
        let lift = "boat.hull.yaw_lift_n_s2";
        let cases: Vec<(String, Vec<&str>)> = vec![
            // An unknown key, an unknown field, an unknown scale.
            (
                range("boat.hull.no_such_key", "1.0", "2.0", "uniform"),
                vec!["boat.hull.no_such_key", "a key of"],
            ),
            (
                format!("{}\nstep = 1", range(yaw, "0.05", "0.1", "uniform")),
                vec!["step"],
            ),
            (range(yaw, "0.05", "0.1", "cubic"), vec!["cubic"]),
            // A key the sweep sets itself.
            (
                range("controller.course.theta_deg", "36.0", "50.0", "uniform"),
                vec!["controller.course.theta_deg", "sweeps it"],
            ),
            // Empty, inverted and non-finite ranges.
            (range(yaw, "0.1", "0.1", "uniform"), vec![yaw, "lo < hi"]),
            (range(yaw, "0.1", "0.06", "uniform"), vec![yaw, "lo < hi"]),
            (range(yaw, "nan", "0.1", "uniform"), vec![yaw, "finite"]),
            (range(yaw, "0.05", "inf", "uniform"), vec![yaw, "finite"]),
            // A log scale from 0.
            (range(lift, "0.0", "0.5", "log"), vec![lift, "lo > 0"]),
            // Outside the plausible range: the shipped 0.02 is tuned below its plausible
            // [0.05, 0.2], so it cannot be drawn there.
            (
                range(yaw, "0.01", "0.1", "uniform"),
                vec!["[0.01, 0.1]", "plausible [0.05, 0.2]"],
            ),
        ];
        for (body, mentions) in cases {
            assert_mentions(&refused(&body), &mentions);
        }
    }

    #[test]
    fn a_draw_does_not_depend_on_the_count() {
        let r = RangesFile {
            description: String::new(),
            draw: vec![
                Range {
                    key: "a".into(),
                    lo: 1.0,
                    hi: 2.0,
                    scale: Scale::Uniform,
                },
                Range {
                    key: "b".into(),
                    lo: 0.1,
                    hi: 10.0,
                    scale: Scale::Log,
                },
            ],
        };
        let few = draws(&r, 7, 3);
        let many = draws(&r, 7, 50);
        assert_eq!(few[..], many[..3]);
        assert_ne!(draws(&r, 8, 3), few, "another seed, other draws");
        for d in &many {
            assert!(
                (1.0..2.0).contains(&d[0]) && (0.1..10.0).contains(&d[1]),
                "{d:?}"
            );
        }
        // Log scale: about half the draws below the geometric middle 1.
        let below = many.iter().filter(|d| d[1] < 1.0).count();
        assert!((15..=35).contains(&below), "{below} of 50 below 1");
    }

    #[test]
    fn a_quantile_interpolates() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&v, 0.5), Some(3.0));
        assert!((quantile(&v, 0.9).unwrap_or(0.0) - 4.6).abs() < 1e-12);
        assert_eq!(quantile(&v, 1.0), Some(5.0));
        assert_eq!(quantile(&[], 0.5), None);
    }
}
