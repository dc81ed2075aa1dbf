//! Pacing a lockstep run to the wall clock for a person watching it live. It is the
//! runner's, beside the drivers' own waits: it reads the wall clock to hold the run back,
//! which no service of the run does (the live view's service only publishes what the bus
//! carries).
#![allow(clippy::disallowed_methods)]

use std::time::{Duration, Instant};

use sailbench_bus::{Node, Service, ServiceError, StepCtx};

use sailbench_recorder::live::{LiveError, LiveServer, LiveService};

/// Holds a lockstep run to `speed` times the wall clock: the run is let go no faster than
/// sim time / speed.
#[derive(Debug)]
pub struct Pacer {
    speed: f64,
    start: Option<(Instant, u64)>,
}

impl Pacer {
    /// A pacer at `speed` x real time (must be > 0).
    pub fn new(speed: f64) -> Result<Self, LiveError> {
        if !(speed.is_finite() && speed > 0.0) {
            return Err(LiveError::Speed(speed));
        }
        Ok(Self { speed, start: None })
    }

    /// Waits until the wall clock has caught up with `now_ns` of sim time.
    pub fn pace(&mut self, now_ns: u64) {
        let (t0, sim0) = *self.start.get_or_insert((Instant::now(), now_ns));
        let due = Duration::from_secs_f64(now_ns.saturating_sub(sim0) as f64 * 1e-9 / self.speed);
        let elapsed = t0.elapsed();
        if due > elapsed {
            std::thread::sleep(due - elapsed);
        }
    }
}

/// A service followed by pacing: in a lockstep rig of processes, the live node's pacing
/// holds back the whole run (the clock waits for every participant).
pub struct Paced<S> {
    inner: S,
    pacer: Pacer,
}

impl<S> std::fmt::Debug for Paced<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Paced").field("pacer", &self.pacer).finish()
    }
}

impl<S: Service> Service for Paced<S> {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        self.inner.step(ctx)?;
        self.pacer.pace(ctx.now_ns);
        Ok(())
    }

    fn finish(&mut self) -> Result<(), ServiceError> {
        self.inner.finish()
    }
}

/// The live service on `node`, paced; keeps the server alive as long as it runs.
pub fn paced_service(
    server: &LiveServer,
    node: &Node,
    speed: f64,
) -> Result<Paced<LiveService>, LiveError> {
    Ok(Paced {
        inner: server.service(node)?,
        pacer: Pacer::new(speed)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_speed_that_is_not_a_positive_factor_is_refused_by_value() {
        for s in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = Pacer::new(s).expect_err("refused").to_string();
            assert!(e.contains("--live-speed"), "{e}");
        }
        assert!(Pacer::new(2.0).is_ok());
    }
}
