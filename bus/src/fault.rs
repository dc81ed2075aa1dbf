//! Injected message loss: a lossy link emulated at the receiving end, for fault scenarios.
//!
//! The loss is applied where a lockstep step takes its inputs ([`crate::Subscriber::drain`]),
//! after the watermark wait: a lost message still counts as arrived, so the lockstep clock
//! never waits for it, and the step simply does not see it. Each subscriber draws from its
//! own seeded generator, so a run with loss is as repeatable as one without.

/// Loss on one topic: every message stamped in `[from_ns, until_ns)` is lost with
/// `probability`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinkLoss {
    /// Chance that one message is lost, 0 to 1.
    pub probability: f64,
    /// Start of the lossy window, sim ns.
    pub from_ns: u64,
    /// End of the lossy window (excluded), sim ns.
    pub until_ns: u64,
}

/// A subscriber's loss state.
#[derive(Debug, Clone)]
pub(crate) struct LossState {
    loss: LinkLoss,
    rng: u64,
    pub(crate) lost: u64,
}

impl LossState {
    pub(crate) fn new(loss: LinkLoss, seed: u64) -> Self {
        Self {
            loss,
            rng: seed,
            lost: 0,
        }
    }

    /// Whether the message stamped `time_ns` gets through.
    pub(crate) fn passes(&mut self, time_ns: u64) -> bool {
        if time_ns < self.loss.from_ns || time_ns >= self.loss.until_ns {
            return true;
        }
        let u = splitmix_unit(&mut self.rng);
        let pass = u >= self.loss.probability;
        self.lost += u64::from(!pass);
        pass
    }
}

/// The next uniform draw in [0, 1) of the seeded generator whose state is `state`.
///
/// splitmix64: one add and three multiplies per draw; a full RNG crate buys nothing for a
/// Bernoulli draw that only has to be seeded and repeatable.
pub(crate) fn splitmix_unit(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loses_about_the_probability_inside_the_window_only() {
        let loss = LinkLoss {
            probability: 0.3,
            from_ns: 1_000,
            until_ns: 2_000,
        };
        let mut s = LossState::new(loss, 7);
        assert!((0..1000).all(|t| s.passes(t)));
        assert!((2000..3000).all(|t| s.passes(t)));
        let lost = (0..10_000).filter(|_| !s.passes(1500)).count();
        assert!(
            (2700..3300).contains(&lost),
            "lost {lost} of 10000 at p 0.3"
        );
        assert_eq!(s.lost, lost as u64);
        let mut a = LossState::new(loss, 9);
        let mut b = LossState::new(loss, 9);
        assert!((0..100).all(|_| a.passes(1500) == b.passes(1500)));
    }
}
