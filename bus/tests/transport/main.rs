//! One conformance suite for the bus's transports, stamped out for each of them as the hal's
//! conformance suite is for each device: in one process, over iceoryx2's shared memory, and
//! over zenoh on loopback. The harness opens two handles on each transport, as two processes
//! of a rig would have (one bus per process); the suite's tests only use the bus's public
//! API, so what one transport does the others must do too, and what a transport cannot do
//! it refuses by name. Each transport is opened through its `Transport` impl
//! (`harness::open`), so a new transport is its impl and one line below.

#[macro_use]
mod suite;
mod harness;

instantiate_transport_conformance!(in_process, sailbench_bus::transport::InProcess);
instantiate_transport_conformance!(iceoryx2, sailbench_bus::transport::Iceoryx2);
instantiate_transport_conformance!(zenoh, sailbench_bus::transport::Zenoh);
