//! The one registry of the bench's services: every service a rig file, a scenario, a layout
//! or `sailbench node` may name, how it is built, which machine it belongs on, and whether
//! it has a real counterpart.
//!
//! The environment's emulated sensors come from its table (`sailbench_env::SENSORS`: name,
//! noise stream, builder); every other service is a row of the `services!` table here
//! (and its builder arm). The rig files, the layouts, the in-process runner and
//! `sailbench node` all read these two tables, so a new emulated sensor needs no edit here.

use sailbench_boat::{CourseService, MotorService, PowerService, RudderService, SailService};
use sailbench_bus::{Node, Service};
use sailbench_env::{ActuatorService, EmulatedSensor, PhysicsService, SensorSetup, SENSORS};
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

/// A service of the bench: its place in the stepping order ([`ALL`]), which runs through
/// the services before the sensors, the environment's sensors (`sailbench_env::SENSORS`,
/// in their table's order) and the services after them. Ordered by that rank.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ServiceKind(u8);

/// One table of the services other than the environment's sensors: the constant, its
/// name, its role, in stepping order, before (`head`) and after (`tail`) the sensors; with
/// the constants of the sensors the bench names in code. [`ALL`], [`ServiceKind::name`]
/// and [`ServiceKind::role`] are made from it and the sensor table, so a new service is
/// one row (and its builder arm), a new sensor one row of the sensor table.
macro_rules! services {
    (
        head { $($(#[$hdoc:meta])* $head:ident = $hname:literal, $hrole:ident;)* }
        sensors { $($(#[$sdoc:meta])* $sensor:ident = $sname:literal;)* }
        tail { $($(#[$tdoc:meta])* $tail:ident = $tname:literal, $trole:ident;)* }
    ) => {
        const HEAD: &[(&str, Role)] = &[$(($hname, Role::$hrole)),*];
        const TAIL: &[(&str, Role)] = &[$(($tname, Role::$trole)),*];

        // The constants stand for what were the variants of an enum; code across the bench
        // matches on them by those names.
        #[allow(non_upper_case_globals)]
        impl ServiceKind {
            $($(#[$hdoc])* pub const $head: Self = Self::named($hname);)*
            $($(#[$sdoc])* pub const $sensor: Self = Self::named($sname);)*
            $($(#[$tdoc])* pub const $tail: Self = Self::named($tname);)*
        }
    };
}

services! {
    head {
        /// Boat and pool physics, wind, walls (environment).
        Physics = "physics", Environment;
        /// Emulated servos and ESCs: commands to actuator states (environment).
        Actuators = "actuators", Environment;
    }
    sensors {
        /// Emulated BNO055 compass (environment).
        Compass = "compass";
        /// STAr camera emulator, or with `impl = "real"` the link to the real STAr PC.
        Star = "star";
        /// Emulated current-voltage module (environment).
        PowerModule = "power-module";
    }
    tail {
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
        /// traits (their emulated twins fed by the environment, or the real drivers), with
        /// the failsafe. Replaces `actuators`, `compass` and `power-module`.
        Devices = "devices", Device;
        /// The run report: loops, energy, stop rules, time series.
        Report = "report", Observer;
        /// The MCAP recorder of every topic.
        Recorder = "recorder", Observer;
    }
}

/// How many services there are.
const COUNT: usize = HEAD.len() + SENSORS.len() + TAIL.len();
const _: () = assert!(COUNT <= u8::MAX as usize);

/// Every service's name and role, in stepping order.
const TABLE: [(&str, Role); COUNT] = {
    let mut t = [("", Role::Observer); COUNT];
    let mut i = 0;
    while i < COUNT {
        t[i] = if i < HEAD.len() {
            HEAD[i]
        } else if i - HEAD.len() < SENSORS.len() {
            (SENSORS[i - HEAD.len()].name, Role::Environment)
        } else {
            TAIL[i - HEAD.len() - SENSORS.len()]
        };
        i += 1;
    }
    t
};

/// Every service, in the order an in-process runner steps them (any order gives the same
/// run: a step sees only earlier steps' messages; a fixed order keeps runs comparable).
pub const ALL: &[ServiceKind] = &{
    let mut a = [ServiceKind(0); COUNT];
    let mut i = 0;
    while i < COUNT {
        a[i] = ServiceKind(i as u8);
        i += 1;
    }
    a
};

impl ServiceKind {
    /// The service of that name, at compile time (a name no table holds does not compile).
    const fn named(name: &str) -> Self {
        let mut i = 0;
        while i < COUNT {
            if eq(TABLE[i].0.as_bytes(), name.as_bytes()) {
                return Self(i as u8);
            }
            i += 1;
        }
        panic!("a service name that no table of the registry holds")
    }

    /// Its name in rig files, scenarios, node names and the CLI.
    pub fn name(self) -> &'static str {
        TABLE[usize::from(self.0)].0
    }

    /// Its role in a run.
    pub const fn role(self) -> Role {
        TABLE[self.0 as usize].1
    }

    /// The environment's emulated sensor it is, if it is one.
    pub fn sensor(self) -> Option<&'static EmulatedSensor> {
        SENSORS.get(usize::from(self.0).checked_sub(HEAD.len())?)
    }
}

const fn eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

impl std::fmt::Debug for ServiceKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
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
        self == Self::Devices || self.sensor().is_some_and(|s| s.has_real)
    }

    /// The emulators the device service replaces (they would drive the same hardware).
    pub fn replaced_by_devices(self) -> bool {
        self == Self::Actuators || self.sensor().is_some_and(|s| s.replaced_by_devices)
    }

    /// Whether it steps with the lockstep clock (the real STAr link publishes as datagrams
    /// arrive and is no participant).
    pub fn participates(self, real: bool) -> bool {
        !(self == Self::Star && real)
    }

    /// Its rank in [`ALL`], the stepping order.
    pub fn rank(self) -> usize {
        usize::from(self.0)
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

/// The seed of a run's compass noise, from the run's seed (what `sailbench polar` uses too,
/// so its legs hear the compass a run of the same seed hears).
pub fn compass_seed(run_seed: u64) -> u64 {
    ServiceKind::Compass
        .sensor()
        .map_or(run_seed, |c| c.seed(run_seed))
}

/// Builds the emulated (or, for `report`/`recorder`, the only) implementation of `kind`
/// on `node` for the run `setup`; an environment sensor through its row of the sensor
/// table, with its own seed. The real device service and the real STAr link are built
/// by their own entry points (`devices::real_devices`, `sailbench star-link`).
pub fn build(
    kind: ServiceKind,
    node: &Node,
    setup: &EmulationSetup,
    plan: &crate::RunPlan,
    opts: &BuildOptions,
) -> Result<Box<dyn Service>, SailError> {
    let s = setup.seed;
    if let Some(sensor) = kind.sensor() {
        let env = SensorSetup {
            sensors: &setup.sensors,
            star: &setup.star,
            electrical: &setup.electrical,
            camera_blackouts: &setup.faults.camera_blackouts,
        };
        return Ok((sensor.build)(node, &env, sensor.seed(s))?);
    }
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
                crate::ReportService::new(node, plan.loops, &c.course, setup.seed, out)?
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
        _ => {
            return Err(SailError::Setup(format!(
                "the service `{kind}` has no builder"
            )))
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
        // Physics and actuators, every environment sensor, the five boat services.
        assert_eq!(EMULATED_BENCH.len(), 2 + SENSORS.len() + BOAT.len());
        assert_eq!(
            EMULATED_BENCH[..5]
                .iter()
                .map(|k| k.name())
                .collect::<Vec<_>>(),
            ["physics", "actuators", "compass", "star", "power-module"]
        );
        for (k, s) in EMULATED_BENCH[2..].iter().zip(SENSORS) {
            assert_eq!(k.sensor().map(|x| x.name), Some(s.name));
            assert_eq!(k.role(), Role::Environment);
        }
        assert_eq!(compass_seed(10), 11);
        assert!(!ServiceKind::Star.participates(true));
        assert!(ServiceKind::Star.participates(false));
    }
}
