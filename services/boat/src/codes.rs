//! Mapping between the control crate's enums and the bus schema's codes.

use sailbench_bus_schema as schema;
use sailbench_control::{Leg, MotorSide, RudderBase};

pub(crate) fn leg(l: Leg) -> schema::Leg {
    match l {
        Leg::BeamReach => schema::Leg::BeamReach,
        Leg::CloseHauledRight => schema::Leg::CloseHauledRight,
        Leg::CloseHauledLeft => schema::Leg::CloseHauledLeft,
        Leg::ReturnToLeftBar => schema::Leg::ToLeftBar,
        Leg::ReturnToStart => schema::Leg::ToStart,
    }
}

pub(crate) fn base_code(b: RudderBase) -> u8 {
    match b {
        RudderBase::Middle => schema::RudderBase::Middle.code(),
        RudderBase::Left => schema::RudderBase::Left.code(),
        RudderBase::Right => schema::RudderBase::Right.code(),
    }
}

pub(crate) fn base_from_code(code: u8) -> RudderBase {
    match schema::RudderBase::from_code(code) {
        Some(schema::RudderBase::Left) => RudderBase::Left,
        Some(schema::RudderBase::Right) => RudderBase::Right,
        _ => RudderBase::Middle,
    }
}

pub(crate) fn side_code(s: Option<MotorSide>) -> i8 {
    match s {
        Some(MotorSide::Left) => -1,
        Some(MotorSide::Right) => 1,
        None => 0,
    }
}

pub(crate) fn side_from_code(code: i8) -> Option<MotorSide> {
    match code {
        -1 => Some(MotorSide::Left),
        1 => Some(MotorSide::Right),
        _ => None,
    }
}
