//! Every message and every topic of the bench.
//!
//! Physical quantities measured by sensors travel as `f32`; ground truth from the physics as
//! `f64`; enumerations as `u8` codes (see [`crate::Leg`] and friends) so that a foreign or
//! corrupted writer can never produce an invalid Rust enum in shared memory.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::plausible::{
    bad, finite32, finite64, heading, mask, slots, within, Implausible, Plausible,
    MAX_BUS_VOLTAGE_V, MAX_CURRENT_A, RUDDER_LIMIT_DEG, SAIL_LIMIT_DEG,
};
use crate::topic::{FieldInfo, Message, Topic, TopicInfo};
use crate::{Header, TOPIC_COUNT, TOPIC_SLOTS};

mod codes;
pub use codes::*;

/// Defines message structs, their [`Message`] impls and their [`Plausible`] checks from one
/// description, so the field table that feeds the schema fingerprint and the wire
/// documentation cannot drift from the struct itself, and a message's check is written
/// beside it (`check(m) { ... }`: `Ok` when a working publisher could have sent `m`).
macro_rules! messages {
    ($(
        $(#[doc = $doc:literal])*
        struct $name:ident {
            $( #[doc = $fdoc:literal] $field:ident : $fty:ty ),* $(,)?
        }
        check($m:ident) $check:block
    )*) => {$(
        $(#[doc = $doc])*
        #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
        #[repr(C)]
        pub struct $name {
            $( #[doc = $fdoc] pub $field: $fty, )*
        }

        // The iceoryx2 derive macro wants a string literal for the type name; written out
        // here so the name is derived from the struct's identifier. The field check the
        // derive performs is kept by `__is_zero_copy_send`.
        // SAFETY: `$name` is `#[repr(C)]`, holds only plain-old-data fields that are
        // themselves `ZeroCopySend` (checked below) and no pointers.
        unsafe impl ZeroCopySend for $name {
            unsafe fn type_name() -> &'static str {
                concat!("sailbench::", stringify!($name))
            }
            fn __is_zero_copy_send(&self) {
                $( ZeroCopySend::__is_zero_copy_send(&self.$field); )*
            }
        }

        impl Message for $name {
            const TYPE_NAME: &'static str = concat!("sailbench::", stringify!($name));
            const FIELDS: &'static [FieldInfo] = &[
                $( FieldInfo { name: stringify!($field), ty: stringify!($fty), doc: $fdoc.trim_ascii() }, )*
            ];
            fn header(&self) -> &Header { &self.header }
            fn header_mut(&mut self) -> &mut Header { &mut self.header }
        }

        impl Plausible for $name {
            fn check(&self) -> Result<(), Implausible> {
                let $m = self;
                $check
            }
        }
    )*};
}

messages! {
    /// True wind at the boat, from the physics (truth log only: the boat has no wind sensor).
    struct TrueWind {
        /// Header.
        header: Header,
        /// Wind speed, m/s.
        speed_m_s: f32,
        /// Direction the wind blows FROM, degrees, pool frame (0 = +y, clockwise).
        from_deg: f32,
    }
    check(m) {
        within("speed_m_s", m.speed_m_s, 0.0, 100.0, "speed in m/s")?;
        heading("from_deg", f64::from(m.from_deg))
    }

    /// True pose and velocity of the boat, from the physics (truth log).
    struct TruePose {
        /// Header.
        header: Header,
        /// Position x in the pool, m.
        x_m: f64,
        /// Position y in the pool, m.
        y_m: f64,
        /// Heading, degrees, 0 = +y, clockwise positive, (-180, 180].
        heading_deg: f64,
        /// Surge velocity (along the bow), m/s.
        surge_m_s: f64,
        /// Sway velocity (to starboard), m/s.
        sway_m_s: f64,
        /// Yaw rate, degrees/s, clockwise positive.
        yaw_rate_deg_s: f64,
    }
    check(m) {
        finite64("x_m", m.x_m)?;
        finite64("y_m", m.y_m)?;
        heading("heading_deg", m.heading_deg)?;
        finite64("surge_m_s", m.surge_m_s)?;
        finite64("sway_m_s", m.sway_m_s)?;
        finite64("yaw_rate_deg_s", m.yaw_rate_deg_s)
    }

    /// Position fix of the boat from the STAr ceiling cameras (stitched world coordinates).
    struct CameraFix {
        /// Header.
        header: Header,
        /// Position x in the pool, m.
        x_m: f32,
        /// Position y in the pool, m.
        y_m: f32,
        /// Fix quality, 0 (none) to 1 (blob well inside one view).
        quality: f32,
        /// Camera frame counter.
        frame_id: u32,
        /// Camera that saw the boat (0-5), or 255 for none.
        camera: u8,
        /// False when no camera sees the boat; x and y are then meaningless.
        valid: bool,
    }
    check(m) {
        within("quality", m.quality, 0.0, 1.0, "quality")?;
        if m.camera > 5 && m.camera != 255 {
            return Err(bad(
                "camera",
                m.camera,
                "a camera from 0 to 5, or 255 for none",
            ));
        }
        if m.valid {
            finite32("x_m", m.x_m)?;
            finite32("y_m", m.y_m)?;
        }
        Ok(())
    }

    /// Compass heading measured on the boat.
    struct CompassHeading {
        /// Header.
        header: Header,
        /// Heading, degrees, 0 = +y (upwind), clockwise positive, (-180, 180].
        heading_deg: f32,
    }
    check(m) {
        heading("heading_deg", f64::from(m.heading_deg))
    }

    /// Apparent wind angle from the masthead wind vane.
    struct WindVaneAngle {
        /// Header.
        header: Header,
        /// Apparent wind from, relative to the bow, degrees, clockwise (+ = starboard), (-180, 180].
        angle_deg: f32,
    }
    check(m) {
        heading("angle_deg", f64::from(m.angle_deg))
    }

    /// Rudder angle command for the two rudders.
    struct RudderCommand {
        /// Header.
        header: Header,
        /// Left rudder, degrees; positive turns the bow to port. Limit +-40.
        left_deg: f32,
        /// Right rudder, degrees; positive turns the bow to port. Limit +-40.
        right_deg: f32,
    }
    check(m) {
        let l = RUDDER_LIMIT_DEG;
        within("left_deg", m.left_deg, -l, l, "angle in degrees")?;
        within("right_deg", m.right_deg, -l, l, "angle in degrees")
    }

    /// Rudder angles the servos report.
    struct RudderFeedback {
        /// Header.
        header: Header,
        /// Left rudder, degrees.
        left_deg: f32,
        /// Right rudder, degrees.
        right_deg: f32,
    }
    check(m) {
        let l = RUDDER_LIMIT_DEG;
        within("left_deg", m.left_deg, -l, l, "angle in degrees")?;
        within("right_deg", m.right_deg, -l, l, "angle in degrees")
    }

    /// Sail angle command.
    struct SailCommand {
        /// Header.
        header: Header,
        /// Sail angle relative to the hull, degrees, positive = boom out to starboard, [-90, 90].
        angle_deg: f32,
    }
    check(m) {
        let l = SAIL_LIMIT_DEG;
        within("angle_deg", m.angle_deg, -l, l, "angle in degrees")
    }

    /// Sail servo position.
    struct SailFeedback {
        /// Header.
        header: Header,
        /// Sail angle relative to the hull, degrees.
        angle_deg: f32,
    }
    check(m) {
        let l = SAIL_LIMIT_DEG;
        within("angle_deg", m.angle_deg, -l, l, "angle in degrees")
    }

    /// The force sensor on the sail (paper Fig. 4): the wind's force in the sail frame.
    struct SailForce {
        /// Header.
        header: Header,
        /// Force along the sail frame's x axis (the paper's Fx), N.
        fx_n: f32,
        /// Force along the sail frame's y axis (the paper's Fy), N.
        fy_n: f32,
    }
    check(m) {
        finite32("fx_n", m.fx_n)?;
        finite32("fy_n", m.fy_n)
    }

    /// Duty command for the two bow motors.
    struct MotorCommand {
        /// Header.
        header: Header,
        /// Left motor duty, 0 to 1.
        left_duty: f32,
        /// Right motor duty, 0 to 1.
        right_duty: f32,
    }
    check(m) {
        within("left_duty", m.left_duty, 0.0, 1.0, "duty")?;
        within("right_duty", m.right_duty, 0.0, 1.0, "duty")
    }

    /// Motor state as the ESCs run it.
    struct MotorFeedback {
        /// Header.
        header: Header,
        /// Left motor duty applied, 0 to 1.
        left_duty: f32,
        /// Right motor duty applied, 0 to 1.
        right_duty: f32,
        /// False while the boat side holds its failsafe (motors off).
        armed: bool,
    }
    check(m) {
        within("left_duty", m.left_duty, 0.0, 1.0, "duty")?;
        within("right_duty", m.right_duty, 0.0, 1.0, "duty")?;
        if !m.armed && (m.left_duty != 0.0 || m.right_duty != 0.0) {
            return Err(bad(
                "armed",
                format!(
                    "false with duties {} and {}",
                    m.left_duty, m.right_duty
                ),
                "duties 0 while disarmed (the failsafe holds the motors off)",
            ));
        }
        Ok(())
    }

    /// One reading of the current-voltage module.
    struct PowerSample {
        /// Header.
        header: Header,
        /// Battery bus voltage, V.
        bus_voltage_v: f32,
        /// Current drawn, A.
        current_a: f32,
        /// Power, W.
        power_w: f32,
    }
    check(m) {
        within(
            "bus_voltage_v",
            m.bus_voltage_v,
            0.0,
            MAX_BUS_VOLTAGE_V,
            "voltage in V",
        )?;
        let c = MAX_CURRENT_A;
        within("current_a", m.current_a, -c, c, "current in A")?;
        let p = MAX_BUS_VOLTAGE_V * MAX_CURRENT_A;
        within("power_w", m.power_w, -p, p, "power in W")
    }

    /// Energy integrated from the power samples.
    struct EnergyTotals {
        /// Header.
        header: Header,
        /// Energy since the run started, J.
        total_j: f64,
        /// Energy in the current loop, J.
        loop_j: f64,
        /// Energy in tacks (motor assisted) since the run started, J.
        tack_j: f64,
        /// Current loop, from 0.
        loop_index: u32,
        /// Tacks ended (completed or cut short) since the run started.
        tacks: u32,
    }
    check(m) {
        finite64("total_j", m.total_j)?;
        finite64("loop_j", m.loop_j)?;
        finite64("tack_j", m.tack_j)
    }

    /// State of the course controller.
    struct NavState {
        /// Header.
        header: Header,
        /// Heading setpoint, degrees.
        heading_setpoint_deg: f32,
        /// Heading error wrap(setpoint - heading), degrees.
        heading_error_deg: f32,
        /// Leg of the course, a `Leg` code.
        leg: u8,
        /// Rudder base in use, a `RudderBase` code.
        rudder_base: u8,
        /// Motor side assisting the tack: -1 left, 0 none, 1 right.
        tack_side: i8,
        /// True from a tack's start to its end (error under `tack_end_error_deg`, or cut short).
        tack_in_progress: bool,
        /// Current loop, from 0.
        loop_index: u32,
        /// Tacks started since the run started.
        tack_count: u32,
    }
    check(m) {
        finite32("heading_setpoint_deg", m.heading_setpoint_deg)?;
        finite32("heading_error_deg", m.heading_error_deg)?;
        if Leg::from_code(m.leg).is_none() {
            return Err(bad("leg", m.leg, "a Leg code"));
        }
        if RudderBase::from_code(m.rudder_base).is_none() {
            return Err(bad("rudder_base", m.rudder_base, "a RudderBase code"));
        }
        if !(-1..=1).contains(&m.tack_side) {
            return Err(bad("tack_side", m.tack_side, "-1, 0 or 1"));
        }
        Ok(())
    }

    /// Something that happened in a run.
    struct RunEvent {
        /// Header.
        header: Header,
        /// What happened, an `EventKind` code.
        kind: u8,
        /// Loop index when it happened, from 0; 0 from publishers that do not follow the loops.
        loop_index: u32,
        /// Number (from 1) of the latest tack started; 0 from publishers that do not count tacks.
        tack_index: u32,
        /// Extra value, meaning depends on `kind` (see `EventKind`); 0 when the kind carries none.
        value: f32,
    }
    check(m) {
        let Some(kind) = EventKind::from_code(m.kind) else {
            return Err(bad("kind", m.kind, "an EventKind code"));
        };
        finite32("value", m.value)?;
        if kind == EventKind::Failsafe && m.value != 1.0 && m.value != 2.0 {
            return Err(bad(
                "value",
                m.value,
                "a failsafe trip code: 1 (command timeout) or 2 (link lost)",
            ));
        }
        Ok(())
    }

    /// Sent by every node about once a second, and once when it starts.
    struct Heartbeat {
        /// Header.
        header: Header,
        /// Node name, UTF-8, zero padded.
        node_name: [u8; 32],
        /// Process id.
        pid: u32,
        /// Bit i set: the node publishes topic i.
        publishes: u32,
        /// Bit i set: the node subscribes topic i.
        subscribes: u32,
        /// Node state, a `NodeStateCode`.
        state: u8,
        /// True when the node steps under the lockstep clock.
        lockstep: bool,
    }
    check(m) {
        let end = m
            .node_name
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(m.node_name.len());
        let padded = m.node_name[end..].iter().all(|&b| b == 0);
        if end == 0 || !padded || std::str::from_utf8(&m.node_name[..end]).is_err() {
            return Err(bad(
                "node_name",
                format!("{:?}", String::from_utf8_lossy(&m.node_name)),
                "a UTF-8 name, zero padded",
            ));
        }
        if NodeStateCode::from_code(m.state).is_none() {
            return Err(bad("state", m.state, "a NodeStateCode"));
        }
        mask("publishes", m.publishes)?;
        mask("subscribes", m.subscribes)
    }

    /// The clock's tick: every lockstep participant runs one step for it.
    struct ClockTick {
        /// Header (time_ns is the sim time of the step).
        header: Header,
        /// Step number, from 0.
        step: u64,
        /// Step length, ns.
        dt_ns: u64,
        /// A `ClockMode` code.
        mode: u8,
        /// Per topic index, messages all participants had published up to the previous step.
        watermarks: [u64; TOPIC_SLOTS],
    }
    check(m) {
        if ClockMode::from_code(m.mode).is_none() {
            return Err(bad("mode", m.mode, "a ClockMode code"));
        }
        if m.dt_ns == 0 {
            return Err(bad("dt_ns", 0, "a step longer than 0 ns"));
        }
        slots("watermarks", &m.watermarks)
    }

    /// A participant's answer to a tick.
    struct StepDone {
        /// Header.
        header: Header,
        /// Step finished (`READY_STEP` while joining).
        step: u64,
        /// Node id of the participant.
        node: u32,
        /// Per topic index, messages this node has published since it started.
        published: [u64; TOPIC_SLOTS],
        /// Bit per topic index: the topics this node publishes.
        publishes: u32,
        /// Bit per topic index: the topics this node subscribes to.
        subscribes: u32,
        /// Bit per topic index: published topics whose publisher knows a subscriber.
        matched: u32,
    }
    check(m) {
        mask("publishes", m.publishes)?;
        mask("subscribes", m.subscribes)?;
        mask("matched", m.matched)?;
        slots("published", &m.published)?;
        // A topic the node does not publish has no count.
        if let Some(i) =
            (0..TOPIC_COUNT).find(|&i| m.published[i] != 0 && m.publishes & (1 << i) == 0)
        {
            return Err(bad(
                "published",
                format!("{} on topic {i}", m.published[i]),
                "0 on a topic the node does not publish (bit unset in `publishes`)",
            ));
        }
        Ok(())
    }
}

/// `StepDone::step` of a participant that has joined and waits for the first tick.
pub const READY_STEP: u64 = u64::MAX;

/// `ClockTick::step` of the tick that ends a run: participants finish and leave.
pub const STOP_STEP: u64 = u64::MAX - 1;

/// Defines the topic constants and the [`TOPICS`] table.
macro_rules! topics {
    // `dispatch_topic!` over every topic the list names: a new topic needs no edit there.
    // `$d` is a `$` passed in, so that this arm can write the new macro's own `$`s.
    (@dispatch ($d:tt) $($konst:ident)*) => {
        /// `dispatch_topic!(index, |topic| expr)` evaluates `expr` with `topic` bound to the
        /// typed [`Topic`](crate::Topic) constant of that index, and gives `Some(result)`, or
        /// `None` for an index beyond the schema. Tools (echo, bridge, recorder) use it to
        /// instantiate their generic code once per message type. It is written by the
        /// `topics!` list itself, so it covers every topic.
        #[macro_export]
        macro_rules! dispatch_topic {
            ($d index:expr, |$d topic:ident| $d body:expr) => {{
                let index: usize = $d index;
                $(
                    if index == $d crate::$konst.index {
                        let $d topic = $d crate::$konst;
                        Some($d body)
                    } else
                )* {
                    None
                }
            }};
        }
    };
    ($( $(#[doc = $doc:literal])* $konst:ident : $ty:ident = $name:literal @ $rate:literal; )*) => {
        topics!(@dispatch ($) $($konst)*);

        #[allow(non_camel_case_types, clippy::upper_case_acronyms)]
        #[repr(usize)]
        enum Index { $($konst),* }

        $(
            $(#[doc = $doc])*
            pub const $konst: Topic<$ty> = Topic::new(Index::$konst as usize);
        )*

        /// Every topic of the schema, in index order.
        pub const TOPICS: &[TopicInfo] = &[$(
            TopicInfo {
                index: Index::$konst as usize,
                name: $name,
                type_name: <$ty as Message>::TYPE_NAME,
                rate_hz: $rate,
                doc: concat!($($doc),*).trim_ascii(),
                fields: <$ty as Message>::FIELDS,
                size: core::mem::size_of::<$ty>(),
            },
        )*];
    };
}

topics! {
    /// True wind at the boat (truth log).
    WIND: TrueWind = "env/wind" @ 50.0;
    /// True pose of the boat (truth log).
    POSE: TruePose = "env/pose" @ 50.0;
    /// STAr camera position fix.
    CAMERA_FIX: CameraFix = "star/fix" @ 30.0;
    /// Compass heading.
    COMPASS: CompassHeading = "sensors/compass" @ 50.0;
    /// Rudder command.
    RUDDER_CMD: RudderCommand = "rudder/cmd" @ 50.0;
    /// Rudder servo feedback.
    RUDDER_STATE: RudderFeedback = "rudder/state" @ 50.0;
    /// Sail command.
    SAIL_CMD: SailCommand = "sail/cmd" @ 50.0;
    /// Sail servo feedback.
    SAIL_STATE: SailFeedback = "sail/state" @ 50.0;
    /// Sail force sensor.
    SAIL_FORCE: SailForce = "sensors/sail_force" @ 50.0;
    /// Motor duty command.
    MOTOR_CMD: MotorCommand = "motor/cmd" @ 50.0;
    /// Motor state.
    MOTOR_STATE: MotorFeedback = "motor/state" @ 50.0;
    /// Current-voltage module samples.
    POWER: PowerSample = "power/sample" @ 10.0;
    /// Integrated energy.
    ENERGY: EnergyTotals = "power/energy" @ 10.0;
    /// Course controller state.
    NAV: NavState = "nav/state" @ 50.0;
    /// Run events (loop done, tacks, left pool, stalled).
    EVENTS: RunEvent = "run/event" @ 0.0;
    /// Node heartbeats.
    HEARTBEAT: Heartbeat = "sys/heartbeat" @ 1.0;
    /// Lockstep clock ticks.
    TICK: ClockTick = "sys/tick" @ 0.0;
    /// Lockstep step-done answers.
    STEP_DONE: StepDone = "sys/step_done" @ 0.0;
    /// The boat's own events (its failsafe trips): a key apart from `run/event`, so that the
    /// access rules keep the Pi's certificate off the run's loops, tacks and end.
    BOAT_EVENTS: RunEvent = "boat/event" @ 0.0;
    /// Wind vane (apparent wind angle).
    WIND_VANE: WindVaneAngle = "sensors/wind_vane" @ 10.0;
}
