//! The `u8` codes carried in message fields, with their Rust enums.

/// Defines a `u8`-coded enum with `code()`, `from_code()` and a name table.
macro_rules! codes {
    ($(#[doc = $doc:literal])* $name:ident { $( $(#[doc = $vdoc:literal])* $variant:ident = $code:literal ),* $(,)? }) => {
        $(#[doc = $doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name { $( $(#[doc = $vdoc])* $variant = $code ),* }

        impl $name {
            /// Every variant with its code.
            pub const ALL: &'static [(&'static str, u8)] = &[$((stringify!($variant), $code)),*];
            /// The wire code.
            pub const fn code(self) -> u8 { self as u8 }
            /// The variant for a wire code, `None` for an unknown code.
            pub const fn from_code(code: u8) -> Option<Self> {
                match code { $( $code => Some(Self::$variant), )* _ => None }
            }
            /// Variant name.
            pub const fn name(self) -> &'static str {
                match self { $( Self::$variant => stringify!($variant), )* }
            }
        }
    };
}

codes! {
    /// Leg of the course (`NavState::leg`).
    Leg {
        /// Waiting at the start point.
        Start = 0,
        /// Beam reach from the start point to the right bar, motors off.
        BeamReach = 1,
        /// Close-hauled with setpoint +theta (heading right).
        CloseHauledRight = 2,
        /// Close-hauled with setpoint -theta (heading left).
        CloseHauledLeft = 3,
        /// From the upper bar toward the middle of the left bar (setpoint -alpha1).
        ToLeftBar = 4,
        /// From the left bar back to the start point (setpoint alpha2).
        ToStart = 5,
        /// Run finished.
        Finished = 6,
    }
}

codes! {
    /// Rudder base in use (`NavState::rudder_base`).
    RudderBase {
        /// Middle base.
        Middle = 0,
        /// Left base (during right tacking).
        Left = 1,
        /// Right base (during left tacking).
        Right = 2,
    }
}

codes! {
    /// What a `RunEvent` reports.
    EventKind {
        /// A loop was completed; value 0 (the loop's energy is in `EnergyTotals`).
        LoopDone = 0,
        /// A tack started.
        TackStart = 1,
        /// A tack ended: the heading error fell under the course's `tack_end_error_deg`, or the
        /// next tack or the upper bar cut it short; value 0.
        TackEnd = 2,
        /// The boat touched a pool wall; value = the speed into the wall, m/s.
        LeftPool = 3,
        /// The boat stalled (speed under the stall threshold) and the run stops; value 0.
        Stalled = 4,
        /// The run finished.
        RunDone = 5,
        /// A failsafe engaged on the boat side; value = the trip reason code (1 command timeout,
        /// 2 link lost).
        Failsafe = 6,
    }
}

codes! {
    /// `ClockTick::mode`.
    ClockMode {
        /// Lockstep: the next tick waits for every participant's step-done.
        Lockstep = 0,
        /// Real time: ticks at a fixed wall-clock rate, late steps are counted as misses.
        RealTime = 1,
        /// Lockstep, one hop a step: the clock's process steps every participant but the
        /// receiver's process, and ticks step k as soon as its own services have run step
        /// k-1. The watermarks count only the clock's process; the receiver adds the counts
        /// of its own last step-dones.
        LockstepOneHop = 2,
    }
}

codes! {
    /// `Heartbeat::state`.
    NodeStateCode {
        /// Starting, ports being created.
        Starting = 0,
        /// Running.
        Running = 1,
        /// Stopping.
        Stopping = 2,
    }
}

/// Every code table, for the wire documentation and the schema fingerprint.
pub const CODE_TABLES: &[(&str, &[(&str, u8)])] = &[
    ("Leg", Leg::ALL),
    ("RudderBase", RudderBase::ALL),
    ("EventKind", EventKind::ALL),
    ("ClockMode", ClockMode::ALL),
    ("NodeStateCode", NodeStateCode::ALL),
];
