//! The table of the environment's emulated sensors: each one's service name, its own noise
//! stream and how it is built from a run's setup. The bench's registry, its rig files and
//! their layouts take every environment sensor from [`SENSORS`], so a new emulated sensor
//! is its model (in `sailbench-sensors`), its service here and one row of this table.

use sailbench_bus::{BusError, Node, Service};
use sailbench_sensors::{ElectricalParams, SensorsParams, StarParams};

use crate::{Blackout, CompassService, PowerModuleService, StarService};

/// What an emulated sensor is built from: the run's parameter files and faults.
#[derive(Debug, Clone, Copy)]
pub struct SensorSetup<'a> {
    /// Compass and servos (`params/sensors.toml`).
    pub sensors: &'a SensorsParams,
    /// STAr cameras (`params/star.toml`).
    pub star: &'a StarParams,
    /// Electrical model, battery, INA219 (`params/electrical.toml`).
    pub electrical: &'a ElectricalParams,
    /// Windows in which the cameras deliver no fix (a fault).
    pub camera_blackouts: &'a [Blackout],
}

/// Builds a sensor's service on a node from the run's setup and the sensor's own seed.
pub type BuildSensor = fn(&Node, &SensorSetup<'_>, u64) -> Result<Box<dyn Service>, BusError>;

/// One emulated sensor of the boat or the pool.
#[derive(Debug, Clone, Copy)]
pub struct EmulatedSensor {
    /// Its service name (rig files, scenarios, node names, the CLI).
    pub name: &'static str,
    /// What it emulates, one line.
    pub doc: &'static str,
    /// Its noise stream: its seed is the run's seed plus this (every sensor its own, so a
    /// new sensor leaves the streams of the others as they are).
    pub stream: u64,
    /// Whether a real counterpart can take its place (`impl = "real"` in a rig file).
    pub has_real: bool,
    /// Whether the Pi's device service drives the same hardware and replaces it.
    pub replaced_by_devices: bool,
    /// Builds its service.
    pub build: BuildSensor,
}

impl EmulatedSensor {
    /// Whether a rig carries it without naming it: a sensor with no other counterpart (no
    /// real one, no device service's twin) has one way to be on the rig, beside the physics
    /// it reads; the others are placed by the rig file, which chooses their counterpart.
    pub fn in_every_rig(&self) -> bool {
        !self.has_real && !self.replaced_by_devices
    }

    /// Its seed in a run of `run_seed`.
    pub fn seed(&self, run_seed: u64) -> u64 {
        run_seed.wrapping_add(self.stream)
    }
}

/// Every emulated sensor, in the order a run steps them (after the physics and the
/// actuators, before the boat's controllers).
pub const SENSORS: &[EmulatedSensor] = &[
    EmulatedSensor {
        name: "compass",
        doc: "Emulated BNO055 compass",
        stream: 1,
        has_real: false,
        replaced_by_devices: true,
        build: |node, s, seed| {
            Ok(Box::new(CompassService::new(
                node,
                s.sensors.compass,
                seed,
            )?))
        },
    },
    EmulatedSensor {
        name: "star",
        doc: "STAr camera emulator (the real STAr PC's link with `impl = \"real\"`)",
        stream: 2,
        has_real: true,
        replaced_by_devices: false,
        build: |node, s, seed| {
            Ok(Box::new(
                StarService::new(node, s.star.clone(), seed)?
                    .with_blackouts(s.camera_blackouts.to_vec()),
            ))
        },
    },
    EmulatedSensor {
        name: "power-module",
        doc: "Emulated current-voltage module",
        stream: 3,
        has_real: false,
        replaced_by_devices: true,
        build: |node, s, seed| Ok(Box::new(PowerModuleService::new(node, s.electrical, seed)?)),
    },
    EmulatedSensor {
        name: "wind-vane",
        doc: "Emulated masthead wind vane (apparent wind angle)",
        stream: 4,
        has_real: false,
        replaced_by_devices: false,
        build: |node, _, seed| {
            let vane = sailbench_sensors::wind_vane::WindVaneParams::default();
            Ok(Box::new(crate::WindVaneService::new(node, vane, seed)?))
        },
    },
];

/// The sensor of that name.
pub fn sensor(name: &str) -> Option<&'static EmulatedSensor> {
    SENSORS.iter().find(|s| s.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_bus::Bus;
    use sailbench_sensors::ShippedFile;

    #[test]
    fn names_and_noise_streams_are_unique_and_every_sensor_builds() {
        for (i, a) in SENSORS.iter().enumerate() {
            for b in &SENSORS[i + 1..] {
                assert_ne!(a.name, b.name);
                assert_ne!(a.stream, b.stream, "{} and {}", a.name, b.name);
            }
            // Stream 0 is the physics' (the run's seed itself).
            assert_ne!(a.stream, 0, "{}", a.name);
            assert_eq!(sensor(a.name).map(|s| s.name), Some(a.name));
        }
        assert!(sensor("warp").is_none());
        let (sensors, star, electrical) = (
            SensorsParams::shipped(),
            StarParams::shipped(),
            ElectricalParams::shipped(),
        );
        let setup = SensorSetup {
            sensors: &sensors,
            star: &star,
            electrical: &electrical,
            camera_blackouts: &[],
        };
        let bus = Bus::in_process();
        for s in SENSORS {
            let node = Node::new(&bus, s.name).expect("node");
            (s.build)(&node, &setup, s.seed(7)).unwrap_or_else(|e| panic!("{}: {e}", s.name));
            let (publishes, _, _) = node.masks();
            assert_ne!(publishes, 0, "{} publishes nothing", s.name);
        }
    }

    #[test]
    fn the_sensors_with_a_counterpart_are_placed_by_the_rig() {
        let placed: Vec<&str> = SENSORS
            .iter()
            .filter(|s| !s.in_every_rig())
            .map(|s| s.name)
            .collect();
        assert_eq!(placed, ["compass", "star", "power-module"]);
        assert_eq!(sensor("compass").map(|s| s.seed(10)), Some(11));
    }
}
