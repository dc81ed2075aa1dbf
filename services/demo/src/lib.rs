//! A scripted multi-service exchange that exercises the bus under the lockstep clock: a toy
//! heading plant, a helm that tacks between +-40 degrees, a rate-limited rudder servo, a
//! power meter, a monitor that reports tack ends, and a recorder that writes every message
//! it sees, byte for byte, to a transcript.
//!
//! Six services, each a plain struct plus its bus ports, so the same exchange can run in one
//! process or as six processes over iceoryx2 or zenoh; the transcripts must be identical.

use std::path::PathBuf;

use sailbench_bus::{BusError, Node, Service};

mod helm;
mod monitor;
mod plant;
mod power;
mod recorder;
mod servo;

pub use recorder::transcript_digest;

/// The services of the exchange, in the order the in-process runner steps them.
pub const SERVICES: &[&str] = &["plant", "helm", "servo", "power", "monitor", "recorder"];

/// Options shared by the services.
#[derive(Debug, Clone, Default)]
pub struct DemoOptions {
    /// Seed of the plant's compass noise.
    pub seed: u64,
    /// Where the recorder writes its transcript (none: keep it in memory only).
    pub transcript: Option<PathBuf>,
}

/// Builds the named service on `node`.
pub fn build(name: &str, node: &Node, opts: &DemoOptions) -> Result<Box<dyn Service>, BusError> {
    Ok(match name {
        "plant" => Box::new(plant::Plant::new(node, opts.seed)?),
        "helm" => Box::new(helm::Helm::new(node)?),
        "servo" => Box::new(servo::Servo::new(node)?),
        "power" => Box::new(power::Power::new(node)?),
        "monitor" => Box::new(monitor::Monitor::new(node)?),
        "recorder" => Box::new(recorder::Recorder::new(node, opts.transcript.clone())?),
        other => {
            return Err(BusError::Config {
                key: "service".into(),
                value: other.into(),
                expected: format!("one of {}", SERVICES.join(", ")),
            })
        }
    })
}
