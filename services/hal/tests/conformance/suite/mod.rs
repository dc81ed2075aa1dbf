//! Generic conformance tests, one module per trait. Each module has a `Harness` trait
//! (how to build a device under test that expects given physical outputs or serves
//! given sensor truths, and how to check them) and an `instantiate_*` macro that
//! stamps every test of the module out for one harness.

#[macro_use]
pub mod rudder;
#[macro_use]
pub mod sail;
#[macro_use]
pub mod motors;
#[macro_use]
pub mod power;
#[macro_use]
pub mod compass;
