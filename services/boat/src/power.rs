use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::*;
use sailbench_control::{Boundary, EnergyIntegrator};

/// Power sensing: integrates the current-voltage module's samples into energy, overall, per
/// loop and per tack, from the sample times (not the step times).
#[derive(Debug)]
pub struct PowerService {
    samples: Subscriber<PowerSample>,
    events: Subscriber<RunEvent>,
    energy: Option<Publisher<EnergyTotals>>,
    integrator: EnergyIntegrator,
    loop_index: u32,
    tacks: u32,
    tack_j: f64,
    started: bool,
}

impl PowerService {
    /// A power service on `node`; with `publish_totals` false it only integrates (a report
    /// keeping its own account of the same samples).
    pub fn new(node: &Node, publish_totals: bool) -> Result<Self, BusError> {
        Ok(Self {
            samples: node.subscriber(POWER)?,
            events: node.subscriber(EVENTS)?,
            energy: if publish_totals {
                Some(node.publisher(ENERGY)?)
            } else {
                None
            },
            integrator: EnergyIntegrator::new(),
            loop_index: 0,
            tacks: 0,
            tack_j: 0.0,
            started: false,
        })
    }

    /// The integrator, for reports.
    pub fn integrator(&self) -> &EnergyIntegrator {
        &self.integrator
    }
}

impl Service for PowerService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        if !self.started {
            self.integrator.mark(0, Boundary::LoopStart)?;
            self.started = true;
        }
        // Samples and events arrive stamped; apply them in time order.
        let mut items: Vec<(u64, Option<f64>, Option<RunEvent>)> = Vec::new();
        for s in self.samples.drain(now)? {
            items.push((s.header.time_ns, Some(f64::from(s.power_w)), None));
        }
        for e in self.events.drain(now)? {
            items.push((e.header.time_ns, None, Some(*e)));
        }
        items.sort_by_key(|i| (i.0, i.2.is_some()));
        for (t, watts, event) in items {
            if let Some(w) = watts {
                self.integrator.push_sample(t, w)?;
            }
            if let Some(e) = event {
                match EventKind::from_code(e.kind) {
                    Some(EventKind::LoopDone) => {
                        self.integrator.mark(t, Boundary::LoopEnd)?;
                        self.integrator.mark(t, Boundary::LoopStart)?;
                        self.loop_index = e.loop_index + 1;
                    }
                    Some(EventKind::TackStart) => self.integrator.mark(t, Boundary::TackStart)?,
                    Some(EventKind::TackEnd) if self.integrator.open_tack().is_some() => {
                        self.integrator.mark(t, Boundary::TackEnd)?;
                        self.tacks += 1;
                    }
                    _ => {}
                }
            }
        }
        self.tack_j = self
            .integrator
            .tacks()
            .iter()
            .map(|s| s.energy_j)
            .sum::<f64>()
            + self.integrator.open_tack().map_or(0.0, |s| s.energy_j);
        if let (true, Some(energy)) = (ctx.step.is_multiple_of(5), self.energy.as_mut()) {
            energy.publish(
                now,
                EnergyTotals {
                    header: Header::at(now),
                    total_j: self.integrator.total_j(),
                    loop_j: self.integrator.open_loop().map_or(0.0, |s| s.energy_j),
                    tack_j: self.tack_j,
                    loop_index: self.loop_index,
                    tacks: self.tacks,
                },
            )?;
        }
        Ok(())
    }
}
