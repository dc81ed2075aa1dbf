use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use sailbench_boat::PowerService;
use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use serde::{Deserialize, Serialize};

/// One completed loop.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct LoopRecord {
    /// Loop index, from 0.
    pub index: u32,
    /// Time the loop took, s.
    pub time_s: f64,
    /// Energy of the loop, J, integrated from the power module's samples.
    pub energy_j: f64,
    /// Tacks started in the loop.
    pub tacks: u32,
}

/// What a run of the course produced.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunRecord {
    /// Close-hauled heading angle theta, degrees.
    pub theta_deg: f64,
    /// Seed of the environment's noise.
    pub seed: u64,
    /// Completed loops.
    pub loops: Vec<LoopRecord>,
    /// Energy of the completed loops, J.
    pub total_energy_j: f64,
    /// Energy spent in tacks (tack start to tack end), averaged per tack, J.
    pub tacking_energy_per_tack_j: f64,
    /// Tacks completed.
    pub tacks_completed: u32,
    /// Times the boat touched a wall.
    pub left_pool: u32,
    /// Sim time run, s.
    pub sim_s: f64,
    /// True when every requested loop was completed within the time limit.
    pub finished: bool,
}

/// Watches a run: loop ends, tacks, wall contacts, and the energy split (its own power
/// integrator over the same samples). Publishes `RunDone` once the loops are done; writes
/// the record at the end of the run.
pub struct ReportService {
    events: Subscriber<RunEvent>,
    done_pub: Publisher<RunEvent>,
    power: PowerService,
    loop_done: Vec<(u64, u32)>,
    walls: u32,
    loops: u32,
    theta_deg: f64,
    seed: u64,
    last_now: u64,
    dt_ns: u64,
    done: Arc<std::sync::atomic::AtomicBool>,
    out: Option<PathBuf>,
    shared: Arc<Mutex<Option<RunRecord>>>,
}

impl std::fmt::Debug for ReportService {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReportService").finish_non_exhaustive()
    }
}

impl ReportService {
    /// A report for a run of `loops` loops at `theta_deg`; the record is written to `out` (if
    /// any) and kept in [`ReportService::record_handle`].
    pub fn new(
        node: &Node,
        loops: u32,
        theta_deg: f64,
        seed: u64,
        out: Option<PathBuf>,
    ) -> Result<Self, BusError> {
        Ok(Self {
            events: node.subscriber(EVENTS)?,
            done_pub: node.publisher(EVENTS)?,
            power: PowerService::new(node, false)?,
            loop_done: Vec::new(),
            walls: 0,
            loops,
            theta_deg,
            seed,
            last_now: 0,
            dt_ns: 0,
            done: Arc::new(std::sync::atomic::AtomicBool::new(false)),
            out,
            shared: Arc::new(Mutex::new(None)),
        })
    }

    /// Set once the loops are done (after the step that published `RunDone`).
    pub fn done_handle(&self) -> Arc<std::sync::atomic::AtomicBool> {
        Arc::clone(&self.done)
    }

    /// Where the record appears when the run finishes.
    pub fn record_handle(&self) -> Arc<Mutex<Option<RunRecord>>> {
        Arc::clone(&self.shared)
    }

    fn record(&self) -> RunRecord {
        let integ = self.power.integrator();
        let mut loops = Vec::new();
        let (mut last_t, mut last_tacks) = (0u64, 0u32);
        for (i, (time, tacks)) in self.loop_done.iter().enumerate() {
            loops.push(LoopRecord {
                index: i as u32,
                time_s: (time - last_t) as f64 * 1e-9,
                energy_j: integ.loops().get(i).map_or(0.0, |s| s.energy_j),
                tacks: tacks - last_tacks,
            });
            last_t = *time;
            last_tacks = *tacks;
        }
        let tacks = integ.tacks();
        let per_tack = if tacks.is_empty() {
            0.0
        } else {
            tacks.iter().map(|s| s.energy_j).sum::<f64>() / tacks.len() as f64
        };
        RunRecord {
            theta_deg: self.theta_deg,
            seed: self.seed,
            total_energy_j: loops.iter().map(|l| l.energy_j).sum(),
            finished: loops.len() as u32 >= self.loops,
            loops,
            tacking_energy_per_tack_j: per_tack,
            tacks_completed: tacks.len() as u32,
            left_pool: self.walls,
            sim_s: (self.last_now + self.dt_ns) as f64 * 1e-9,
        }
    }
}

impl Service for ReportService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        self.last_now = ctx.now_ns;
        self.dt_ns = ctx.dt_ns;
        for e in self.events.drain(ctx.now_ns)? {
            match EventKind::from_code(e.kind) {
                Some(EventKind::LoopDone) => self.loop_done.push((e.header.time_ns, e.tack_index)),
                Some(EventKind::LeftPool) => self.walls += 1,
                _ => {}
            }
        }
        self.power.step(ctx)?;
        let done = self.done.load(std::sync::atomic::Ordering::Relaxed);
        if !done && self.loop_done.len() as u32 >= self.loops {
            self.done.store(true, std::sync::atomic::Ordering::Relaxed);
            self.done_pub.publish(
                ctx.now_ns,
                RunEvent {
                    header: Header::at(ctx.now_ns),
                    kind: EventKind::RunDone.code(),
                    loop_index: self.loops,
                    tack_index: 0,
                    value: 0.0,
                },
            )?;
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<(), ServiceError> {
        let record = self.record();
        if let Some(path) = &self.out {
            let text = serde_json::to_string(&record)?;
            std::fs::write(path, text)
                .map_err(|e| format!("cannot write the run record {}: {e}", path.display()))?;
        }
        *self.shared.lock().unwrap_or_else(|p| p.into_inner()) = Some(record);
        Ok(())
    }
}
