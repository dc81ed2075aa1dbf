//! Runs with extra members on the bus: a recorder writing the run to MCAP, a live view,
//! anything that watches; and pacing for runs a person watches.

use std::path::Path;

use sailbench_bus::lockstep::{run_in_thread, InThread};
use sailbench_bus::{Bus, Node, Service};
use sailbench_bus_schema::TOPIC_COUNT;
use sailbench_recorder::{RecorderOptions, RecorderService};

use sailbench_rigs::registry::{BuildOptions, ServiceKind, EMULATED_BENCH};
use sailbench_rigs::{build_members, report_service, EmulationSetup, Members};
use sailbench_rigs::{RunPlan, RunRecord, SailError, SeriesRow};

pub use sailbench_bus::lockstep::AfterStep;

/// What goes into a run besides the bench's own services.
#[derive(Default)]
pub struct RunExtras<'a> {
    /// The bench's services (default: [`EMULATED_BENCH`]), built on the run's bus.
    pub services: Option<Vec<ServiceKind>>,
    /// More members, built on the run's bus (recorders, live views, probes); stepped after
    /// the bench's services.
    pub members: Members,
    /// Called after every step (e.g. to pace the run to the wall clock for a live view).
    pub after_step: Option<AfterStep<'a>>,
}

impl std::fmt::Debug for RunExtras<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunExtras")
            .field("services", &self.services)
            .field("members", &self.members.len())
            .finish_non_exhaustive()
    }
}

/// What a run produced and what it put on the bus.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    /// The run's record.
    pub record: RunRecord,
    /// Messages published per topic index by every member, the extras included.
    pub published: [u64; TOPIC_COUNT],
    /// Steps run.
    pub steps: u64,
    /// The report's time series (empty unless asked for).
    pub series: Vec<SeriesRow>,
}

/// Sails the plan on `bus` (an in-process bus the caller made, so that it can build
/// `extras.members` on it first), with the setup's faults (message loss at every subscriber
/// made from here on, killed services); stops after the step in which the report's stop
/// rule fired (loops done, stall, wall) or at the limit.
pub fn sail_on(
    bus: &Bus,
    setup: &EmulationSetup,
    plan: &RunPlan,
    extras: RunExtras<'_>,
) -> Result<RunOutcome, SailError> {
    let RunExtras {
        services,
        members: extra,
        after_step,
    } = extras;
    let loops = plan.loops;
    setup.faults.inject_losses(bus, setup.seed)?;
    let kinds = services.unwrap_or_else(|| EMULATED_BENCH.to_vec());
    let opts = BuildOptions::default();
    let mut members = build_members(bus, &kinds, setup, plan, &opts)?;
    if let Some(k) = setup
        .faults
        .kills
        .iter()
        .find(|k| !kinds.contains(&k.service))
    {
        return Err(SailError::Unknown(k.service.name().to_string()));
    }
    let node = Node::new(bus, "report")?;
    let report = report_service(&node, setup, loops, None)?.with_options(plan.report);
    let done = report.done_handle();
    let record = report.record_handle();
    let series = report.series_handle();
    members.push((node, Box::new(report)));
    members.extend(extra);
    // A killed service stops stepping at its time; the others go on without it.
    let kill_at: Vec<u64> = members
        .iter()
        .map(|(node, _)| {
            ServiceKind::from_name(node.name())
                .and_then(|k| setup.faults.kill_time(k))
                .unwrap_or(u64::MAX)
        })
        .collect();

    let dt_ns = setup.physics.env.sim.dt_ns();
    let plan = InThread {
        dt_ns,
        max_steps: plan.max_steps(dt_ns),
        stop_at_ns: kill_at,
        heartbeat_every: None,
        done: Some(done),
        after_step,
    };
    let step = run_in_thread(&mut members, plan)?;
    let mut published = [0u64; TOPIC_COUNT];
    for (node, _) in &members {
        for (sum, n) in published.iter_mut().zip(node.published_counts()) {
            *sum += n;
        }
    }
    let r = record.lock().unwrap_or_else(|p| p.into_inner()).take();
    let mut record = r.ok_or_else(|| SailError::Unknown("report".into()))?;
    record.faults = setup.faults.kill_notes(step * dt_ns);
    let series = std::mem::take(&mut *series.lock().unwrap_or_else(|p| p.into_inner()));
    Ok(RunOutcome {
        record,
        published,
        steps: step,
        series,
    })
}

/// The recorder member of a run: every topic of `bus` into the MCAP file at `path`.
pub fn recorder_member(
    bus: &Bus,
    path: &Path,
    opts: RecorderOptions,
) -> Result<(Node, Box<dyn Service>), SailError> {
    let node = Node::new(bus, "recorder")?;
    let rec = RecorderService::create(&node, path, opts)?;
    Ok((node, Box::new(rec)))
}

/// As [`crate::sail`], recording every topic of the run to the MCAP file at `path` (one
/// file per run; created or truncated), through [`crate::sail_run`].
pub fn sail_recorded(
    setup: &EmulationSetup,
    loops: u32,
    time_limit_s: f64,
    path: &Path,
) -> Result<sailbench_rigs::RunOutput, SailError> {
    crate::run_recorded(setup, &RunPlan::new(loops, time_limit_s), Some(path))
}

/// File name of a run's recording in a directory of runs: `theta<θ>-seed<s>.mcap`.
pub fn recording_name(theta_deg: f64, seed: u64) -> String {
    format!("theta{theta_deg}-seed{seed}.mcap")
}
