//! The actuators' feedback messages made from what the actuators report: the device service
//! on the Pi and the emulated actuators publish them alike.

use crate::{Header, MotorFeedback, RudderFeedback, SailFeedback};

impl RudderFeedback {
    /// The rudders at `left_deg` and `right_deg`, stamped `time_ns`.
    pub const fn at(time_ns: u64, left_deg: f32, right_deg: f32) -> Self {
        Self {
            header: Header::at(time_ns),
            left_deg,
            right_deg,
        }
    }
}

impl SailFeedback {
    /// The sail at `angle_deg`, stamped `time_ns`.
    pub const fn at(time_ns: u64, angle_deg: f32) -> Self {
        Self {
            header: Header::at(time_ns),
            angle_deg,
        }
    }
}

impl MotorFeedback {
    /// The motors at `left_duty` and `right_duty`, `armed` or not, stamped `time_ns`.
    pub const fn at(time_ns: u64, left_duty: f32, right_duty: f32, armed: bool) -> Self {
        Self {
            header: Header::at(time_ns),
            left_duty,
            right_duty,
            armed,
        }
    }
}
