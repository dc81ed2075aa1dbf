//! `--live`: the Foxglove view of a run, and pacing a lockstep run to the wall clock.

use std::time::{Duration, Instant};

use sailbench_bus::{Node, Service, ServiceError, StepCtx};
use sailbench_recorder::live::{LiveServer, PoolScene};
use sailbench_rigs::EmulationSetup;

/// Default address of the live view.
pub const LIVE_ADDR: &str = "127.0.0.1:8765";

/// The pool of `setup` with the course's bars.
pub fn scene(setup: &EmulationSetup) -> PoolScene {
    let c = &setup.boat.controller.course;
    let p = &setup.physics.env.pool;
    PoolScene::with_bars(
        p.width_m,
        p.length_m,
        &[c.left_bar_x_m, c.middle_bar_x_m, c.right_bar_x_m],
        &[c.lower_bar_y_m, c.upper_bar_y_m],
    )
}

/// Starts the live server, telling the operator where it listens.
pub fn start(addr: &str, setup: &EmulationSetup) -> anyhow::Result<LiveServer> {
    let server = LiveServer::start(addr, scene(setup))?;
    let host = addr.rsplit_once(':').map_or(addr, |(h, _)| h);
    eprintln!(
        "live view: Foxglove WebSocket on ws://{host}:{} (open it in Foxglove: Open connection)",
        server.port()
    );
    Ok(server)
}

/// Holds a lockstep run to `speed` times the wall clock: the run is let go no faster than
/// sim time / speed.
#[derive(Debug)]
pub struct Pacer {
    speed: f64,
    start: Option<(Instant, u64)>,
}

impl Pacer {
    /// A pacer at `speed` x real time (must be > 0).
    pub fn new(speed: f64) -> anyhow::Result<Self> {
        if !(speed.is_finite() && speed > 0.0) {
            anyhow::bail!("--live-speed {speed}: expected a positive factor (1 = real time)");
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
) -> anyhow::Result<Paced<sailbench_recorder::live::LiveService>> {
    Ok(Paced {
        inner: server.service(node)?,
        pacer: Pacer::new(speed)?,
    })
}
