//! Generic conformance tests, one module per trait. Each module has a `Harness` trait
//! (how to build a device under test that expects given physical outputs or serves
//! given sensor truths, and how to check them) and an `instantiate_*` macro that
//! stamps every test of the module out for one harness (through [`stamp_conformance`]).

/// What every harness offers, whatever the trait under test.
pub trait Harness {
    /// The device under test.
    type Dut;
    fn dut(&mut self) -> &mut Self::Dut;
    /// Checks that nothing else happened.
    fn finish(self);
}

/// Stamps one `#[test]` per generic test `suite::$suite::$test::<$harness>` into a module
/// `$module`.
macro_rules! stamp_conformance {
    ($module:ident, $harness:ty, $suite:ident: $($test:ident),+ $(,)?) => {
        mod $module {
            use $crate::suite::$suite as s;
            $(
                #[test]
                fn $test() {
                    s::$test::<$harness>();
                }
            )+
        }
    };
}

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
