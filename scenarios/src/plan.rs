//! Loading a scenario file and expanding it into runs.

use std::path::{Path, PathBuf};

use sailbench_boat::BoatSetup;
use sailbench_bus::LinkLoss;
use sailbench_control::{ControllerConfig, ForceMap, SailChooser};
use sailbench_env::Blackout;
use sailbench_params::{read, read_text, Check, ParamsError, ParamsFile, ShippedFile};
use sailbench_physics::{force_map, GustEvent, Params};
use sailbench_rigs::{
    EmulationSetup, Faults, KillAt, Layout, ReportOptions, RunPlan, ServiceKind,
    SHIPPED_CONTROLLER_FILE, SHIPPED_POOL_FILE,
};
use sailbench_sensors::{ElectricalParams, SensorsParams, StarParams};

use crate::format::{Fault, Only, Scenario};

/// Why a scenario could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The scenario file itself, or a parameter file it names.
    #[error(transparent)]
    Params(#[from] ParamsError),
    /// The controller file it names.
    #[error(transparent)]
    Controller(#[from] sailbench_control::ConfigError),
    /// The force map it names.
    #[error(transparent)]
    Map(#[from] sailbench_control::MapError),
}

/// One run of a campaign, ready to sail.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Stable id, also the run's directory name: `theta40_s3` or `theta40_w1.30_s3`.
    pub id: String,
    /// Heading angle, degrees.
    pub theta_deg: f64,
    /// Mean wind speed, m/s.
    pub wind_m_s: f64,
    /// Duty of the tack-assist motor (the controller's `[motor] assist_duty`).
    pub motor_duty: f64,
    /// Switch-off bound of the tack-assist motor, degrees (`[motor] bound_deg`).
    pub motor_bound_deg: f64,
    /// Seed.
    pub seed: u64,
    /// What it is built from (faults included).
    pub setup: EmulationSetup,
    /// How it goes.
    pub plan: RunPlan,
    /// The rig's services, for sailing the run in one process ([`crate::campaign::sail_one`]).
    pub services: Vec<ServiceKind>,
}

/// What identifies one run of a campaign: everything else is shared by all its runs.
#[derive(Debug, Clone, PartialEq)]
pub struct RunKey {
    /// The run's id (see [`RunSpec::id`]).
    pub id: String,
    /// Heading angle, degrees.
    pub theta_deg: f64,
    /// The wind of `runs.wind_speed_m_s`, if the scenario sweeps it.
    pub wind_m_s: Option<f64>,
    /// The duty of `runs.motor_duty`, if the scenario sweeps it.
    pub motor_duty: Option<f64>,
    /// The bound of `runs.motor_bound_deg`, if the scenario sweeps it.
    pub motor_bound_deg: Option<f64>,
    /// Seed.
    pub seed: u64,
}

impl RunKey {
    /// The key of a run at these settings, with its id: `theta40_s3`, and with each swept
    /// setting before the seed, `theta40_w1.30_d0.60_b30_s3` (wind and duty to 1/100).
    pub fn new(
        theta_deg: f64,
        wind_m_s: Option<f64>,
        motor_duty: Option<f64>,
        motor_bound_deg: Option<f64>,
        seed: u64,
    ) -> Self {
        use std::fmt::Write as _;
        let mut id = format!("theta{theta_deg}");
        if let Some(w) = wind_m_s {
            let _ = write!(id, "_w{w:.2}");
        }
        if let Some(d) = motor_duty {
            let _ = write!(id, "_d{d:.2}");
        }
        if let Some(b) = motor_bound_deg {
            let _ = write!(id, "_b{b}");
        }
        let _ = write!(id, "_s{seed}");
        Self {
            id,
            theta_deg,
            wind_m_s,
            motor_duty,
            motor_bound_deg,
            seed,
        }
    }
}

/// What every run of a campaign shares, read once.
#[derive(Debug)]
struct Shared {
    physics: Params,
    controller: ControllerConfig,
    sensors: SensorsParams,
    star: StarParams,
    electrical: ElectricalParams,
    sail: SailChooser,
    plan: RunPlan,
    services: Vec<ServiceKind>,
    faults: Vec<Fault>,
}

/// A change made to every run as it is built (see [`Runs::edit`]).
type Edit = std::sync::Arc<dyn Fn(&mut RunSpec) + Send + Sync>;

/// The most runs one campaign may plan (`runs.theta_deg` x `runs.wind_speed_m_s` x
/// `runs.motor_duty` x `runs.motor_bound_deg` x the seeds), checked on the counts of those
/// lists before anything is expanded. A million is twenty times the 50 000 runs the plan
/// was sized for and far above any real campaign (the shipped ones plan at most a few
/// hundred): at a loop's tens of seconds of sim time per run it is weeks of CPU, while the
/// files that list every run (`campaign.json`, each shard's `shard.json`, the results)
/// stay at tens of MB. More is a mistake (a repetition count or a list pasted too long),
/// or several campaigns.
pub const MAX_RUNS: u64 = 1_000_000;

/// The runs' keys: the scenario's grid, each key worked out from its index when it is asked
/// for (nothing per run is held), or a list (the points `sailbench optimize` chooses).
#[derive(Debug, Clone)]
enum Keys {
    Grid(std::sync::Arc<Grid>),
    List(std::sync::Arc<[RunKey]>),
}

/// The scenario's axes, in campaign order: theta, then wind, duty, bound, then seed (the
/// seed varies fastest). `None` on an axis the scenario does not sweep.
#[derive(Debug)]
struct Grid {
    thetas: Vec<f64>,
    winds: Vec<Option<f64>>,
    duties: Vec<Option<f64>>,
    bounds: Vec<Option<f64>>,
    seeds: Vec<u64>,
    /// The product of the axes' lengths, at most [`MAX_RUNS`] (checked when the scenario
    /// is validated).
    len: usize,
}

impl Grid {
    fn key(&self, i: usize) -> Option<RunKey> {
        if i >= self.len {
            return None;
        }
        let mut rest = i;
        let mut digit = |n: usize| {
            let d = rest % n;
            rest /= n;
            d
        };
        let s = digit(self.seeds.len());
        let b = digit(self.bounds.len());
        let d = digit(self.duties.len());
        let w = digit(self.winds.len());
        let t = digit(self.thetas.len());
        Some(RunKey::new(
            self.thetas[t],
            self.winds[w],
            self.duties[d],
            self.bounds[b],
            self.seeds[s],
        ))
    }
}

impl Keys {
    fn len(&self) -> usize {
        match self {
            Keys::Grid(g) => g.len,
            Keys::List(l) => l.len(),
        }
    }

    fn get(&self, i: usize) -> Option<RunKey> {
        match self {
            Keys::Grid(g) => g.key(i),
            Keys::List(l) => l.get(i).cloned(),
        }
    }
}

/// The keys of [`Runs::keys`], in campaign order, each worked out as it is reached. A named
/// type, not `impl Iterator`: it has no destructor, so a caller may end a function on
/// `campaign.runs.keys()...` of a local campaign.
#[derive(Debug, Clone)]
pub struct KeyIter<'a> {
    runs: &'a Runs,
    next: std::ops::Range<usize>,
}

impl Iterator for KeyIter<'_> {
    type Item = RunKey;

    fn next(&mut self) -> Option<RunKey> {
        let i = self.next.next()?;
        self.runs.key(i)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.next.size_hint()
    }
}

impl ExactSizeIterator for KeyIter<'_> {}

/// The runs of [`Runs::iter`], each built as it is reached.
#[derive(Debug, Clone)]
pub struct SpecIter<'a> {
    keys: KeyIter<'a>,
}

impl Iterator for SpecIter<'_> {
    type Item = RunSpec;

    fn next(&mut self) -> Option<RunSpec> {
        let k = self.keys.next()?;
        Some(self.keys.runs.build(&k))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.keys.size_hint()
    }
}

impl ExactSizeIterator for SpecIter<'_> {}

/// The runs of a campaign, planned lazily: the scenario's axes and one shared setup; a
/// run's [`RunKey`] is worked out, and its [`RunSpec`] built, when it is asked for. A
/// campaign holds the same few bytes whatever its size (at most [`MAX_RUNS`] runs), not
/// the ~220 kB of a built run's setup (its force map above all) per run, nor a key per run.
#[derive(Clone)]
pub struct Runs {
    shared: std::sync::Arc<Shared>,
    keys: Keys,
    edits: Vec<Edit>,
}

impl std::fmt::Debug for Runs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Runs")
            .field("runs", &self.keys.len())
            .field("edits", &self.edits.len())
            .finish()
    }
}

impl Runs {
    /// How many.
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The keys, in campaign order, each worked out as it is reached (cheap: nothing is
    /// built or held).
    pub fn keys(&self) -> KeyIter<'_> {
        KeyIter {
            runs: self,
            next: 0..self.len(),
        }
    }

    /// The key of run `i`.
    pub fn key(&self, i: usize) -> Option<RunKey> {
        self.keys.get(i)
    }

    /// The id of run `i`.
    pub fn id(&self, i: usize) -> Option<String> {
        self.key(i).map(|k| k.id)
    }

    /// Run `i`, built.
    pub fn get(&self, i: usize) -> Option<RunSpec> {
        self.key(i).map(|k| self.build(&k))
    }

    /// Every run, built one at a time, in campaign order.
    pub fn iter(&self) -> SpecIter<'_> {
        SpecIter { keys: self.keys() }
    }

    /// Every run, built (for small campaigns: calibration, tests).
    pub fn to_vec(&self) -> Vec<RunSpec> {
        self.iter().collect()
    }

    /// The same campaign's setup with other runs: `keys` instead of the scenario's grid (the
    /// edits are kept). `sailbench optimize` asks for the points it chooses this way.
    pub fn with_keys(&self, keys: Vec<RunKey>) -> Self {
        Self {
            shared: self.shared.clone(),
            keys: Keys::List(keys.into()),
            edits: self.edits.clone(),
        }
    }

    /// Applies `f` to every run from now on, as it is built (after the scenario's own
    /// settings), e.g. to switch the series off for a benchmark.
    pub fn edit(&mut self, f: impl Fn(&mut RunSpec) + Send + Sync + 'static) {
        self.edits.push(std::sync::Arc::new(f));
    }

    fn build(&self, k: &RunKey) -> RunSpec {
        let sh = &*self.shared;
        let mut physics = sh.physics;
        if let Some(v) = k.wind_m_s {
            physics.env.wind.mean_speed_m_s = v;
        }
        let mut controller = sh.controller.clone();
        controller.course.theta_deg = k.theta_deg;
        // The motor settings travel in the controller's config, as theta does: in process
        // to the boat's services, and through the run file to every process of a rig.
        if let Some(d) = k.motor_duty {
            controller.motor.assist_duty = d;
        }
        if let Some(b) = k.motor_bound_deg {
            controller.motor.bound_deg = b;
        }
        let (motor_duty, motor_bound_deg) =
            (controller.motor.assist_duty, controller.motor.bound_deg);
        let mut sensors = sh.sensors;
        let faults = faults_for(&sh.faults, k.theta_deg, k.seed, &mut sensors);
        let mut spec = RunSpec {
            id: k.id.clone(),
            theta_deg: k.theta_deg,
            wind_m_s: physics.env.wind.mean_speed_m_s,
            motor_duty,
            motor_bound_deg,
            seed: k.seed,
            setup: EmulationSetup {
                physics,
                sensors,
                star: sh.star.clone(),
                electrical: sh.electrical,
                boat: BoatSetup {
                    controller,
                    sail: sh.sail.clone(),
                },
                seed: k.seed,
                faults,
            },
            plan: sh.plan,
            services: sh.services.clone(),
        };
        for e in &self.edits {
            e(&mut spec);
        }
        spec
    }
}

/// A loaded, validated scenario and its runs.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// The file it came from.
    pub file: PathBuf,
    /// What the file says.
    pub scenario: Scenario,
    /// Every run, in campaign order (theta, then wind, duty, bound, then seed), built when asked for.
    pub runs: Runs,
    /// Fingerprint of the scenario and every file it reads: a campaign directory made from
    /// another fingerprint is not resumed.
    pub fingerprint: String,
    /// Where its runs sail.
    pub layout: Layout,
}

/// Refuses a list whose entries name the same run (`names`: each entry as its run id has it).
fn unique(file: &str, key: &str, names: impl Iterator<Item = String>) -> Result<(), ParamsError> {
    let mut seen: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for (i, n) in names.enumerate() {
        if let Some(j) = seen.get(&n) {
            return Err(invalid(
                file,
                &format!("{key}[{i}]"),
                &n,
                &format!("a value not in the list already ({key}[{j}] is {n}: one run each)"),
            ));
        }
        seen.insert(n, i);
    }
    Ok(())
}

/// Checks a swept list `key` of the runs: not empty, each entry by `each` (given its
/// indexed key), and no two entries the same once written as a run's name writes them.
fn sweep_list(
    file: &str,
    key: &str,
    values: &[f64],
    what: &str,
    name: impl Fn(f64) -> String,
    each: impl Fn(&str, f64) -> Result<(), ParamsError>,
) -> Result<(), ParamsError> {
    if values.is_empty() {
        return Err(invalid(file, key, "[]", &format!("at least one {what}")));
    }
    for (i, v) in values.iter().enumerate() {
        each(&format!("{key}[{i}]"), *v)?;
    }
    unique(file, key, values.iter().map(|v| name(*v)))
}

fn invalid(file: &str, key: &str, value: impl std::fmt::Display, expected: &str) -> ParamsError {
    ParamsError::Invalid {
        file: file.to_owned(),
        key: key.to_owned(),
        value: value.to_string(),
        expected: expected.to_owned(),
    }
}

impl Scenario {
    /// The seeds of the runs.
    pub fn seeds(&self) -> Vec<u64> {
        match (&self.runs.seeds, self.runs.repetitions) {
            (Some(s), _) => s.clone(),
            (None, Some(n)) => (1..=u64::from(n)).collect(),
            (None, None) => vec![1],
        }
    }

    /// How many runs the scenario plans: the product of the lengths of its lists (worked
    /// out on the lengths, nothing expanded); more than [`MAX_RUNS`] is refused, naming the
    /// file, the lists and the count.
    pub fn run_count(&self, file: &str) -> Result<usize, ParamsError> {
        let r = &self.runs;
        let seeds = match (&r.seeds, r.repetitions) {
            (Some(s), _) => ("runs.seeds", s.len() as u64),
            (None, Some(n)) => ("runs.repetitions", u64::from(n)),
            (None, None) => ("", 1),
        };
        let axes: Vec<(&str, u64)> = [
            ("runs.theta_deg", Some(r.theta_deg.len())),
            (
                "runs.wind_speed_m_s",
                r.wind_speed_m_s.as_ref().map(Vec::len),
            ),
            ("runs.motor_duty", r.motor_duty.as_ref().map(Vec::len)),
            (
                "runs.motor_bound_deg",
                r.motor_bound_deg.as_ref().map(Vec::len),
            ),
        ]
        .into_iter()
        .filter_map(|(k, n)| n.map(|n| (k, n as u64)))
        .chain((!seeds.0.is_empty()).then_some(seeds))
        .collect();
        let count = axes
            .iter()
            .try_fold(1u64, |acc, (_, n)| acc.checked_mul(*n));
        match count {
            Some(n) if n <= MAX_RUNS => Ok(n as usize),
            _ => Err(invalid(
                file,
                &axes.iter().map(|a| a.0).collect::<Vec<_>>().join(" x "),
                format!(
                    "{} = {} runs",
                    axes.iter()
                        .map(|a| a.1.to_string())
                        .collect::<Vec<_>>()
                        .join(" x "),
                    count.map_or_else(|| "more than 2^64".to_string(), |n| n.to_string())
                ),
                &format!(
                    "at most {MAX_RUNS} runs in one campaign (fewer values or seeds, or \
                     several scenarios)"
                ),
            )),
        }
    }

    fn validate_fault(&self, c: &Check, i: usize, f: &Fault) -> Result<(), ParamsError> {
        let k = |field: &str| format!("faults[{i}].{field}");
        let window = |from: f64, until: f64, from_key: &str, until_key: &str| {
            c.closed(&k(from_key), from, 0.0, 86_400.0)?;
            c.closed(&k(until_key), until, 0.0, 86_400.0)?;
            if until <= from {
                return Err(c.out(
                    &k(until_key),
                    until,
                    format!("a time after {from_key} = {from}"),
                ));
            }
            Ok(())
        };
        match f {
            Fault::CameraBlackout {
                from_s,
                until_s,
                cameras,
                ..
            } => {
                window(*from_s, *until_s, "from_s", "until_s")?;
                if let Some(cam) = cameras.iter().find(|c| **c > 5) {
                    return Err(invalid(c.file, &k("cameras"), cam, "camera numbers 0-5"));
                }
            }
            Fault::CompassBiasStep { at_s, bias_deg, .. } => {
                c.closed(&k("at_s"), *at_s, 0.0, 86_400.0)?;
                c.closed(&k("bias_deg"), *bias_deg, -180.0, 180.0)?;
            }
            Fault::Gust {
                start_s,
                duration_s,
                speed_delta_m_s,
                direction_delta_deg,
                ..
            } => {
                c.closed(&k("start_s"), *start_s, 0.0, 86_400.0)?;
                c.open(&k("duration_s"), *duration_s, 0.0, 3600.0)?;
                c.closed(&k("speed_delta_m_s"), *speed_delta_m_s, -10.0, 10.0)?;
                c.closed(
                    &k("direction_delta_deg"),
                    *direction_delta_deg,
                    -180.0,
                    180.0,
                )?;
            }
            Fault::MessageDrop {
                topic,
                rate,
                from_s,
                until_s,
                ..
            } => {
                if sailbench_bus_schema::topic_by_name(topic).is_none() {
                    let names: Vec<&str> = sailbench_bus_schema::TOPICS
                        .iter()
                        .map(|t| t.name)
                        .collect();
                    return Err(invalid(
                        c.file,
                        &k("topic"),
                        format!("{topic:?}"),
                        &format!("one of {}", names.join(", ")),
                    ));
                }
                c.closed(&k("rate"), *rate, 0.0, 1.0)?;
                window(
                    *from_s,
                    until_s.unwrap_or(f64::MAX / 4.0).min(86_400.0),
                    "from_s",
                    "until_s",
                )?;
            }
            Fault::KillService { service, at_s, .. } => {
                if ServiceKind::from_name(service).is_none() {
                    return Err(invalid(
                        c.file,
                        &k("service"),
                        format!("{service:?}"),
                        &format!("a service: {}", ServiceKind::names()),
                    ));
                }
                c.closed(&k("at_s"), *at_s, 0.0, 86_400.0)?;
                // The run ends at its limit: a later kill would be accepted and do nothing.
                let limit = self.stop.time_limit_s;
                if *at_s >= limit {
                    return Err(c.out(
                        &k("at_s"),
                        *at_s,
                        format!(
                            "a time before stop.time_limit_s: the kill at t={at_s} s is after \
                             the run's limit of {limit} s and would do nothing"
                        ),
                    ));
                }
            }
        }
        if let Some(t) = &f.only().theta_deg {
            if let Some(bad) = t.iter().find(|t| !self.runs.theta_deg.contains(t)) {
                return Err(invalid(
                    c.file,
                    &k("only.theta_deg"),
                    bad,
                    "an angle of runs.theta_deg",
                ));
            }
        }
        if let Some(s) = &f.only().seeds {
            let seeds = self.seeds();
            if let Some(bad) = s.iter().find(|s| !seeds.contains(s)) {
                return Err(invalid(c.file, &k("only.seeds"), bad, "a seed of the runs"));
            }
        }
        Ok(())
    }

    /// Checks that every fault can act on `layout`: the emulator it acts in is there, and a
    /// killed service has a process of its own (killing a shared process would kill others).
    pub fn check_faults_on(&self, layout: &Layout, file: &str) -> Result<(), ParamsError> {
        let rig = layout.name();
        let refuse = |i: usize, key: &str, value: String, why: String| {
            invalid(file, &format!("faults[{i}].{key}"), value, &why)
        };
        for (i, f) in self.faults.iter().enumerate() {
            match f {
                Fault::CompassBiasStep { .. } if layout.service(ServiceKind::Compass).is_none() => {
                    let why = if layout.real_devices() {
                        "the compass is the real BNO055 on this rig"
                    } else {
                        "the device service reads the compass behind the hardware traits; the bias step acts in the compass emulator"
                    };
                    return Err(refuse(
                        i,
                        "kind",
                        "\"compass_bias_step\"".into(),
                        format!(
                        "a fault that can act on rig '{rig}': it has no compass emulator ({why})"
                    ),
                    ));
                }
                Fault::CameraBlackout { .. } if layout.real_star() => {
                    return Err(refuse(i, "kind", "\"camera_blackout\"".into(), format!(
                        "a fault that can act on rig '{rig}': its positions come from the real STAr PC"
                    )));
                }
                Fault::KillService { service, .. } => {
                    let kind = ServiceKind::from_name(service);
                    let Some(p) = kind.and_then(|k| layout.process_of(k)) else {
                        let names: Vec<&str> = layout.services().map(|p| p.kind.name()).collect();
                        return Err(refuse(
                            i,
                            "service",
                            format!("{service:?}"),
                            format!("one of the services of rig '{rig}': {}", names.join(", ")),
                        ));
                    };
                    if !layout.in_process() && p.services.len() > 1 {
                        return Err(refuse(i, "service", format!("{service:?}"), format!(
                            "a service with a process of its own on rig '{rig}' (it shares process '{}' with {}; killing it would kill them too)",
                            p.name,
                            p.services.iter().map(|s| s.kind.name()).filter(|n| n != service).collect::<Vec<_>>().join(", ")
                        )));
                    }
                    if kind == Some(ServiceKind::Report) {
                        return Err(refuse(i, "service", format!("{service:?}"), "a service of the boat or its environment (the report keeps the run's record)".into()));
                    }
                    if p.side == sailbench_rigs::rig::Side::Pi {
                        return Err(refuse(i, "service", format!("{service:?}"), format!(
                            "a service on the PC of rig '{rig}' (the PC cannot kill a process on the Pi)"
                        )));
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }
}

impl ParamsFile for Scenario {
    /// Checks what serde cannot; `file` labels the errors.
    fn validate(&self, file: &str) -> Result<(), ParamsError> {
        let c = Check { file };
        let name_ok = !self.name.is_empty()
            && self
                .name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_');
        if !name_ok {
            return Err(invalid(
                file,
                "name",
                format!("{:?}", self.name),
                "a non-empty name of letters, digits, '-' and '_'",
            ));
        }
        if self.rig.is_empty() {
            return Err(invalid(
                file,
                "rig",
                "\"\"",
                "a rig name or the path of a rig file",
            ));
        }
        let b = &self.between_runs;
        c.closed("between_runs.settle_s", b.settle_s, 0.0, 3600.0)?;
        let r = &self.runs;
        // The count first, on the lists' lengths: before anything per run is made.
        self.run_count(file)?;
        if r.theta_deg.is_empty() {
            return Err(invalid(file, "runs.theta_deg", "[]", "at least one angle"));
        }
        for (i, t) in r.theta_deg.iter().enumerate() {
            let key = format!("runs.theta_deg[{i}]");
            c.finite(&key, *t, sailbench_geometry::THETA_EXPECTED)?;
            if !sailbench_geometry::theta_ok(*t) {
                return Err(c.out(&key, *t, sailbench_geometry::THETA_EXPECTED.into()));
            }
        }
        // Runs are named by theta (as written), wind (to 1/100 m/s) and seed: two equal
        // entries would be one run sailed twice into one directory.
        unique(
            file,
            "runs.theta_deg",
            r.theta_deg.iter().map(|t| format!("{t}")),
        )?;
        c.int("runs.loops", r.loops, 1, 1000)?;
        match (&r.seeds, r.repetitions) {
            (Some(_), Some(n)) => {
                return Err(invalid(
                    file,
                    "runs.repetitions",
                    n,
                    "either `seeds` or `repetitions`, not both",
                ))
            }
            (Some(s), None) if s.is_empty() => {
                return Err(invalid(file, "runs.seeds", "[]", "at least one seed"))
            }
            (Some(s), None) => unique(file, "runs.seeds", s.iter().map(u64::to_string))?,
            (None, Some(n)) => c.int("runs.repetitions", n, 1, 10_000)?,
            _ => {}
        }
        // Names carry winds and duties to 1/100, bounds as written: two entries equal to that
        // would be one run.
        let hundredths = |v: f64| format!("{v:.2}");
        let written = |v: f64| v.to_string();
        let speed = |k: &str, v| c.closed(k, v, 0.0, 10.0);
        // The controller file's own rule for `[motor] assist_duty`.
        let duty = |k: &str, v| c.open(k, v, 0.0, 1.0);
        let bound = |k: &str, v: f64| {
            c.finite(k, v, "a number in (0, 180)")?;
            if v > 0.0 && v < 180.0 {
                Ok(())
            } else {
                Err(c.out(k, v, "a number in (0, 180)".into()))
            }
        };
        if let Some(w) = &r.wind_speed_m_s {
            sweep_list(file, "runs.wind_speed_m_s", w, "speed", hundredths, speed)?;
        }
        if let Some(d) = &r.motor_duty {
            sweep_list(file, "runs.motor_duty", d, "duty", hundredths, duty)?;
        }
        if let Some(b) = &r.motor_bound_deg {
            sweep_list(file, "runs.motor_bound_deg", b, "bound", written, bound)?;
        }
        if let Some(v) = self.wind.mean_speed_m_s {
            c.closed("wind.mean_speed_m_s", v, 0.0, 10.0)?;
        }
        if let Some(v) = self.wind.gust_speed_sigma_m_s {
            c.closed("wind.gust_speed_sigma_m_s", v, 0.0, 5.0)?;
        }
        if let Some(v) = self.wind.gust_direction_sigma_deg {
            c.closed("wind.gust_direction_sigma_deg", v, 0.0, 90.0)?;
        }
        let s = &self.stop;
        c.open("stop.time_limit_s", s.time_limit_s, 0.0, 86_400.0)?;
        c.open("stop.stall_speed_m_s", s.stall_speed_m_s, 0.0, 5.0)?;
        if let Some(t) = s.stall_timeout_s {
            c.open("stop.stall_timeout_s", t, 0.0, 86_400.0)?;
        }
        let o = &self.outputs;
        c.open("outputs.series_rate_hz", o.series_rate_hz, 0.0, 1000.0)?;
        for (i, f) in self.faults.iter().enumerate() {
            self.validate_fault(&c, i, f)?;
        }
        Ok(())
    }
}

impl Only {
    fn matches(&self, theta: f64, seed: u64) -> bool {
        self.theta_deg.as_ref().is_none_or(|t| t.contains(&theta))
            && self.seeds.as_ref().is_none_or(|s| s.contains(&seed))
    }
}

/// A stable fingerprint of the campaign's inputs: the bus schema's FNV-1a over each part,
/// with a separator byte after each.
fn fnv(parts: &[&[u8]]) -> u64 {
    parts.iter().fold(0xcbf2_9ce4_8422_2325, |h, p| {
        sailbench_bus_schema::fnv1a64(sailbench_bus_schema::fnv1a64(h, p), &[0xff])
    })
}

/// The fingerprint of a campaign: the texts of the files it names (scenario and rig
/// included), the values every run reads (`values`, `map_csv`: the shipped defaults as much
/// as the files) and the program's build.
fn fingerprint(texts: &[Vec<u8>], values: &[u8], map_csv: &str, build: &str) -> String {
    let refs: Vec<&[u8]> = texts
        .iter()
        .map(|v| v.as_slice())
        .chain([values, map_csv.as_bytes(), build.as_bytes()])
        .collect();
    format!("{:016x}", fnv(&refs))
}

impl Campaign {
    /// Loads a scenario file and every parameter file it names (relative to it), and expands
    /// the runs on the scenario's rig.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::load_on(path, None)
    }

    /// As [`Self::load`], on the rig `rig` (a shipped rig's name or a rig file's path)
    /// instead of the scenario's.
    pub fn load_on(path: &Path, rig: Option<&str>) -> Result<Self, ScenarioError> {
        Self::load_edited(path, rig, |_| {})
    }

    /// As [`Self::load_on`], with the scenario changed by `edit` after reading (and checked
    /// again after it): `sailbench optimize` sets the gust strengths this way. The change is
    /// in the fingerprint as far as it changes what the runs read.
    pub fn load_edited(
        path: &Path,
        rig: Option<&str>,
        edit: impl FnOnce(&mut Scenario),
    ) -> Result<Self, ScenarioError> {
        let text = read(path)?;
        let file = path.display().to_string();
        let mut scenario = Scenario::from_toml_str(&text, &file)?;
        edit(&mut scenario);
        scenario.validate(&file)?;
        if let Some(r) = rig {
            scenario.rig = r.to_string();
        }
        let key = if rig.is_some() { "--rig" } else { "rig" };
        let layout = Layout::resolve(&scenario.rig)
            .map_err(|e| invalid(&file, key, format!("{:?}", scenario.rig), &e.to_string()))?;
        Self::expand(path, text, scenario, layout, key)
    }

    /// As [`Self::load`], on `layout` (a rig loaded with the command line's overrides).
    pub fn load_for(path: &Path, layout: Layout) -> Result<Self, ScenarioError> {
        let text = read(path)?;
        let mut scenario = Scenario::from_toml_str(&text, &path.display().to_string())?;
        scenario.rig = layout.rig.file.display().to_string();
        Self::expand(path, text, scenario, layout, "rig")
    }

    /// Checks the scenario against its rig, reads every file it names and expands the runs.
    fn expand(
        path: &Path,
        text: String,
        scenario: Scenario,
        layout: Layout,
        rig_key: &str,
    ) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        if let Some(m) = layout.missing_for_a_run() {
            return Err(invalid(
                &file,
                rig_key,
                format!("{:?}", scenario.rig),
                &format!(
                    "a rig with every service a run needs ({} lacks {m})",
                    layout.rig.file.display()
                ),
            )
            .into());
        }
        scenario.check_faults_on(&layout, &file)?;
        let base = path.parent().unwrap_or(Path::new("."));
        fn resolve<'a>(base: &Path, p: &'a Option<String>) -> Option<(&'a str, PathBuf)> {
            p.as_ref().map(|p| (p.as_str(), base.join(p)))
        }
        let b = &scenario.boat;
        let mut inputs: Vec<Vec<u8>> = vec![
            text.clone().into_bytes(),
            layout.rig.text.clone().into_bytes(),
        ];
        // Each file is read once: the text read goes into the fingerprint and is parsed,
        // labelled with its path as its own loader would label it.
        let mut read_named = |key: &str, value: &str, p: &Path| -> Result<String, ParamsError> {
            let text = read_ref(&file, key, value, p)?;
            inputs.push(text.clone().into_bytes());
            Ok(text)
        };
        let named = |p: &Path| p.display().to_string();
        let (mut physics, pool_file) = match resolve(base, &b.physics_dir) {
            Some((v, d)) => {
                let (boat_toml, pool_toml) = (d.join("boat.toml"), d.join("pool.toml"));
                let boat = read_named("boat.physics_dir", v, &boat_toml)?;
                let pool = read_named("boat.physics_dir", v, &pool_toml)?;
                let p =
                    Params::from_toml_strs(&boat, &named(&boat_toml), &pool, &named(&pool_toml))?;
                (p, named(&pool_toml))
            }
            None => (Params::paper_defaults(), SHIPPED_POOL_FILE.to_string()),
        };
        let (mut controller, controller_file) = match resolve(base, &b.controller) {
            Some((v, p)) => {
                let text = read_named("boat.controller", v, &p)?;
                (ControllerConfig::from_toml_str(&text, &p)?, named(&p))
            }
            None => (
                ControllerConfig::shipped(),
                SHIPPED_CONTROLLER_FILE.to_string(),
            ),
        };
        let electrical = match resolve(base, &b.electrical) {
            Some((v, p)) => {
                let text = read_named("boat.electrical", v, &p)?;
                ElectricalParams::from_toml_str(&text, &named(&p))?
            }
            None => ElectricalParams::shipped(),
        };
        let sensors = match resolve(base, &b.sensors) {
            Some((v, p)) => {
                let text = read_named("boat.sensors", v, &p)?;
                SensorsParams::from_toml_str(&text, &named(&p))?
            }
            None => SensorsParams::shipped(),
        };
        let star = match resolve(base, &b.star) {
            Some((v, p)) => {
                let text = read_named("boat.star", v, &p)?;
                StarParams::from_toml_str(&text, &named(&p))?
            }
            None => StarParams::shipped(),
        };
        // Course and wind overrides, checked by the same rules as their own files.
        let co = &scenario.course;
        let c = &mut controller.course;
        for (slot, v) in [
            (&mut c.left_bar_x_m, co.left_bar_x_m),
            (&mut c.middle_bar_x_m, co.middle_bar_x_m),
            (&mut c.right_bar_x_m, co.right_bar_x_m),
            (&mut c.upper_bar_y_m, co.upper_bar_y_m),
            (&mut c.lower_bar_y_m, co.lower_bar_y_m),
            (&mut c.start_x_m, co.start_x_m),
            (&mut c.start_y_m, co.start_y_m),
        ] {
            if let Some(v) = v {
                *slot = v;
            }
        }
        controller.course.validate(&file)?;
        let w = &scenario.wind;
        let pw = &mut physics.env.wind;
        if let Some(v) = w.mean_speed_m_s {
            pw.mean_speed_m_s = v;
        }
        if let Some(v) = w.gust_speed_sigma_m_s {
            pw.gust_speed_sigma_m_s = v;
        }
        if let Some(v) = w.gust_direction_sigma_deg {
            pw.gust_direction_sigma_deg = v;
        }
        physics.validate()?;
        sailbench_rigs::check_wind_agrees(&physics, &pool_file, &controller, &controller_file)?;
        let map = match resolve(base, &b.force_map) {
            Some((v, p)) => {
                let text = read_named("boat.force_map", v, &p)?;
                ForceMap::from_csv_str(&text, &p)?
            }
            None => {
                // The map the shipped file holds: generated from these physics, written and
                // read as CSV exactly as `sailbench forcemap` and the sail service do.
                let csv =
                    force_map::generate(&physics).to_csv("generated from the scenario's physics");
                ForceMap::from_csv_str(&csv, "generated force map")?
            }
        };
        // What every run reads, as values: a shipped default counts as much as a named file.
        let values = serde_json::to_vec(&(
            physics.boat,
            physics.env,
            &controller,
            electrical,
            sensors,
            &star,
        ))
        .map_err(|e| ParamsError::Other {
            file: file.clone(),
            message: format!("cannot encode the parameters for the fingerprint: {e}"),
        })?;
        let fingerprint = fingerprint(&inputs, &values, &map.to_csv(), crate::build::id());

        let report = ReportOptions {
            stall_speed_m_s: scenario.stop.stall_speed_m_s,
            stall_timeout_s: scenario.stop.stall_timeout_s,
            stop_on_left_pool: scenario.stop.stop_on_left_pool,
            series_every_steps: scenario.outputs.series.then(|| {
                let every = 1.0 / (scenario.outputs.series_rate_hz * physics.env.sim.dt_s);
                (every.round() as u64).max(1)
            }),
        };
        let plan = RunPlan {
            loops: scenario.runs.loops,
            time_limit_s: scenario.stop.time_limit_s,
            report,
        };
        let sail = SailChooser::new(map);
        let services: Vec<ServiceKind> = layout
            .services()
            .map(|p| p.kind)
            .filter(|k| !matches!(*k, ServiceKind::Report | ServiceKind::Recorder))
            .collect();
        let axis = |v: &Option<Vec<f64>>| -> Vec<Option<f64>> {
            match v {
                Some(v) => v.iter().copied().map(Some).collect(),
                None => vec![None],
            }
        };
        // Checked against MAX_RUNS when the scenario was validated, so this fits.
        let len = scenario.run_count(&file)?;
        let grid = Grid {
            thetas: scenario.runs.theta_deg.clone(),
            winds: axis(&scenario.runs.wind_speed_m_s),
            duties: axis(&scenario.runs.motor_duty),
            bounds: axis(&scenario.runs.motor_bound_deg),
            seeds: scenario.seeds(),
            len,
        };
        let runs = Runs {
            shared: std::sync::Arc::new(Shared {
                physics,
                controller,
                sensors,
                star,
                electrical,
                sail,
                plan,
                services,
                faults: scenario.faults.clone(),
            }),
            keys: Keys::Grid(std::sync::Arc::new(grid)),
            edits: Vec::new(),
        };
        Ok(Self {
            file: path.to_path_buf(),
            scenario,
            runs,
            fingerprint,
            layout,
        })
    }
}

/// Reads a file the scenario names under `key` (`value` as written, `path` resolved), naming
/// the scenario, the key and the value in the error.
fn read_ref(file: &str, key: &str, value: &str, path: &Path) -> Result<String, ParamsError> {
    read_text(path).map_err(|e| {
        invalid(
            file,
            key,
            format!("{value:?}"),
            &format!(
                "a readable regular file (cannot read {}: {e})",
                path.display()
            ),
        )
    })
}

/// What the setup of a run outside a scenario file is read from (`sail`, `node` without a
/// run file, `rig up`): the command line's files, relative to the working directory.
pub const COMMAND_LINE: &str = "the command line (--controller, --force-map, --physics)";

/// The setup of one run at close-hauled angle `theta_deg` and `seed`, read from `files`
/// (each path as given, relative to the working directory; `None`: the shipped file) by the
/// same reading, checks and θ rule as a scenario's runs: a scenario of that one run on the
/// emulated rig, built as every campaign builds its runs. What `sail`, `node` without a run
/// file and `rig up` sail outside a scenario; its errors name [`COMMAND_LINE`] and the key.
pub fn setup_from_files(
    files: &crate::format::BoatFiles,
    theta_deg: f64,
    seed: u64,
) -> Result<EmulationSetup, ScenarioError> {
    if !sailbench_geometry::theta_ok(theta_deg) {
        return Err(ParamsError::Invalid {
            file: COMMAND_LINE.into(),
            key: "--theta, --node-theta".into(),
            value: format!("theta {theta_deg}"),
            expected: sailbench_geometry::THETA_EXPECTED.into(),
        }
        .into());
    }
    let scenario = Scenario {
        name: "command-line".into(),
        description: String::new(),
        rig: "emulated".into(),
        between_runs: Default::default(),
        boat: files.clone(),
        course: Default::default(),
        wind: Default::default(),
        runs: crate::format::Runs {
            theta_deg: vec![theta_deg],
            loops: 1,
            seeds: Some(vec![seed]),
            repetitions: None,
            wind_speed_m_s: None,
            motor_duty: None,
            motor_bound_deg: None,
        },
        stop: Default::default(),
        faults: Vec::new(),
        outputs: Default::default(),
    };
    scenario.validate(COMMAND_LINE)?;
    let layout = Layout::resolve(&scenario.rig)
        .map_err(|e| invalid(COMMAND_LINE, "rig", &scenario.rig, &e.to_string()))?;
    // The paths are the command line's, relative to the working directory: a "file" in it.
    let here = Path::new(".").join(COMMAND_LINE);
    let campaign = Campaign::expand(&here, String::new(), scenario, layout, "rig")?;
    let run = campaign
        .runs
        .iter()
        .next()
        .ok_or_else(|| ScenarioError::from(invalid(COMMAND_LINE, "runs", "none", "one run")))?;
    Ok(run.setup)
}

fn secs(s: f64) -> u64 {
    (s * 1e9).round() as u64
}

/// The faults of one run; a compass bias step goes into the compass parameters.
fn faults_for(list: &[Fault], theta: f64, seed: u64, sensors: &mut SensorsParams) -> Faults {
    let mut f = Faults::default();
    for fault in list.iter().filter(|f| f.only().matches(theta, seed)) {
        match fault {
            Fault::CameraBlackout {
                from_s,
                until_s,
                cameras,
                ..
            } => f.camera_blackouts.push(Blackout {
                from_ns: secs(*from_s),
                until_ns: secs(*until_s),
                cameras: cameras.clone(),
            }),
            Fault::CompassBiasStep { at_s, bias_deg, .. } => {
                sensors.compass.bias_step_at_s = *at_s;
                sensors.compass.bias_step_deg = *bias_deg;
            }
            Fault::Gust {
                start_s,
                duration_s,
                speed_delta_m_s,
                direction_delta_deg,
                ..
            } => f.gusts.push(GustEvent {
                start_s: *start_s,
                duration_s: *duration_s,
                speed_delta_m_s: *speed_delta_m_s,
                direction_delta_deg: *direction_delta_deg,
            }),
            Fault::MessageDrop {
                topic,
                rate,
                from_s,
                until_s,
                ..
            } => f.losses.push((
                topic.clone(),
                LinkLoss {
                    probability: *rate,
                    from_ns: secs(*from_s),
                    until_ns: until_s.map_or(u64::MAX, secs),
                },
            )),
            // `validate` refused a name that is no service, so every kill is kept.
            Fault::KillService { service, at_s, .. } => {
                f.kills
                    .extend(ServiceKind::from_name(service).map(|service| KillAt {
                        service,
                        at_ns: secs(*at_s),
                    }))
            }
        }
    }
    f
}

#[cfg(test)]
mod tests {
    use super::fingerprint;
    use super::{Campaign, Scenario};
    use sailbench_params::ParamsFile;

    /// The campaign of a scenario file of `text`, written to a directory of its own (the
    /// files it names are found from there, as from any scenario's).
    fn campaign_of(text: &str) -> Result<Campaign, super::ScenarioError> {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("scenario.toml");
        std::fs::write(&path, text).expect("write");
        Campaign::load(&path)
    }

    const RUNS: &str = "name = \"m\"\n[runs]\ntheta_deg = [40, 45]\nloops = 1\nseeds = [1, 2]\n";

    /// The shipped controller and force map, by absolute path, and the shipped physics.
    fn shipped_files() -> crate::format::BoatFiles {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let path = |f: &str| Some(root.join(f).display().to_string());
        crate::format::BoatFiles {
            controller: path(sailbench_rigs::SHIPPED_CONTROLLER_FILE),
            force_map: path(sailbench_rigs::SHIPPED_FORCE_MAP_FILE),
            ..Default::default()
        }
    }

    #[test]
    fn the_shipped_files_give_a_setup_at_the_theta_asked_and_refuse_one_outside_its_range() {
        let setup = super::setup_from_files(&shipped_files(), 45.0, 3).expect("setup");
        assert_eq!(setup.boat.controller.course.theta_deg, 45.0);
        assert_eq!(setup.seed, 3);
        for theta in [0.0, 90.0, -1.0, f64::NAN] {
            let e = super::setup_from_files(&shipped_files(), theta, 1)
                .expect_err("refused")
                .to_string();
            assert!(e.contains(&format!("theta {theta}")), "{e}");
            assert!(e.contains("(0, 90)"), "{e}");
        }
    }

    #[test]
    fn a_missing_controller_file_is_named() {
        let mut files = shipped_files();
        files.controller = Some("/nonexistent/controller.toml".into());
        let e = super::setup_from_files(&files, 40.0, 1)
            .expect_err("missing")
            .to_string();
        assert!(e.contains("/nonexistent/controller.toml"), "{e}");
        assert!(e.contains(super::COMMAND_LINE), "{e}");
    }

    #[test]
    fn a_setup_from_files_is_the_one_a_scenario_of_the_same_files_builds() {
        // The same files named by a scenario of one run: the same setup, bit for bit.
        let files = shipped_files();
        let from_files = super::setup_from_files(&files, 45.0, 3).expect("setup");
        let text = format!(
            "name = \"one\"\n[boat]\ncontroller = {:?}\nforce_map = {:?}\n[runs]\ntheta_deg = [45]\nloops = 1\nseeds = [3]\n",
            files.controller.as_deref().unwrap_or_default(),
            files.force_map.as_deref().unwrap_or_default(),
        );
        let campaign = campaign_of(&text).expect("scenario");
        let run = campaign.runs.iter().next().expect("one run");
        assert_eq!(format!("{:?}", run.setup), format!("{from_files:?}"));
    }

    #[test]
    fn motor_axes_are_checked_naming_key_and_value() {
        for (extra, want) in [
            ("motor_duty = [0.5, 0.5]", "key `runs.motor_duty[1]` = 0.50; expected a value not in the list already (runs.motor_duty[0] is 0.50"),
            ("motor_duty = [0.5, 1.2]", "key `runs.motor_duty[1]` = 1.2 is out of range; expected a number in (0, 1]"),
            ("motor_duty = [0.0]", "key `runs.motor_duty[0]` = 0 is out of range; expected a number in (0, 1]"),
            ("motor_duty = []", "key `runs.motor_duty` = []; expected at least one duty"),
            ("motor_bound_deg = [30, 180]", "key `runs.motor_bound_deg[1]` = 180 is out of range; expected a number in (0, 180)"),
            ("motor_bound_deg = [30, 30]", "key `runs.motor_bound_deg[1]` = 30; expected a value not in the list already"),
        ] {
            let e = Scenario::from_toml_str(&format!("{RUNS}{extra}\n"), "m.toml")
                .expect_err(extra)
                .to_string();
            assert!(e.starts_with("m.toml: ") && e.contains(want), "{extra}: {e}");
        }
        let s = Scenario::from_toml_str(&format!("{RUNS}motor_duty = [0.4, 0.8]\n"), "m.toml")
            .expect("valid");
        assert_eq!(s.runs.motor_duty, Some(vec![0.4, 0.8]));
    }

    #[test]
    fn each_duty_and_bound_is_a_run_of_its_own_with_that_controller() {
        let tmp = tempfile::tempdir().expect("tmp");
        let p = tmp.path().join("m.toml");
        let text = format!("{RUNS}motor_duty = [0.4, 0.8]\nmotor_bound_deg = [20, 30]\n");
        std::fs::write(&p, text).expect("write");
        let c = Campaign::load(&p).expect("load");
        assert_eq!(c.runs.len(), 2 * 2 * 2 * 2);
        assert_eq!(c.runs.id(0).as_deref(), Some("theta40_d0.40_b20_s1"));
        let r = c
            .runs
            .iter()
            .find(|r| r.id == "theta45_d0.80_b30_s2")
            .expect("run");
        assert_eq!((r.motor_duty, r.motor_bound_deg), (0.8, 30.0));
        let m = &r.setup.boat.controller.motor;
        assert_eq!((m.assist_duty, m.bound_deg), (0.8, 30.0));
        assert_eq!(r.setup.boat.controller.course.theta_deg, 45.0);
        // Without the axes, the ids are as before and the controller file's values hold.
        std::fs::write(&p, RUNS).expect("write");
        let plain = Campaign::load(&p).expect("load");
        assert_eq!(plain.runs.id(0).as_deref(), Some("theta40_s1"));
        let r = plain.runs.get(0).expect("run");
        assert_eq!(r.motor_duty, r.setup.boat.controller.motor.assist_duty);
        // Another duty list is another campaign.
        assert_ne!(plain.fingerprint, c.fingerprint);
    }

    #[test]
    fn the_plan_is_capped_on_the_lists_lengths_naming_file_keys_and_count() {
        let thetas = |n: u32| {
            (1..=n)
                .map(|k| format!("{:.4}", f64::from(k) * 0.0008))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let e = Scenario::from_toml_str(
            &format!(
                "name = \"h\"\n[runs]\ntheta_deg = [{}]\nloops = 1\nrepetitions = 10000\n",
                thetas(101)
            ),
            "h.toml",
        )
        .expect_err("1 010 000 runs")
        .to_string();
        assert!(
            e.starts_with(
                "h.toml: key `runs.theta_deg x runs.repetitions` = 101 x 10000 = 1010000 runs"
            ) && e.contains("expected at most 1000000 runs"),
            "{e}"
        );
        let e = Scenario::from_toml_str(
            &format!(
                "name = \"h\"\n[runs]\ntheta_deg = [40, 41]\nwind_speed_m_s = [{w}]\n\
                 motor_duty = [{d}]\nmotor_bound_deg = [20, 30]\nloops = 1\nseeds = [{s}]\n",
                w = "1, 2, 3",
                d = "0.2, 0.4, 0.6, 0.8, 1.0",
                s = (1..=40_000)
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            "h.toml",
        )
        .expect_err("2 400 000 runs")
        .to_string();
        assert!(
            e.contains(
                "key `runs.theta_deg x runs.wind_speed_m_s x runs.motor_duty x \
                 runs.motor_bound_deg x runs.seeds` = 2 x 3 x 5 x 2 x 40000 = 2400000 runs"
            ),
            "{e}"
        );
        // At the cap: planned, and nothing per run held.
        let c = campaign_of(&format!(
            "name = \"cap\"\n[runs]\ntheta_deg = [{}]\nloops = 1\nrepetitions = 10000\n",
            thetas(100)
        ))
        .expect("at the cap");
        assert_eq!(c.runs.len() as u64, super::MAX_RUNS);
        assert_eq!(c.runs.keys().len(), c.runs.len());
        assert_eq!(c.runs.id(999_999).as_deref(), Some("theta0.08_s10000"));
        assert_eq!(c.runs.id(1_000_000), None);
        assert!(c.runs.get(1_000_000).is_none());
        assert!(std::mem::size_of_val(&c.runs) < 100);
    }

    #[test]
    fn the_lazy_keys_are_the_grid_in_campaign_order() {
        let c = campaign_of(
            "name = \"g\"\n[runs]\ntheta_deg = [45, 40, 50]\nwind_speed_m_s = [1.0, 1.5]\n\
             motor_duty = [0.4, 0.8]\nmotor_bound_deg = [20, 30, 40]\nloops = 1\n\
             seeds = [7, 3]\n",
        )
        .expect("load");
        let mut want = Vec::new();
        for t in [45.0, 40.0, 50.0] {
            for w in [1.0, 1.5] {
                for d in [0.4, 0.8] {
                    for b in [20.0, 30.0, 40.0] {
                        for s in [7, 3] {
                            want.push(super::RunKey::new(t, Some(w), Some(d), Some(b), s));
                        }
                    }
                }
            }
        }
        assert_eq!(c.runs.keys().collect::<Vec<_>>(), want);
        assert_eq!(c.runs.len(), want.len());
        for (i, k) in want.iter().enumerate() {
            assert_eq!(c.runs.key(i).as_ref(), Some(k));
            let r = c.runs.get(i).expect("run");
            assert_eq!(
                (r.id.as_str(), r.theta_deg, r.seed),
                (k.id.as_str(), k.theta_deg, k.seed)
            );
            assert_eq!(
                (r.wind_m_s, r.motor_duty, r.motor_bound_deg),
                (
                    k.wind_m_s.unwrap(),
                    k.motor_duty.unwrap(),
                    k.motor_bound_deg.unwrap()
                )
            );
        }
        assert_eq!(c.runs.iter().count(), want.len());
        // A list of keys instead of the grid (as `optimize` asks).
        let two = c.runs.with_keys(want[3..5].to_vec());
        assert_eq!(two.keys().collect::<Vec<_>>(), want[3..5]);
        assert_eq!(two.id(1), Some(want[4].id.clone()));
        assert_eq!(two.key(2), None);
    }

    #[test]
    fn the_fingerprint_covers_texts_values_map_and_build() {
        let texts = vec![b"name = \"t\"".to_vec()];
        let base = fingerprint(&texts, b"{1}", "map", "0.1.0+aa");
        assert_eq!(base, fingerprint(&texts, b"{1}", "map", "0.1.0+aa"));
        assert_ne!(
            base,
            fingerprint(&[b"name = \"u\"".to_vec()], b"{1}", "map", "0.1.0+aa")
        );
        // A shipped default that changed, with every file the same.
        assert_ne!(base, fingerprint(&texts, b"{2}", "map", "0.1.0+aa"));
        assert_ne!(base, fingerprint(&texts, b"{1}", "map2", "0.1.0+aa"));
        // Another build of the same version.
        assert_ne!(base, fingerprint(&texts, b"{1}", "map", "0.1.0+bb"));
        // Parts are separated: moving a byte from one to the next changes it.
        assert_ne!(
            fingerprint(&texts, b"{1}m", "ap", "0.1.0+aa"),
            fingerprint(&texts, b"{1}", "map", "0.1.0+aa")
        );
    }
}
