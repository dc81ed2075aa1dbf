//! The boat side's failsafe: a pure state machine with time passed in.
//!
//! The boat waits untouched until its first command (the hardware's power-on state is
//! already safe: ESCs disarmed). From then on it is `Active` while commands keep coming; when
//! no command has arrived for longer than the timeout, or the link to the PC is lost, it
//! goes `Safe` (motors off, rudders middle, sail eased) and stays there until a fresh
//! command: one stamped later than every command seen before the trip (a re-delivered or
//! queued old command does not release it).

/// Why the failsafe engaged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TripReason {
    /// No command for longer than the timeout.
    CommandTimeout,
    /// The link to the PC was lost.
    LinkLost,
}

impl TripReason {
    /// Short name for logs and events.
    pub fn name(self) -> &'static str {
        match self {
            Self::CommandTimeout => "command-timeout",
            Self::LinkLost => "link-lost",
        }
    }

    /// Code carried in the `RunEvent::value` of the Failsafe event.
    pub fn code(self) -> f32 {
        match self {
            Self::CommandTimeout => 1.0,
            Self::LinkLost => 2.0,
        }
    }
}

/// The failsafe's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FailsafeState {
    /// No command seen yet.
    Waiting,
    /// Commands are fresh.
    Active,
    /// Safe state since `since_ns`, for `reason`.
    Safe {
        /// Why.
        reason: TripReason,
        /// When it engaged, ns.
        since_ns: u64,
    },
}

/// What the caller must do after feeding the state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FailsafeAction {
    /// Nothing changes.
    None,
    /// Enter the safe state now; `stale_ns` is how long the last command had been old.
    Engage {
        /// Why.
        reason: TripReason,
        /// Age of the last command when it engaged, ns.
        stale_ns: u64,
    },
    /// A fresh command ended the safe state: apply commands again.
    Release,
}

/// The failsafe state machine.
#[derive(Debug, Clone)]
pub struct Failsafe {
    timeout_ns: u64,
    last_cmd_ns: Option<u64>,
    state: FailsafeState,
    trips: u64,
}

impl Failsafe {
    /// A failsafe that engages after `timeout_ns` without a command.
    pub fn new(timeout_ns: u64) -> Self {
        Self {
            timeout_ns,
            last_cmd_ns: None,
            state: FailsafeState::Waiting,
            trips: 0,
        }
    }

    /// The state.
    pub fn state(&self) -> FailsafeState {
        self.state
    }

    /// Whether commands may drive the hardware.
    pub fn commands_allowed(&self) -> bool {
        !matches!(self.state, FailsafeState::Safe { .. })
    }

    /// Times it engaged.
    pub fn trips(&self) -> u64 {
        self.trips
    }

    /// A command stamped `stamp_ns` arrived.
    pub fn command(&mut self, stamp_ns: u64) -> FailsafeAction {
        let newer = self.last_cmd_ns.is_none_or(|last| stamp_ns > last);
        if newer {
            self.last_cmd_ns = Some(stamp_ns);
        }
        match self.state {
            FailsafeState::Safe { .. } if newer => {
                self.state = FailsafeState::Active;
                FailsafeAction::Release
            }
            FailsafeState::Safe { .. } => FailsafeAction::None,
            _ => {
                self.state = FailsafeState::Active;
                FailsafeAction::None
            }
        }
    }

    /// Time passed to `now_ns` without a command (call every loop).
    pub fn poll(&mut self, now_ns: u64) -> FailsafeAction {
        let (FailsafeState::Active, Some(last)) = (self.state, self.last_cmd_ns) else {
            return FailsafeAction::None;
        };
        let stale = now_ns.saturating_sub(last);
        if stale > self.timeout_ns {
            self.engage(TripReason::CommandTimeout, now_ns, stale)
        } else {
            FailsafeAction::None
        }
    }

    /// The link to the PC was lost at `now_ns`.
    pub fn link_lost(&mut self, now_ns: u64) -> FailsafeAction {
        match (self.state, self.last_cmd_ns) {
            (FailsafeState::Active, Some(last)) => {
                self.engage(TripReason::LinkLost, now_ns, now_ns.saturating_sub(last))
            }
            _ => FailsafeAction::None,
        }
    }

    fn engage(&mut self, reason: TripReason, now_ns: u64, stale_ns: u64) -> FailsafeAction {
        self.state = FailsafeState::Safe {
            reason,
            since_ns: now_ns,
        };
        self.trips += 1;
        FailsafeAction::Engage { reason, stale_ns }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn waits_untouched_until_the_first_command() {
        let mut f = Failsafe::new(200 * MS);
        assert_eq!(f.poll(10_000 * MS), FailsafeAction::None);
        assert_eq!(f.link_lost(10_000 * MS), FailsafeAction::None);
        assert_eq!(f.state(), FailsafeState::Waiting);
        assert!(f.commands_allowed());
    }

    #[test]
    fn engages_only_after_the_timeout() {
        let mut f = Failsafe::new(200 * MS);
        f.command(0);
        assert_eq!(f.poll(200 * MS), FailsafeAction::None);
        f.command(150 * MS);
        assert_eq!(f.poll(350 * MS), FailsafeAction::None);
        assert_eq!(
            f.poll(351 * MS),
            FailsafeAction::Engage {
                reason: TripReason::CommandTimeout,
                stale_ns: 201 * MS
            }
        );
        assert!(!f.commands_allowed());
        // Engages once, then holds.
        assert_eq!(f.poll(900 * MS), FailsafeAction::None);
        assert_eq!(f.trips(), 1);
    }

    #[test]
    fn a_lost_link_engages_at_once() {
        let mut f = Failsafe::new(200 * MS);
        f.command(0);
        assert_eq!(
            f.link_lost(10 * MS),
            FailsafeAction::Engage {
                reason: TripReason::LinkLost,
                stale_ns: 10 * MS
            }
        );
        assert_eq!(
            f.state(),
            FailsafeState::Safe {
                reason: TripReason::LinkLost,
                since_ns: 10 * MS
            }
        );
    }

    #[test]
    fn leaves_only_on_a_fresh_command() {
        let mut f = Failsafe::new(200 * MS);
        f.command(50 * MS);
        f.poll(300 * MS);
        // The last command again, or an older one (re-delivered, queued), does not release.
        assert_eq!(f.command(50 * MS), FailsafeAction::None);
        assert_eq!(f.command(20 * MS), FailsafeAction::None);
        assert!(!f.commands_allowed());
        assert_eq!(f.poll(400 * MS), FailsafeAction::None);
        assert_eq!(f.command(500 * MS), FailsafeAction::Release);
        assert!(f.commands_allowed());
        // And it re-arms: the next silence trips again.
        assert!(matches!(f.poll(701 * MS), FailsafeAction::Engage { .. }));
        assert_eq!(f.poll(702 * MS), FailsafeAction::None);
        assert_eq!(f.trips(), 2);
    }
}
