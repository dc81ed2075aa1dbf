use std::path::PathBuf;

use sailbench_bus::{BusError, Node, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::wire;
use sailbench_bus_schema::*;

/// Writes every message it sees, as envelope bytes prefixed by topic index and length, in
/// a deterministic order (step, then topic, then time/source/seq).
pub(crate) struct Recorder {
    compass: Subscriber<CompassHeading>,
    fix: Subscriber<CameraFix>,
    pose: Subscriber<TruePose>,
    rudder_cmd: Subscriber<RudderCommand>,
    rudder_state: Subscriber<RudderFeedback>,
    power: Subscriber<PowerSample>,
    energy: Subscriber<EnergyTotals>,
    nav: Subscriber<NavState>,
    events: Subscriber<RunEvent>,
    out: Vec<u8>,
    path: Option<PathBuf>,
}

impl Recorder {
    pub(crate) fn new(node: &Node, path: Option<PathBuf>) -> Result<Self, BusError> {
        Ok(Self {
            compass: node.subscriber(COMPASS)?,
            fix: node.subscriber(CAMERA_FIX)?,
            pose: node.subscriber(POSE)?,
            rudder_cmd: node.subscriber(RUDDER_CMD)?,
            rudder_state: node.subscriber(RUDDER_STATE)?,
            power: node.subscriber(POWER)?,
            energy: node.subscriber(ENERGY)?,
            nav: node.subscriber(NAV)?,
            events: node.subscriber(EVENTS)?,
            out: Vec::new(),
            path,
        })
    }
}

fn record<M: Message>(
    sub: &mut Subscriber<M>,
    now: u64,
    out: &mut Vec<u8>,
) -> Result<(), BusError> {
    let index = sub.topic().index as u8;
    for m in sub.drain(now)? {
        let bytes = wire::encode(m);
        out.push(index);
        out.extend_from_slice(&(bytes.len() as u32).to_le_bytes());
        out.extend_from_slice(&bytes);
    }
    Ok(())
}

impl Service for Recorder {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        let out = &mut self.out;
        record(&mut self.compass, now, out)?;
        record(&mut self.fix, now, out)?;
        record(&mut self.pose, now, out)?;
        record(&mut self.rudder_cmd, now, out)?;
        record(&mut self.rudder_state, now, out)?;
        record(&mut self.power, now, out)?;
        record(&mut self.energy, now, out)?;
        record(&mut self.nav, now, out)?;
        record(&mut self.events, now, out)?;
        Ok(())
    }

    fn finish(&mut self) -> Result<(), ServiceError> {
        if let Some(path) = &self.path {
            std::fs::write(path, &self.out)
                .map_err(|e| format!("cannot write the transcript {}: {e}", path.display()))?;
        }
        Ok(())
    }
}

/// A short digest of a transcript (FNV-1a 64, hex) for printing and comparing.
pub fn transcript_digest(bytes: &[u8]) -> String {
    format!("{:016x}", fnv1a64(0xcbf2_9ce4_8422_2325, bytes))
}
