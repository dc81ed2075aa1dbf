//! The one registry of the bench's services: every service a rig file, a scenario, a layout
//! or `sailbench node` may name, how it is built, which machine it belongs on, and whether
//! it has a real counterpart.
//!
//! Adding a service means adding a variant here (and its builder arm): the rig files, the
//! layouts, the in-process runner and `sailbench node` all read this table.

use sailbench_boat::{CourseService, MotorService, PowerService, RudderService, SailService};
use sailbench_bus::{Node, Service};
use sailbench_env::{
    ActuatorService, CompassService, PhysicsService, PowerModuleService, StarService,
};
use sailbench_physics::BoatState;

use crate::emulation::{EmulationSetup, Members, SailError};
use crate::rig::Side;

/// What a service is to the bench: its place in a run, from which the lists below follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The emulated world and its devices: physics, the emulated servos, ESCs, compass,
    /// cameras and power module.
    Environment,
    /// The boat's controllers, which a replayed environment drives.
    Boat,
    /// The Pi's device service, which stands for the device emulators.
    Device,
    /// What watches a run without acting in it: the report and the recorder.
    Observer,
}

/// One table of the services: the variant, its name, its role, in stepping order. The enum,
/// [`ALL`], [`ServiceKind::name`] and [`ServiceKind::role`] are all made from it, so a new
/// service is one row (and its builder arm).
macro_rules! services {
    ($($(#[$doc:meta])* $variant:ident = $name:literal, $role:ident;)*) => {
        /// A service of the bench.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum ServiceKind {
            $($(#[$doc])* $variant,)*
        }

        /// Every service, in the order an in-process runner steps them (any order gives the
        /// same run: a step sees only earlier steps' messages; a fixed order keeps runs
        /// comparable).
        pub const ALL: &[ServiceKind] = &[$(ServiceKind::$variant),*];

        impl ServiceKind {
            /// Its name in rig files, scenarios, node names and the CLI.
            pub fn name(self) -> &'static str {
                match self {
                    $(Self::$variant => $name,)*
                }
            }

            /// Its role in a run.
            pub const fn role(self) -> Role {
                match self {
                    $(Self::$variant => Role::$role,)*
                }
            }
        }
    };
}

services! {
    /// Boat and pool physics, wind, walls (environment).
    Physics = "physics", Environment;
    /// Emulated servos and ESCs: commands to actuator states (environment).
    Actuators = "actuators", Environment;
    /// Emulated BNO055 compass (environment).
    Compass = "compass", Environment;
    /// STAr camera emulator, or with `impl = "real"` the link to the real STAr PC.
    Star = "star", Environment;
    /// Emulated current-voltage module (environment).
    PowerModule = "power-module", Environment;
    /// Course controller: legs, bars, tacks (the PC).
    Course = "course", Boat;
    /// Rudder PID.
    Rudder = "rudder", Boat;
    /// Sail chooser over the force map.
    Sail = "sail", Boat;
    /// Tack-assist motors.
    Motor = "motor", Boat;
    /// Power sensing and the energy integrator.
    Power = "power", Boat;
    /// The Pi's device service: the servos, ESCs, INA219 and BNO055 behind the hardware
    /// traits (their emulated twins fed by the environment, or the real drivers), with the
    /// failsafe. Replaces `actuators`, `compass` and `power-module`.
    Devices = "devices", Device;
    /// The run report: loops, energy, stop rules, time series.
    Report = "report", Observer;
    /// The MCAP recorder of every topic.
    Recorder = "recorder", Observer;
}

/// The services of [`ALL`] with a role in `roles`, in stepping order: the first `.1` of `.0`.
const fn pick(roles: &[Role]) -> ([ServiceKind; ALL.len()], usize) {
    let mut out = [ServiceKind::Physics; ALL.len()];
    let (mut i, mut n) = (0, 0);
    while i < ALL.len() {
        if has(roles, ALL[i].role()) {
            out[n] = ALL[i];
            n += 1;
        }
        i += 1;
    }
    (out, n)
}

const fn has(roles: &[Role], role: Role) -> bool {
    let mut i = 0;
    while i < roles.len() {
        if roles[i] as u8 == role as u8 {
            return true;
        }
        i += 1;
    }
    false
}

const BENCH: ([ServiceKind; ALL.len()], usize) = pick(&[Role::Environment, Role::Boat]);
const BOAT_ONLY: ([ServiceKind; ALL.len()], usize) = pick(&[Role::Boat]);

/// The emulated bench without the Pi's device service: environment, device emulators and
/// boat services (what `sailbench sail` and the `emulated` rig run).
pub const EMULATED_BENCH: &[ServiceKind] = BENCH.0.split_at(BENCH.1).0;

/// The boat-side controllers (course, rudder, sail, motor, power), the services a replayed
/// environment drives.
pub const BOAT: &[ServiceKind] = BOAT_ONLY.0.split_at(BOAT_ONLY.1).0;

impl ServiceKind {
    /// The service of that name.
    pub fn from_name(name: &str) -> Option<Self> {
        ALL.iter().copied().find(|k| k.name() == name)
    }

    /// The names of every service, comma separated (for error messages and help).
    pub fn names() -> String {
        ALL.iter().map(|k| k.name()).collect::<Vec<_>>().join(", ")
    }

    /// Where it runs on the real rig: the Pi drives the devices, the PC runs the rest.
    pub fn home(self) -> Side {
        match self {
            Self::Devices => Side::Pi,
            _ => Side::Pc,
        }
    }

    /// Whether it has a real counterpart (`impl = "real"` in a rig file).
    pub fn has_real(self) -> bool {
        matches!(self, Self::Devices | Self::Star)
    }

    /// The emulators the device service replaces (they would drive the same hardware).
    pub fn replaced_by_devices(self) -> bool {
        matches!(self, Self::Actuators | Self::Compass | Self::PowerModule)
    }

    /// Whether it steps with the lockstep clock (the real STAr link publishes as datagrams
    /// arrive and is no participant).
    pub fn participates(self, real: bool) -> bool {
        !(self == Self::Star && real)
    }

    /// Its rank in [`ALL`], the stepping order.
    pub fn rank(self) -> usize {
        ALL.iter().position(|k| *k == self).unwrap_or(usize::MAX)
    }
}

impl std::fmt::Display for ServiceKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ServiceKind {
    type Err = SailError;
    fn from_str(s: &str) -> Result<Self, SailError> {
        Self::from_name(s).ok_or_else(|| SailError::Unknown(s.to_string()))
    }
}

/// How the emulated or real counterpart of a service is built beyond the run's setup.
#[derive(Debug, Clone, Default)]
pub struct BuildOptions {
    /// The device service's failsafe: safe state after this long without a command, ns
    /// (None: the device crate's default).
    pub failsafe_timeout_ns: Option<u64>,
    /// The report writes the run record (and its series) here.
    pub report_dir: Option<std::path::PathBuf>,
    /// The recorder writes the MCAP file here.
    pub mcap: Option<std::path::PathBuf>,
    /// The recorder notes this wall-clock start of the run (Unix ns, read by the command).
    pub wall_clock_start_unix_ns: Option<u64>,
}

/// The services of one process, as a process runs them: ordered by rank, with the
/// recorder added when the run is recorded (`opts.mcap`), each on a node of its own on
/// `bus`. `devices` builds the device service (real or emulated: its caller knows which);
/// every other kind comes from [`build`]. `sailbench node` and the runner, for the process
/// it hosts, both build through here.
pub fn build_process<E: From<SailError> + From<sailbench_bus::BusError>>(
    bus: &sailbench_bus::Bus,
    kinds: &[ServiceKind],
    setup: &EmulationSetup,
    plan: &crate::RunPlan,
    opts: &BuildOptions,
    mut devices: impl FnMut(&Node) -> Result<Box<dyn Service>, E>,
) -> Result<Members, E> {
    let mut kinds = kinds.to_vec();
    if opts.mcap.is_some() && !kinds.contains(&ServiceKind::Recorder) {
        kinds.push(ServiceKind::Recorder);
    }
    kinds.sort_by_key(|k| k.rank());
    let mut members: Members = Vec::with_capacity(kinds.len());
    for kind in kinds {
        let node = Node::new(bus, kind.name())?;
        let svc = if kind == ServiceKind::Devices {
            devices(&node)?
        } else {
            build(kind, &node, setup, plan, opts)?
        };
        members.push((node, svc));
    }
    Ok(members)
}

/// Builds the emulated (or, for `report`/`recorder`, the only) implementation of `kind`
/// on `node` for the run `setup`. The real device service and the real STAr link are built
/// The seed of a run's compass noise, from the run's seed (what `sailbench polar` uses too,
/// so its legs hear the compass a run of the same seed hears).
pub fn compass_seed(run_seed: u64) -> u64 {
    run_seed.wrapping_add(1)
}

/// by their own entry points (`devices::real_devices`, `sailbench star-link`).
pub fn build(
    kind: ServiceKind,
    node: &Node,
    setup: &EmulationSetup,
    plan: &crate::RunPlan,
    opts: &BuildOptions,
) -> Result<Box<dyn Service>, SailError> {
    let s = setup.seed;
    let c = &setup.boat.controller;
    Ok(match kind {
        ServiceKind::Physics => {
            let co = &c.course;
            let start = BoatState::at_rest(co.start_x_m, co.start_y_m, co.wind_from_deg + 90.0);
            Box::new(
                PhysicsService::new(node, setup.physics, s, start)?
                    .with_gusts(setup.faults.gusts.clone()),
            )
        }
        ServiceKind::Actuators => Box::new(ActuatorService::new(node, &setup.sensors)?),
        ServiceKind::Compass => Box::new(CompassService::new(
            node,
            setup.sensors.compass,
            compass_seed(s),
        )?),
        ServiceKind::Star => Box::new(
            StarService::new(node, setup.star.clone(), s.wrapping_add(2))?
                .with_blackouts(setup.faults.camera_blackouts.clone()),
        ),
        ServiceKind::PowerModule => Box::new(PowerModuleService::new(
            node,
            &setup.electrical,
            s.wrapping_add(3),
        )?),
        ServiceKind::Course => Box::new(CourseService::new(node, c.course.clone())?),
        ServiceKind::Rudder => Box::new(RudderService::new(node, c.pid.clone())?),
        ServiceKind::Sail => Box::new(SailService::new(
            node,
            setup.boat.sail.clone(),
            c.course.wind_from_deg,
        )?),
        ServiceKind::Motor => Box::new(MotorService::new(node, c.motor.clone())?),
        ServiceKind::Power => Box::new(PowerService::new(node, true)?),
        ServiceKind::Devices => Box::new(crate::devices::emulated_devices(
            node,
            setup,
            opts.failsafe_timeout_ns
                .unwrap_or(sailbench_devices::DEFAULT_COMMAND_TIMEOUT_NS),
        )?),
        ServiceKind::Report => {
            let out = opts.report_dir.as_ref().map(|d| d.join(crate::RECORD_FILE));
            Box::new(
                crate::ReportService::new(node, plan.loops, c.course.theta_deg, setup.seed, out)?
                    .with_options(plan.report),
            )
        }
        ServiceKind::Recorder => {
            let Some(path) = &opts.mcap else {
                return Err(SailError::Setup(
                    "the recorder needs a file to write (--mcap)".into(),
                ));
            };
            Box::new(sailbench_recorder::RecorderService::create(
                node,
                path,
                sailbench_recorder::RecorderOptions {
                    wall_clock_start_unix_ns: opts.wall_clock_start_unix_ns,
                    ..sailbench_recorder::RecorderOptions::default()
                },
            )?)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_are_unique() {
        for k in ALL {
            assert_eq!(ServiceKind::from_name(k.name()), Some(*k));
        }
        let mut names: Vec<&str> = ALL.iter().map(|k| k.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), ALL.len());
        assert!(ServiceKind::from_name("warp").is_none());
        let e = "warp".parse::<ServiceKind>().expect_err("unknown");
        assert!(e.to_string().contains("warp") && e.to_string().contains("power-module"));
    }

    #[test]
    fn the_emulated_bench_is_the_stepping_order_without_devices() {
        let mut v = EMULATED_BENCH.to_vec();
        v.sort_by_key(|k| k.rank());
        assert_eq!(v, EMULATED_BENCH);
        assert!(!EMULATED_BENCH.contains(&ServiceKind::Devices));
        assert!(
            EMULATED_BENCH
                .iter()
                .filter(|k| k.replaced_by_devices())
                .count()
                == 3
        );
        assert_eq!(ServiceKind::Devices.home(), Side::Pi);
        let boat: Vec<&str> = BOAT.iter().map(|k| k.name()).collect();
        assert_eq!(boat, ["course", "rudder", "sail", "motor", "power"]);
        // The lists follow the roles: every environment and boat service is on the bench,
        // nothing else is.
        for k in ALL {
            let on_bench = matches!(k.role(), Role::Environment | Role::Boat);
            assert_eq!(EMULATED_BENCH.contains(k), on_bench, "{k}");
            assert_eq!(BOAT.contains(k), k.role() == Role::Boat, "{k}");
        }
        assert_eq!(EMULATED_BENCH.len(), 10);
        assert!(!ServiceKind::Star.participates(true));
        assert!(ServiceKind::Star.participates(false));
    }
}
