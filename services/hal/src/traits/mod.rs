//! One trait per device kind; see each module.

pub mod compass;
pub mod motors;
pub mod power;
pub mod rudder;
pub mod sail;
