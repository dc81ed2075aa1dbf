use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use sailbench_hal::{
    Compass, MotorDuty, Motors, PowerMonitor, RudderAngles, RudderServos, SailServo,
};

use crate::failsafe::{Failsafe, FailsafeAction, TripReason};

/// Sail angle of the safe state: boom fully out, the sail eased.
pub const SAIL_EASED_DEG: f64 = sailbench_hal::SAIL_LIMIT_DEG;

/// The five devices the Pi drives or reads.
#[derive(Debug)]
pub struct Devices<R, S, M, P, C> {
    /// Two rudder servos.
    pub rudders: R,
    /// Sail servo.
    pub sail: S,
    /// Two ESCs.
    pub motors: M,
    /// Current-voltage module.
    pub power: P,
    /// Compass.
    pub compass: C,
}

/// The emulated twins of an [`sailbench_hal::emulated::EmulatedRig`] (keep a clone of its
/// `shared` state first: the environment feeds the twins through it).
pub type EmulatedDevices = Devices<
    sailbench_hal::emulated::EmulatedRudders,
    sailbench_hal::emulated::EmulatedSail,
    sailbench_hal::emulated::EmulatedMotors,
    sailbench_hal::emulated::EmulatedPower,
    sailbench_hal::emulated::EmulatedCompass,
>;

impl From<sailbench_hal::emulated::EmulatedRig> for EmulatedDevices {
    fn from(rig: sailbench_hal::emulated::EmulatedRig) -> Self {
        Self {
            rudders: rig.rudders,
            sail: rig.sail,
            motors: rig.motors,
            power: rig.power,
            compass: rig.compass,
        }
    }
}

/// The node ids ([`sailbench_bus::node_id`]) whose commands the devices obey: the PC's
/// rudder, sail and motor controllers. A command stamped with any other source is ignored
/// (it neither moves a device nor feeds the failsafe), counted per topic and source, and
/// reported the first time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandSources {
    /// Source of `rudder/cmd`.
    pub rudder: u32,
    /// Source of `sail/cmd`.
    pub sail: u32,
    /// Source of `motor/cmd`.
    pub motor: u32,
}

impl CommandSources {
    /// The controllers named `rudder`, `sail` and `motor` (their node ids).
    pub fn named(rudder: &str, sail: &str, motor: &str) -> Self {
        Self {
            rudder: sailbench_bus::node_id(rudder),
            sail: sailbench_bus::node_id(sail),
            motor: sailbench_bus::node_id(motor),
        }
    }
}

/// Commands in, hardware out; hardware readings back onto the bus.
///
/// A device error is counted and reported once per device, and the step goes on: a broken
/// compass must not stop the rudders. A motor error, or a rejected motor command, puts the
/// motors into their safe state (duty 0).
pub struct DeviceService<R, S, M, P, C> {
    devices: Devices<R, S, M, P, C>,
    rudder_cmd: Subscriber<RudderCommand>,
    sail_cmd: Subscriber<SailCommand>,
    motor_cmd: Subscriber<MotorCommand>,
    rudder_state: Publisher<RudderFeedback>,
    sail_state: Publisher<SailFeedback>,
    motor_state: Publisher<MotorFeedback>,
    compass_out: Publisher<CompassHeading>,
    power_out: Publisher<PowerSample>,
    power_every: u64,
    errors: [u64; 5],
    failsafe: Failsafe,
    events: Publisher<RunEvent>,
    last_now_ns: u64,
    last_trip: Option<(TripReason, u64)>,
    sources: CommandSources,
    /// Ignored commands per (topic, source node id).
    foreign: std::collections::BTreeMap<(&'static str, u32), u64>,
}

impl<R, S, M, P, C> std::fmt::Debug for DeviceService<R, S, M, P, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DeviceService")
            .field("errors", &self.errors)
            .finish_non_exhaustive()
    }
}

/// Default command timeout of the failsafe, ns (200 ms).
pub const DEFAULT_COMMAND_TIMEOUT_NS: u64 = 200_000_000;

const NAMES: [&str; 5] = ["rudders", "sail", "motors", "power", "compass"];

impl<R, S, M, P, C> DeviceService<R, S, M, P, C>
where
    R: RudderServos,
    S: SailServo,
    M: Motors,
    P: PowerMonitor,
    C: Compass,
{
    /// The device service on `node`, obeying only the commands of `sources`; the power
    /// module is read every `power_every` steps; the failsafe engages after 200 ms without a
    /// command ([`Self::with_failsafe_timeout`]).
    pub fn new(
        node: &Node,
        devices: Devices<R, S, M, P, C>,
        power_every: u64,
        sources: CommandSources,
    ) -> Result<Self, BusError> {
        Ok(Self {
            devices,
            rudder_cmd: node.subscriber(RUDDER_CMD)?,
            sail_cmd: node.subscriber(SAIL_CMD)?,
            motor_cmd: node.subscriber(MOTOR_CMD)?,
            rudder_state: node.publisher(RUDDER_STATE)?,
            sail_state: node.publisher(SAIL_STATE)?,
            motor_state: node.publisher(MOTOR_STATE)?,
            compass_out: node.publisher(COMPASS)?,
            power_out: node.publisher(POWER)?,
            power_every: power_every.max(1),
            errors: [0; 5],
            failsafe: Failsafe::new(DEFAULT_COMMAND_TIMEOUT_NS),
            events: node.publisher(BOAT_EVENTS)?,
            last_now_ns: 0,
            last_trip: None,
            sources,
            foreign: std::collections::BTreeMap::new(),
        })
    }

    /// Sets the failsafe's command timeout.
    pub fn with_failsafe_timeout(mut self, timeout_ns: u64) -> Self {
        self.failsafe = Failsafe::new(timeout_ns);
        self
    }

    /// The failsafe.
    pub fn failsafe(&self) -> &Failsafe {
        &self.failsafe
    }

    /// Why the failsafe last engaged, and how old the last command was then (ns).
    pub fn last_trip(&self) -> Option<(TripReason, u64)> {
        self.last_trip
    }

    /// The link to the PC was lost at `now_ns` (the adapter that watches the link calls
    /// this); engages the failsafe.
    pub fn link_lost(&mut self, now_ns: u64) -> Result<Option<(TripReason, u64)>, BusError> {
        let action = self.failsafe.link_lost(now_ns);
        self.act(action, now_ns)
    }

    /// Time passed to `now_ns` with no step (the clock is silent): checks the command
    /// timeout.
    pub fn idle(&mut self, now_ns: u64) -> Result<Option<(TripReason, u64)>, BusError> {
        let action = self.failsafe.poll(now_ns);
        self.act(action, now_ns)
    }

    /// Applies a failsafe action; returns the reason and the command age when it engaged.
    fn act(
        &mut self,
        action: FailsafeAction,
        now_ns: u64,
    ) -> Result<Option<(TripReason, u64)>, BusError> {
        match action {
            FailsafeAction::Engage { reason, stale_ns } => {
                self.last_trip = Some((reason, stale_ns));
                self.safe_state();
                tracing::warn!(
                    reason = reason.name(),
                    stale_ms = stale_ns as f64 / 1e6,
                    "failsafe engaged: motors off, rudders middle, sail eased"
                );
                self.events.publish(
                    now_ns,
                    RunEvent {
                        header: Header::at(now_ns),
                        kind: EventKind::Failsafe.code(),
                        loop_index: 0,
                        tack_index: 0,
                        value: reason.code(),
                    },
                )?;
                Ok(Some((reason, stale_ns)))
            }
            FailsafeAction::Release => {
                tracing::warn!("failsafe released by a fresh command");
                Ok(None)
            }
            FailsafeAction::None => Ok(None),
        }
    }

    /// Motors off, rudders middle, sail eased; errors are counted per device.
    pub fn safe_state(&mut self) {
        if let Err(e) = self.devices.motors.safe_state() {
            self.fault(2, &e);
        }
        if let Err(e) = self.devices.rudders.set_angles(RudderAngles::both(0.0)) {
            self.fault(0, &e);
        }
        if let Err(e) = self.devices.sail.set_angle(SAIL_EASED_DEG) {
            self.fault(1, &e);
        }
    }

    /// Commands ignored so far because their source is not the rig's controller of that
    /// topic: (topic, source node id) -> count.
    pub fn foreign_commands(&self) -> &std::collections::BTreeMap<(&'static str, u32), u64> {
        &self.foreign
    }

    /// Device errors so far, per device (rudders, sail, motors, power, compass).
    pub fn errors(&self) -> [u64; 5] {
        self.errors
    }

    /// The devices.
    pub fn devices(&self) -> &Devices<R, S, M, P, C> {
        &self.devices
    }

    fn fault(&mut self, device: usize, err: &dyn std::fmt::Display) {
        if self.errors[device] == 0 {
            tracing::warn!(
                device = NAMES[device],
                "device error (further errors of this device are only counted): {err}"
            );
        }
        self.errors[device] += 1;
    }
}

/// The latest command of this step from `source`; the others are counted in `foreign` (and
/// reported the first time per topic and source).
fn obeyed<M: sailbench_bus_schema::Message>(
    sub: &mut Subscriber<M>,
    now_ns: u64,
    source: u32,
    foreign: &mut std::collections::BTreeMap<(&'static str, u32), u64>,
) -> Result<Option<M>, BusError> {
    let topic = sub.topic().name();
    let mut last = None;
    for m in sub.drain(now_ns)? {
        let from = m.header().source;
        if from == source {
            last = Some(*m);
            continue;
        }
        let n = foreign.entry((topic, from)).or_insert(0);
        if *n == 0 {
            tracing::warn!(
                topic,
                source = format_args!("{from:08x}"),
                "ignored a command from a source that is not the rig's controller \
                 (further ones from it are only counted)"
            );
        }
        *n += 1;
    }
    Ok(last)
}

impl<R, S, M, P, C> Service for DeviceService<R, S, M, P, C>
where
    R: RudderServos + Send,
    S: SailServo + Send,
    M: Motors + Send,
    P: PowerMonitor + Send,
    C: Compass + Send,
{
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        self.last_now_ns = now;
        let rudder = obeyed(
            &mut self.rudder_cmd,
            now,
            self.sources.rudder,
            &mut self.foreign,
        )?;
        let sail = obeyed(
            &mut self.sail_cmd,
            now,
            self.sources.sail,
            &mut self.foreign,
        )?;
        let motor = obeyed(
            &mut self.motor_cmd,
            now,
            self.sources.motor,
            &mut self.foreign,
        )?;
        let fresh = [
            rudder.map(|c| c.header.time_ns),
            sail.map(|c| c.header.time_ns),
            motor.map(|c| c.header.time_ns),
        ]
        .into_iter()
        .flatten()
        .max();
        if let Some(t) = fresh {
            let action = self.failsafe.command(t);
            self.act(action, now)?;
        }
        let action = self.failsafe.poll(now);
        self.act(action, now)?;
        let allowed = self.failsafe.commands_allowed();
        if let Some(c) = rudder.filter(|_| allowed) {
            let angles = RudderAngles {
                left_deg: f64::from(c.left_deg),
                right_deg: f64::from(c.right_deg),
            };
            if let Err(e) = self.devices.rudders.set_angles(angles) {
                self.fault(0, &e);
            }
        }
        if let Some(c) = sail.filter(|_| allowed) {
            if let Err(e) = self.devices.sail.set_angle(f64::from(c.angle_deg)) {
                self.fault(1, &e);
            }
        }
        if let Some(c) = motor.filter(|_| allowed) {
            let duty = MotorDuty {
                left: f64::from(c.left_duty),
                right: f64::from(c.right_duty),
            };
            let armed = self.devices.motors.is_armed() || {
                let r = self.devices.motors.arm();
                if let Err(e) = &r {
                    self.fault(2, e);
                }
                r.is_ok()
            };
            if armed {
                if let Err(e) = self.devices.motors.set_duty(duty) {
                    self.fault(2, &e);
                    if let Err(e) = self.devices.motors.safe_state() {
                        self.fault(2, &e);
                    }
                }
            }
        }
        let r = self.devices.rudders.actual();
        let rudder = RudderFeedback::at(now, r.left_deg as f32, r.right_deg as f32);
        self.rudder_state.publish(now, rudder)?;
        let sail = SailFeedback::at(now, self.devices.sail.actual() as f32);
        self.sail_state.publish(now, sail)?;
        let (d, armed) = (self.devices.motors.duty(), self.devices.motors.is_armed());
        let motor = MotorFeedback::at(now, d.left as f32, d.right as f32, armed);
        self.motor_state.publish(now, motor)?;
        match self.devices.compass.heading_deg() {
            Ok(h) => self.compass_out.publish(
                now,
                CompassHeading {
                    header: Header::at(now),
                    heading_deg: h as f32,
                },
            )?,
            Err(e) => self.fault(4, &e),
        }
        if ctx.step.is_multiple_of(self.power_every) {
            match self.devices.power.read_power() {
                Ok(p) => self.power_out.publish(
                    now,
                    PowerSample {
                        header: Header::at(now),
                        bus_voltage_v: p.bus_voltage_v as f32,
                        current_a: p.current_a as f32,
                        power_w: p.power_w as f32,
                    },
                )?,
                Err(e) => self.fault(3, &e),
            }
        }
        Ok(())
    }
}
