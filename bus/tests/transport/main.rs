//! One conformance suite for the bus's transports, stamped out for each of them as the hal's
//! conformance suite is for each device: in one process, over iceoryx2's shared memory, and
//! over zenoh on loopback. Each harness opens two handles on its transport, as two processes
//! of a rig would have (one bus per process); the suite's tests only use the bus's public
//! API, so what one transport does the others must do too, and what a transport cannot do
//! it refuses by name. A new transport is one harness and one line below.

#[macro_use]
mod suite;
mod harness;

instantiate_transport_conformance!(in_process, crate::harness::InProcess);
instantiate_transport_conformance!(iceoryx2, crate::harness::Iceoryx2);
instantiate_transport_conformance!(zenoh, crate::harness::Zenoh);
