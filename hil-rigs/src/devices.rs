//! The boat side's device process: the Pi's device service (real drivers or their emulated
//! twins fed by the environment), its failsafe, and the watch on the link to the PC.

use sailbench_bus::link::{LinkEvent, LinkWatch};
use sailbench_bus::{BusError, Node, Service, ServiceError, StepCtx};
use sailbench_devices::{CommandSources, DeviceService, Devices, EmulatedFeed, TripReason};
use sailbench_hal::{Compass, Motors, PowerMonitor, RudderServos, SailServo};

use crate::EmulationSetup;

/// The device service with its feed (emulated twins only) and its link watch.
pub struct BoatDevices<R, S, M, P, C> {
    feed: Option<EmulatedFeed>,
    dev: DeviceService<R, S, M, P, C>,
    watch: Watch,
}

/// What the device process watches beside the device service, whatever its drivers: the
/// link to the PC, and the foreign commands it has reported.
#[derive(Default)]
struct Watch {
    link: Option<(LinkWatch, String)>,
    /// Foreign (topic, source) pairs already reported.
    reported: std::collections::BTreeSet<(&'static str, u32, u64)>,
}

impl Watch {
    /// Whether the watched peer has vanished since the last call (its latest event is a
    /// loss), which is printed.
    fn link_lost(&mut self) -> bool {
        let Some((watch, peer)) = &self.link else {
            return false;
        };
        let mut lost = None;
        while let Some(ev) = watch.try_next() {
            match ev {
                LinkEvent::Down { process, zid } if &process == peer => lost = Some(zid),
                LinkEvent::Up { process, .. } if &process == peer => lost = None,
                _ => {}
            }
        }
        if let Some(zid) = &lost {
            println!("devices: link to '{peer}' ({zid}) lost");
        }
        lost.is_some()
    }

    /// Prints each (topic, source) of `foreign` whose commands were ignored: at the first,
    /// and as the count passes each power of ten.
    fn report_foreign(&mut self, foreign: &std::collections::BTreeMap<(&'static str, u32), u64>) {
        for (&(topic, source), &n) in foreign {
            // The first one, then at 10, 100, ... so the count shows while it goes on.
            let step = 10u64.pow(n.max(1).ilog10());
            if self.reported.insert((topic, source, step)) {
                println!(
                    "devices: ignored {n} {topic} command(s) from source {source:08x} so far: not the rig's controller"
                );
            }
        }
    }
}

/// The sources the boat's devices obey: the rig's rudder, sail and motor controllers (the
/// registry's services of those names, on the PC).
pub fn controller_sources() -> CommandSources {
    use crate::registry::ServiceKind;
    CommandSources::named(
        ServiceKind::Rudder.name(),
        ServiceKind::Sail.name(),
        ServiceKind::Motor.name(),
    )
}

impl<R, S, M, P, C> std::fmt::Debug for BoatDevices<R, S, M, P, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BoatDevices").finish_non_exhaustive()
    }
}

impl<R, S, M, P, C> BoatDevices<R, S, M, P, C> {
    /// Engages the failsafe when the process `peer` (the PC's clock and router) vanishes
    /// from `watch`.
    pub fn watch_link(mut self, watch: LinkWatch, peer: &str) -> Self {
        self.watch.link = Some((watch, peer.to_string()));
        self
    }
}

fn report(trip: Option<(TripReason, u64)>) {
    if let Some((reason, stale_ns)) = trip {
        println!(
            "devices: failsafe engaged ({}) {:.1} ms after the last command: motors off, rudders middle, sail eased",
            reason.name(),
            stale_ns as f64 / 1e6
        );
    }
}

impl<R, S, M, P, C> Service for BoatDevices<R, S, M, P, C>
where
    R: RudderServos + Send,
    S: SailServo + Send,
    M: Motors + Send,
    P: PowerMonitor + Send,
    C: Compass + Send,
{
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        if self.watch.link_lost() {
            report(self.dev.link_lost(ctx.now_ns)?);
        }
        if let Some(feed) = &mut self.feed {
            feed.step(ctx)?;
        }
        let before = self.dev.failsafe().trips();
        self.dev.step(ctx)?;
        if self.dev.failsafe().trips() > before {
            report(self.dev.last_trip());
        }
        self.watch.report_foreign(self.dev.foreign_commands());
        Ok(())
    }

    fn idle(&mut self, now_ns: u64) -> Result<(), ServiceError> {
        if self.watch.link_lost() {
            report(self.dev.link_lost(now_ns)?);
        }
        report(self.dev.idle(now_ns)?);
        Ok(())
    }

    fn finish(&mut self) -> Result<(), ServiceError> {
        for ((topic, source), n) in self.dev.foreign_commands() {
            println!(
                "devices: ignored {n} {topic} commands from source {source:08x} (not the rig's controller)"
            );
        }
        Ok(())
    }
}

/// Emulated twins of the boat's devices.
pub type EmulatedBoatDevices = BoatDevices<
    sailbench_hal::emulated::EmulatedRudders,
    sailbench_hal::emulated::EmulatedSail,
    sailbench_hal::emulated::EmulatedMotors,
    sailbench_hal::emulated::EmulatedPower,
    sailbench_hal::emulated::EmulatedCompass,
>;

/// The device service over the emulated twins, fed by the environment.
pub fn emulated_devices(
    node: &Node,
    setup: &EmulationSetup,
    timeout_ns: u64,
) -> Result<EmulatedBoatDevices, BusError> {
    let rig = sailbench_hal::emulated::EmulatedRig::new();
    let feed = EmulatedFeed::new(node, rig.shared.clone(), &setup.electrical)?;
    Ok(BoatDevices {
        feed: Some(feed),
        dev: DeviceService::new(
            node,
            Devices::from(rig),
            crate::emulation::power_read_every(setup),
            controller_sources(),
        )?
        .with_failsafe_timeout(timeout_ns),
        watch: Watch::default(),
    })
}

/// The real drivers on the Pi.
#[cfg(feature = "pi")]
pub type RealBoatDevices = BoatDevices<
    sailbench_hal::real::Pca9685Rudders<sailbench_hal::pi::I2cdev>,
    sailbench_hal::real::Pca9685Sail<sailbench_hal::pi::I2cdev>,
    sailbench_hal::real::Pca9685Motors<sailbench_hal::pi::I2cdev>,
    sailbench_hal::real::Ina219Power<sailbench_hal::pi::I2cdev>,
    sailbench_hal::real::Bno055Compass<sailbench_hal::pi::I2cdev>,
>;

/// The device service over the real drivers on the Pi's I2C bus.
#[cfg(feature = "pi")]
pub fn real_devices(
    node: &Node,
    setup: &EmulationSetup,
    timeout_ns: u64,
    i2c: &std::path::Path,
    pin_table: &std::path::Path,
) -> Result<RealBoatDevices, ServiceError> {
    let table = sailbench_hal::rig::PinTable::load(pin_table)?;
    let rig = sailbench_hal::pi::PiRig::open(i2c, &table)?;
    let devices = Devices {
        rudders: rig.rudders,
        sail: rig.sail,
        motors: rig.motors,
        power: rig.power,
        compass: rig.compass,
    };
    Ok(BoatDevices {
        feed: None,
        dev: DeviceService::new(
            node,
            devices,
            crate::emulation::power_read_every(setup),
            controller_sources(),
        )?
        .with_failsafe_timeout(timeout_ns),
        watch: Watch::default(),
    })
}
