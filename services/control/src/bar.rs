//! Bar crossing detection with hysteresis.

/// One bar (or the start circle) as a latch over the signed depth `d` past it (`d >= 0`: at or
/// beyond the bar).
///
/// A crossing can be [`take`](Self::take)n once: after that the bar stays spent until the boat
/// has come back more than `hysteresis_m` inside (`d < -hysteresis_m`), which re-arms it. Fix
/// noise that jitters across the bar line therefore yields one crossing, not one per jitter.
/// The bar is armed at construction, so a boat already beyond a bar when a leg needing it
/// begins still triggers it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BarLatch {
    hysteresis_m: f64,
    depth_m: Option<f64>,
    spent: bool,
}

impl BarLatch {
    /// An armed latch.
    pub fn new(hysteresis_m: f64) -> Self {
        Self {
            hysteresis_m,
            depth_m: None,
            spent: false,
        }
    }

    /// Feeds the depth past the bar of the latest fix.
    pub fn update(&mut self, depth_m: f64) {
        if depth_m < -self.hysteresis_m {
            self.spent = false;
        }
        self.depth_m = Some(depth_m);
    }

    /// True when the latest fix is at or beyond the bar and the bar is armed.
    pub fn crossed(&self) -> bool {
        !self.spent && self.depth_m.is_some_and(|d| d >= 0.0)
    }

    /// Consumes a crossing: returns whether there was one, and if so spends the bar.
    pub fn take(&mut self) -> bool {
        let c = self.crossed();
        if c {
            self.spent = true;
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jitter_across_the_line_crosses_once() {
        let mut b = BarLatch::new(0.2);
        let mut n = 0;
        for d in [
            -1.0, -0.5, -0.05, 0.02, -0.03, 0.04, -0.15, 0.01, 0.1, -0.1, 0.0,
        ] {
            b.update(d);
            n += usize::from(b.take());
        }
        assert_eq!(n, 1);
        // Back well inside, then across again: a second crossing.
        b.update(-0.25);
        assert!(!b.take());
        b.update(0.01);
        assert!(b.take());
    }

    #[test]
    fn armed_when_already_beyond() {
        let mut b = BarLatch::new(0.2);
        b.update(0.5);
        assert!(b.take());
    }

    #[test]
    fn no_fix_no_crossing() {
        let mut b = BarLatch::new(0.2);
        assert!(!b.take());
    }
}
