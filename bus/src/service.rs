//! What a service is to the runners: something that steps when the clock says so.

/// The clock's word for one step. Services take their time from here and nowhere else.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepCtx {
    /// Step number, from 0.
    pub step: u64,
    /// Sim time of this step, ns.
    pub now_ns: u64,
    /// Step length, ns.
    pub dt_ns: u64,
}

impl StepCtx {
    /// Step length in seconds.
    pub fn dt_s(&self) -> f64 {
        self.dt_ns as f64 * 1e-9
    }

    /// Sim time in seconds.
    pub fn now_s(&self) -> f64 {
        self.now_ns as f64 * 1e-9
    }
}

/// The error a service step may return; the runner reports it with the service's name.
pub type ServiceError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// A bus service as the runners see it: a thin adapter that reads its subscribers, calls its
/// pure algorithm and publishes the result, once per step.
pub trait Service: Send {
    /// One step: read inputs stamped before `ctx.now_ns` (with `Subscriber::drain`), publish
    /// outputs stamped `ctx.now_ns`.
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError>;

    /// Called about every 10 ms while a participant waits for the next tick. `now_ns` is
    /// the time the service may act on: in real-time mode the last tick's time plus the
    /// wall time waited since (the real boat keeps moving while the PC is silent); in
    /// lockstep the last tick's time (a paused clock pauses the emulated world too). The
    /// boat side's failsafe checks its command timeout here.
    fn idle(&mut self, now_ns: u64) -> Result<(), ServiceError> {
        let _ = now_ns;
        Ok(())
    }

    /// Called once after the last step (flush files, print summaries).
    fn finish(&mut self) -> Result<(), ServiceError> {
        Ok(())
    }
}
