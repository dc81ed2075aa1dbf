//! Energy integrator: power samples in, joules out, overall, per loop and per tack.
//!
//! Power is held constant from each sample's time until the next sample (zero-order hold), so
//! the integral is exact for piecewise-constant power that changes at sample times:
//! `E = sum_k P_k * (t_{k+1} - t_k)`. Boundary events split a hold interval at their own time.

use crate::error::EnergyError;

/// A boundary event, as the course controller's events map onto it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Boundary {
    /// A loop begins (an open loop is closed at the same time first).
    LoopStart,
    /// The open loop ends.
    LoopEnd,
    /// A tack begins (an open tack is closed at the same time first).
    TackStart,
    /// The open tack ends.
    TackEnd,
}

/// Energy of one loop or one tack.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// 0-based index in order of start.
    pub index: u32,
    /// Start time, ns.
    pub start_ns: u64,
    /// End time (for an open segment: the time accounted up to), ns.
    pub end_ns: u64,
    /// Energy, joules.
    pub energy_j: f64,
}

/// The integrator. Timestamps of samples, boundaries and [`advance_to`](Self::advance_to) must
/// be non-decreasing across all three; a rejected call leaves the state unchanged.
///
/// Before the first sample the power is unknown and counts as 0 W. Loop and tack indices count
/// from 0 in the order the starts arrive, so they match the course controller's loop index and
/// its tack numbering minus one when every event is forwarded.
#[derive(Debug, Clone, Default)]
pub struct EnergyIntegrator {
    cursor_ns: Option<u64>,
    power_w: f64,
    total_j: f64,
    open_loop: Option<Segment>,
    open_tack: Option<Segment>,
    loops: Vec<Segment>,
    tacks: Vec<Segment>,
    next_loop: u32,
    next_tack: u32,
}

impl EnergyIntegrator {
    /// An empty integrator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a power sample: the previous power is held up to `t_ns`, then `watts` from here on.
    pub fn push_sample(&mut self, t_ns: u64, watts: f64) -> Result<(), EnergyError> {
        if !watts.is_finite() {
            return Err(EnergyError::NonFinitePower { t_ns, watts });
        }
        self.advance_to(t_ns)?;
        self.power_w = watts;
        Ok(())
    }

    /// Accounts the held power up to `t_ns` without a new sample.
    pub fn advance_to(&mut self, t_ns: u64) -> Result<(), EnergyError> {
        let Some(last_ns) = self.cursor_ns else {
            self.cursor_ns = Some(t_ns);
            return Ok(());
        };
        if t_ns < last_ns {
            return Err(EnergyError::TimeWentBackwards { t_ns, last_ns });
        }
        let e = self.power_w * (t_ns - last_ns) as f64 * 1e-9;
        self.total_j += e;
        for seg in [&mut self.open_loop, &mut self.open_tack]
            .into_iter()
            .flatten()
        {
            seg.energy_j += e;
            seg.end_ns = t_ns;
        }
        self.cursor_ns = Some(t_ns);
        Ok(())
    }

    /// Marks a loop or tack boundary at `t_ns`.
    pub fn mark(&mut self, t_ns: u64, boundary: Boundary) -> Result<(), EnergyError> {
        if let Some(last_ns) = self.cursor_ns {
            if t_ns < last_ns {
                return Err(EnergyError::TimeWentBackwards { t_ns, last_ns });
            }
        }
        let ends_nothing = match boundary {
            Boundary::LoopEnd => self.open_loop.is_none().then_some("loop"),
            Boundary::TackEnd => self.open_tack.is_none().then_some("tack"),
            _ => None,
        };
        if let Some(what) = ends_nothing {
            return Err(EnergyError::NothingOpen { what, t_ns });
        }
        self.advance_to(t_ns)?;
        let fresh = |index| Segment {
            index,
            start_ns: t_ns,
            end_ns: t_ns,
            energy_j: 0.0,
        };
        match boundary {
            Boundary::LoopStart => {
                self.loops.extend(self.open_loop.take());
                self.open_loop = Some(fresh(self.next_loop));
                self.next_loop += 1;
            }
            Boundary::LoopEnd => self.loops.extend(self.open_loop.take()),
            Boundary::TackStart => {
                self.tacks.extend(self.open_tack.take());
                self.open_tack = Some(fresh(self.next_tack));
                self.next_tack += 1;
            }
            Boundary::TackEnd => self.tacks.extend(self.open_tack.take()),
        }
        Ok(())
    }

    /// Total energy accounted so far, joules.
    pub fn total_j(&self) -> f64 {
        self.total_j
    }

    /// The time accounted up to, ns (`None` before any call).
    pub fn accounted_to_ns(&self) -> Option<u64> {
        self.cursor_ns
    }

    /// Closed loops, in order.
    pub fn loops(&self) -> &[Segment] {
        &self.loops
    }

    /// Closed tacks, in order.
    pub fn tacks(&self) -> &[Segment] {
        &self.tacks
    }

    /// The loop in progress, accounted up to [`accounted_to_ns`](Self::accounted_to_ns).
    pub fn open_loop(&self) -> Option<&Segment> {
        self.open_loop.as_ref()
    }

    /// The tack in progress.
    pub fn open_tack(&self) -> Option<&Segment> {
        self.open_tack.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const S: u64 = 1_000_000_000;

    #[test]
    fn exact_on_piecewise_constant_power() {
        let mut e = EnergyIntegrator::new();
        // 2 W for 3 s, 10 W for 0.5 s, 2.5 W for 4 s, then a final sample at 7.5 s.
        e.push_sample(0, 2.0).unwrap();
        e.push_sample(3 * S, 10.0).unwrap();
        e.push_sample(3 * S + S / 2, 2.5).unwrap();
        e.push_sample(7 * S + S / 2, 1.0).unwrap();
        let want = 2.0 * 3.0 + 10.0 * 0.5 + 2.5 * 4.0;
        assert!((e.total_j() - want).abs() < 1e-12, "{}", e.total_j());
        // The held 1 W continues until advanced.
        e.advance_to(9 * S + S / 2).unwrap();
        assert!((e.total_j() - (want + 2.0)).abs() < 1e-12);
    }

    #[test]
    fn per_loop_and_per_tack_split() {
        let mut e = EnergyIntegrator::new();
        e.push_sample(0, 2.0).unwrap(); // 2 W base load
        e.mark(0, Boundary::LoopStart).unwrap();
        e.mark(4 * S, Boundary::TackStart).unwrap();
        e.push_sample(4 * S + S / 4, 12.0).unwrap(); // motor on
        e.push_sample(5 * S + S / 4, 2.0).unwrap(); // motor off
        e.mark(6 * S, Boundary::TackEnd).unwrap();
        e.mark(10 * S, Boundary::LoopEnd).unwrap();
        e.mark(10 * S, Boundary::LoopStart).unwrap();
        e.mark(11 * S, Boundary::TackStart).unwrap();
        e.push_sample(12 * S, 20.0).unwrap();
        e.mark(12 * S + S / 2, Boundary::TackEnd).unwrap();
        e.push_sample(13 * S, 2.0).unwrap();
        e.mark(14 * S, Boundary::LoopEnd).unwrap();

        let tack0 = 2.0 * 0.25 + 12.0 * 1.0 + 2.0 * 0.75;
        let loop0 = 2.0 * 4.0 + tack0 + 2.0 * 4.0;
        let tack1 = 2.0 * 1.0 + 20.0 * 0.5;
        let loop1 = 2.0 * 2.0 + 20.0 * 1.0 + 2.0 * 1.0;
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert_eq!(e.loops().len(), 2);
        assert_eq!(e.tacks().len(), 2);
        assert!(close(e.tacks()[0].energy_j, tack0), "{:?}", e.tacks());
        assert!(close(e.tacks()[1].energy_j, tack1), "{:?}", e.tacks());
        assert!(close(e.loops()[0].energy_j, loop0), "{:?}", e.loops());
        assert!(close(e.loops()[1].energy_j, loop1), "{:?}", e.loops());
        assert!(close(e.total_j(), loop0 + loop1));
        assert_eq!((e.loops()[1].index, e.loops()[1].start_ns), (1, 10 * S));
        assert_eq!(e.tacks()[1].end_ns, 12 * S + S / 2);
        assert!(e.open_loop().is_none());
    }

    #[test]
    fn start_closes_the_open_segment() {
        let mut e = EnergyIntegrator::new();
        e.push_sample(0, 1.0).unwrap();
        e.mark(0, Boundary::TackStart).unwrap();
        e.mark(S, Boundary::TackStart).unwrap();
        assert_eq!(e.tacks().len(), 1);
        assert_eq!(e.open_tack().unwrap().index, 1);
    }

    #[test]
    fn rejects_bad_input_without_changing_state() {
        let mut e = EnergyIntegrator::new();
        e.push_sample(5 * S, 1.0).unwrap();
        assert_eq!(
            e.push_sample(4 * S, 1.0),
            Err(EnergyError::TimeWentBackwards {
                t_ns: 4 * S,
                last_ns: 5 * S
            })
        );
        assert!(matches!(
            e.push_sample(6 * S, f64::NAN),
            Err(EnergyError::NonFinitePower { .. })
        ));
        assert_eq!(
            e.mark(6 * S, Boundary::TackEnd),
            Err(EnergyError::NothingOpen {
                what: "tack",
                t_ns: 6 * S
            })
        );
        assert_eq!(e.accounted_to_ns(), Some(5 * S));
        assert_eq!(e.total_j(), 0.0);
    }

    proptest! {
        #[test]
        fn loops_partition_the_total(
            steps in proptest::collection::vec((1u64..2_000_000_000, 0.0f64..50.0, any::<bool>()), 1..60)
        ) {
            let mut e = EnergyIntegrator::new();
            let mut t = 0;
            e.mark(t, Boundary::LoopStart).unwrap();
            let mut want = 0.0;
            let mut p = 0.0;
            for (dt, w, boundary) in steps {
                want += p * dt as f64 * 1e-9;
                t += dt;
                if boundary {
                    e.mark(t, Boundary::LoopStart).unwrap();
                }
                e.push_sample(t, w).unwrap();
                p = w;
            }
            e.mark(t, Boundary::LoopEnd).unwrap();
            let sum: f64 = e.loops().iter().map(|s| s.energy_j).sum();
            prop_assert!((sum - e.total_j()).abs() <= 1e-9 * (1.0 + want));
            prop_assert!((want - e.total_j()).abs() <= 1e-9 * (1.0 + want));
        }
    }
}
