//! The scenario file: what a campaign runs, typed and validated.
//!
//! Parsing rejects unknown keys (`deny_unknown_fields`); [`Scenario::validate`] then checks
//! what serde cannot (ranges, windows, topic and service names). Every error names the
//! file, the dotted key, the value and what was expected.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A campaign: the course, the boat, the wind, the runs, the stop rules, the faults and the
/// outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name of the campaign (letters, digits, '-', '_').
    pub name: String,
    /// What the campaign is for.
    #[serde(default)]
    pub description: String,
    /// Which rig runs it: a shipped rig (`emulated`, every service in one process, the
    /// default; `hal-emulated`; `local-processes`; `local-processes-per-service`;
    /// `pi-emulated`; `pi-hil`; `camera-real`) or the path of a rig file. `sailbench
    /// campaign --rig` overrides it.
    #[serde(default = "default_rig")]
    pub rig: String,
    /// How the boat is put back to its start between two runs on a rig with real hardware
    /// (an emulated environment is simply reset).
    #[serde(default)]
    pub between_runs: BetweenRuns,
    /// Parameter files of the boat and its environment (paths relative to the scenario file;
    /// absent = the shipped defaults).
    #[serde(default)]
    pub boat: BoatFiles,
    /// Course geometry: overrides of the controller file's `[course]` keys.
    #[serde(default)]
    pub course: CourseOverrides,
    /// The fans' wind: overrides of the pool file's `[wind]` keys.
    #[serde(default)]
    pub wind: WindOverrides,
    /// The runs: every theta x wind speed x seed.
    pub runs: Runs,
    /// When a run stops besides its loops.
    #[serde(default)]
    pub stop: Stop,
    /// Faults to inject.
    #[serde(default)]
    pub faults: Vec<Fault>,
    /// What each run leaves.
    #[serde(default)]
    pub outputs: Outputs,
}

fn default_rig() -> String {
    "emulated".into()
}

/// Between two runs on a rig with real hardware.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct BetweenRuns {
    /// Wait for the operator to press Enter (after putting the boat at its start).
    pub wait_for_operator: bool,
    /// Then wait this long for the water to settle, s.
    pub settle_s: f64,
}

/// Parameter files, relative to the scenario file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BoatFiles {
    /// Directory with the physics files `boat.toml` and `pool.toml`.
    pub physics_dir: Option<String>,
    /// Controller file (`[pid]`, `[motor]`, `[course]`).
    pub controller: Option<String>,
    /// Forward-force map CSV (absent: generated from the physics, as `sailbench forcemap`).
    pub force_map: Option<String>,
    /// Electrical model (`[load]`, `[battery]`, `[ina219]`).
    pub electrical: Option<String>,
    /// Onboard sensors (compass, servos).
    pub sensors: Option<String>,
    /// STAr cameras.
    pub star: Option<String>,
}

/// Course keys to override; each one as in the controller file's `[course]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CourseOverrides {
    /// Left bar x, m.
    pub left_bar_x_m: Option<f64>,
    /// Middle bar x, m.
    pub middle_bar_x_m: Option<f64>,
    /// Right bar x, m.
    pub right_bar_x_m: Option<f64>,
    /// Upper bar y, m.
    pub upper_bar_y_m: Option<f64>,
    /// Lower bar y, m.
    pub lower_bar_y_m: Option<f64>,
    /// Start point x, m.
    pub start_x_m: Option<f64>,
    /// Start point y, m.
    pub start_y_m: Option<f64>,
}

/// Wind keys to override; each one as in the pool file's `[wind]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WindOverrides {
    /// Mean wind speed, m/s (a `runs.wind_speed_m_s` list overrides it per run).
    pub mean_speed_m_s: Option<f64>,
    /// Std dev of the speed gusts, m/s.
    pub gust_speed_sigma_m_s: Option<f64>,
    /// Std dev of the direction gusts, degrees.
    pub gust_direction_sigma_deg: Option<f64>,
}

/// The runs of the campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Runs {
    /// Close-hauled heading angles theta, degrees, each in (0, 90).
    pub theta_deg: Vec<f64>,
    /// Loops per run.
    #[serde(default = "default_loops")]
    pub loops: u32,
    /// Seeds of the noise (one run per seed); exclusive with `repetitions`.
    pub seeds: Option<Vec<u64>>,
    /// Number of repetitions, seeds 1..=n; exclusive with `seeds`.
    pub repetitions: Option<u32>,
    /// Wind speeds to sweep, m/s (absent: the one of `[wind]` or the pool file).
    pub wind_speed_m_s: Option<Vec<f64>>,
    /// Duties of the tack-assist motor to sweep, each in (0, 1] (absent: the controller
    /// file's `[motor] assist_duty`). `sailbench optimize` searches between the smallest and
    /// the largest when the list has more than one.
    pub motor_duty: Option<Vec<f64>>,
    /// Switch-off bounds of the tack-assist motor to sweep, degrees, each in (0, 180): the
    /// motor runs while |heading error| > bound (absent: the controller file's
    /// `[motor] bound_deg`).
    pub motor_bound_deg: Option<Vec<f64>>,
}

fn default_loops() -> u32 {
    5
}

/// Stop rules.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Stop {
    /// Sim time limit of a run, s.
    pub time_limit_s: f64,
    /// Stop a run at its first wall contact.
    pub stop_on_left_pool: bool,
    /// Below this speed, close-hauled and out of a tack, the boat counts as stalled, m/s.
    pub stall_speed_m_s: f64,
    /// Stop a run stalled this long without a break, s (absent: never).
    pub stall_timeout_s: Option<f64>,
}

impl Default for Stop {
    fn default() -> Self {
        Self {
            time_limit_s: 900.0,
            stop_on_left_pool: false,
            stall_speed_m_s: sailbench_rigs::ReportOptions::default().stall_speed_m_s,
            stall_timeout_s: None,
        }
    }
}

/// Which runs a fault applies to (absent: all).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Only {
    /// Only runs at these thetas.
    pub theta_deg: Option<Vec<f64>>,
    /// Only runs with these seeds.
    pub seeds: Option<Vec<u64>>,
}

/// One fault.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Fault {
    /// Cameras deliver no fix from `from_s` to `until_s`.
    CameraBlackout {
        /// Start, sim s.
        from_s: f64,
        /// End, sim s.
        until_s: f64,
        /// Cameras going dark, 0-5 (absent or empty: all).
        #[serde(default)]
        cameras: Vec<u8>,
        /// Which runs.
        #[serde(default)]
        only: Only,
    },
    /// The compass bias jumps by `bias_deg` at `at_s`.
    CompassBiasStep {
        /// Time of the step, sim s.
        at_s: f64,
        /// Size of the step, degrees.
        bias_deg: f64,
        /// Which runs.
        #[serde(default)]
        only: Only,
    },
    /// A scripted gust (raised cosine over its duration).
    Gust {
        /// Start, sim s.
        start_s: f64,
        /// Duration, s.
        duration_s: f64,
        /// Peak speed change, m/s.
        #[serde(default)]
        speed_delta_m_s: f64,
        /// Peak direction change, degrees.
        #[serde(default)]
        direction_delta_deg: f64,
        /// Which runs.
        #[serde(default)]
        only: Only,
    },
    /// Messages of `topic` are lost with probability `rate` (at every subscriber).
    MessageDrop {
        /// Topic name, as `sailbench topics` lists it.
        topic: String,
        /// Loss probability, 0 to 1.
        rate: f64,
        /// Start, sim s.
        #[serde(default)]
        from_s: f64,
        /// End, sim s (absent: the end of the run).
        until_s: Option<f64>,
        /// Which runs.
        #[serde(default)]
        only: Only,
    },
    /// A service stops at `at_s` (killed).
    KillService {
        /// Service name, one of the rig's services.
        service: String,
        /// Time it dies, sim s.
        at_s: f64,
        /// Which runs.
        #[serde(default)]
        only: Only,
    },
}

impl Fault {
    /// The run filter.
    pub fn only(&self) -> &Only {
        match self {
            Fault::CameraBlackout { only, .. }
            | Fault::CompassBiasStep { only, .. }
            | Fault::Gust { only, .. }
            | Fault::MessageDrop { only, .. }
            | Fault::KillService { only, .. } => only,
        }
    }

    /// The kind as written in the file.
    pub fn kind(&self) -> &'static str {
        match self {
            Fault::CameraBlackout { .. } => "camera_blackout",
            Fault::CompassBiasStep { .. } => "compass_bias_step",
            Fault::Gust { .. } => "gust",
            Fault::MessageDrop { .. } => "message_drop",
            Fault::KillService { .. } => "kill_service",
        }
    }
}

/// What each run leaves besides its record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Outputs {
    /// Keep the time series (pose, heading, rudder, sail, motors, power, energy).
    pub series: bool,
    /// Rows per second of sim time in the series.
    pub series_rate_hz: f64,
    /// Record every topic of each run to `runs/<id>/run.mcap` (Foxglove opens it;
    /// `sailbench log check` reads it).
    pub record: bool,
}

impl Default for Outputs {
    fn default() -> Self {
        Self {
            series: true,
            series_rate_hz: 5.0,
            record: true,
        }
    }
}
