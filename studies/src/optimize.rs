//! `sailbench optimize`: the heading angle theta (and the tack-assist motor's duty, when the
//! scenario frees it) with the lowest energy per loop, from as few runs as possible.
//!
//! The search works on a lattice (theta every `step` degrees, the duty every `step`) between
//! the smallest and the largest value the scenario lists, and treats a run with seed `s` at a
//! point as one noisy measurement of that point. It repeats:
//!
//! 1. a new point is sailed on the first `first_seeds` seeds; the best point so far (lowest
//!    mean energy per loop) is sailed on every seed ("repeats at promising points");
//! 2. a quadratic surface is fitted by weighted least squares to the points near the best
//!    (each point's mean, corrected for the seeds it has by pairing with the best point on
//!    the same seeds, weighted by its number of seeds); when it is a bowl, its lattice
//!    minimum is sailed next;
//! 3. the best point's lattice neighbours are sailed, so the answer is a verified lattice
//!    minimum whatever the surface's shape;
//! 4. a point is a *contender* while it can still be the minimum of the mean over the
//!    search's seeds, the point a grid on the same seeds would find: two points sailed on
//!    every seed are compared by their means; otherwise the paired differences to the best
//!    on their common seeds predict the difference over all seeds (one-sided Student t at
//!    97.5 % on the spread pooled over every point, with the finite-population factor of
//!    the seeds not sailed yet). Contenders are sailed on every seed and their neighbours are
//!    sailed, so the interval of possible optima is bracketed by points that are worse (or by
//!    the lattice's ends). Points within the seeds' noise (the same test without the
//!    finite-population factor: what more seeds could still change) are reported apart.
//!
//! It stops when nothing is left to sail (converged), when the interval is at most the
//! tolerance wide, when the run budget is spent, or when the whole lattice is sailed.
//!
//! Why hand-written and not `argmin` or a Gaussian-process crate: argmin's line searches and
//! simplex methods assume a deterministic function of a continuous variable and have no notion
//! of repeating a measurement on more seeds, nor of common random numbers (the same seeds at
//! every point, which this search pairs on); the Bayesian-optimisation crates bring a large
//! linear-algebra stack for what is here a 1-D or 2-D lattice of a few dozen points. The one
//! numerical part, the least-squares fit, is nalgebra's SVD.
//!
//! [`search`] is the algorithm over any [`Sailor`] (unit tests use a synthetic noisy
//! function); [`CampaignSailor`] sails the runs through
//! [`sailbench_scenarios::campaign::run`], on any rig the campaign runs on, into a directory
//! that a second call resumes; [`optimize`] is the command's work (one search, or one per gust
//! strength).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use crate::optimize_report::{markdown, robustness_markdown};
use sailbench_scenarios::campaign;
use sailbench_scenarios::plan::{Campaign, RunKey};

/// One axis of the search: the lattice `lo, lo + step, ..., <= hi`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// First value.
    pub lo: f64,
    /// Last value (the lattice stops at or before it).
    pub hi: f64,
    /// Spacing.
    pub step: f64,
}

impl Axis {
    /// Number of lattice values (at least 1).
    pub fn len(&self) -> usize {
        // Written so that a NaN step or bound gives one value too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(self.step > 0.0) || !(self.hi > self.lo) {
            return 1;
        }
        ((self.hi - self.lo) / self.step + 1e-9).floor() as usize + 1
    }

    /// Whether the axis holds a single value.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Value `i`, rounded to 1e-6 so that ids and keys read as written (40, not 40.000000001).
    pub fn value(&self, i: usize) -> f64 {
        ((self.lo + i as f64 * self.step) * 1e6).round() / 1e6
    }
}

/// The search space: theta, and the duty when it is free.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Space {
    /// Heading angle, degrees.
    pub theta: Axis,
    /// Motor duty (None: fixed by the scenario).
    pub duty: Option<Axis>,
}

/// A lattice point: (theta index, duty index; 0 when the duty is fixed).
pub type Point = (usize, usize);

impl Space {
    fn n_duty(&self) -> usize {
        self.duty.map_or(1, |d| d.len())
    }

    /// (theta, duty) of a point.
    pub fn value(&self, p: Point) -> (f64, Option<f64>) {
        (self.theta.value(p.0), self.duty.map(|d| d.value(p.1)))
    }

    /// Lattice points in all.
    pub fn size(&self) -> usize {
        self.theta.len() * self.n_duty()
    }

    fn neighbours(&self, p: Point) -> Vec<Point> {
        let mut v = Vec::new();
        if p.0 > 0 {
            v.push((p.0 - 1, p.1));
        }
        if p.0 + 1 < self.theta.len() {
            v.push((p.0 + 1, p.1));
        }
        if p.1 > 0 {
            v.push((p.0, p.1 - 1));
        }
        if p.1 + 1 < self.n_duty() {
            v.push((p.0, p.1 + 1));
        }
        v
    }

    /// The first points: theta at a quarter, half and three quarters of its range (and the
    /// same for the duty, 3 x 3 points), enough for a first quadratic.
    fn initial(&self) -> Vec<Point> {
        let at = |n: usize| -> Vec<usize> {
            let mut v: Vec<usize> = [0.25, 0.5, 0.75]
                .iter()
                .map(|q| ((n - 1) as f64 * q).round() as usize)
                .collect();
            v.dedup();
            v
        };
        let ts = at(self.theta.len());
        let ds = at(self.n_duty());
        ts.iter()
            .flat_map(|t| ds.iter().map(move |d| (*t, *d)))
            .collect()
    }
}

/// How the search goes.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The seeds a point can be sailed on, in the order they are used.
    pub seeds: Vec<u64>,
    /// Seeds a new point is first sailed on (at least 2 when there are 2: the paired test
    /// needs a spread).
    pub first_seeds: usize,
    /// Stop after this many runs (None: no budget).
    pub max_runs: Option<usize>,
    /// Stop once the theta interval is at most this wide, degrees (None: go on until
    /// converged).
    pub tolerance_deg: Option<f64>,
    /// With a free duty: stop only once the duty interval is at most this wide too.
    pub duty_tolerance: Option<f64>,
}

/// One run the search asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ask {
    /// Heading angle, degrees.
    pub theta_deg: f64,
    /// Motor duty (None: the scenario's).
    pub motor_duty: Option<f64>,
    /// Seed.
    pub seed: u64,
}

/// Sails the runs the search asks for.
pub trait Sailor {
    /// The energy per loop of each run, J, in order; None for a run that failed or
    /// completed no loop.
    fn sail(&mut self, asks: &[Ask]) -> Result<Vec<Option<f64>>, String>;
}

/// Why the search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Every point that could still be the minimum was sailed on every seed, and each is
    /// bracketed by significantly worse points or the lattice's ends.
    Converged,
    /// The interval became narrower than the tolerance.
    Tolerance,
    /// The run budget is spent.
    Budget,
    /// Every lattice point was sailed on every seed.
    Exhausted,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StopReason::Converged => {
                "converged: every point that can still be the minimum was sailed on every seed, \
                 and significantly worse points (or the range's ends) bracket them"
            }
            StopReason::Tolerance => "the interval is within the tolerance",
            StopReason::Budget => "the run budget (--max-runs) is spent",
            StopReason::Exhausted => "every point of the lattice was sailed on every seed",
        })
    }
}

/// A sailed point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Heading angle, degrees.
    pub theta_deg: f64,
    /// Motor duty (None: the scenario's).
    pub motor_duty: Option<f64>,
    /// Energy per loop of each seed sailed, J (None: failed or no loop).
    pub energies_j: Vec<(u64, Option<f64>)>,
    /// Mean over the seeds with a value, J.
    pub mean_j: f64,
    /// Sample standard deviation over them, J.
    pub sd_j: f64,
    /// Whether it was a contender when the search stopped: it could still be the minimum of
    /// the mean over the search's seeds.
    pub contender: bool,
    /// Whether its mean is within the seeds' noise of the optimum's (its paired difference is
    /// not significantly above zero, as a sample of all seeds there could be): more seeds
    /// could still rank it first.
    pub within_noise: bool,
}

/// The best point and the confidence interval of its energy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Best {
    /// Heading angle, degrees.
    pub theta_deg: f64,
    /// Motor duty (None: the scenario's).
    pub motor_duty: Option<f64>,
    /// Mean energy per loop over its seeds, J.
    pub energy_j: f64,
    /// 95 % confidence interval of that mean (Student t over the seeds), J.
    pub energy_ci_j: (f64, f64),
    /// Seeds it was sailed on.
    pub seeds: usize,
}

/// The fitted quadratic surface (in-sample: fitted to the points it is drawn with).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    /// Centre of the normalised coordinates (theta, duty).
    pub center: (f64, f64),
    /// Scale of the normalised coordinates (theta, duty).
    pub scale: (f64, f64),
    /// Coefficients of 1, x, x² (and y, xy, y² with a free duty), x = (theta - c) / s.
    pub coef: Vec<f64>,
    /// The points fitted: (theta, duty) of each.
    pub points: Vec<(f64, Option<f64>)>,
}

impl Fit {
    /// Whether the surface is a bowl (positive curvature along theta, and a positive definite
    /// Hessian with a free duty): only a bowl has a minimum inside the points it was fitted
    /// to; a saddle's or a ridge's lowest lattice point is at the edge of the box for no
    /// reason of the data.
    pub fn convex(&self) -> bool {
        match self.coef[..] {
            [_, _, a] => a > 0.0,
            [_, _, a, _, b, c] => a > 0.0 && c > 0.0 && 4.0 * a * c - b * b > 0.0,
            _ => false,
        }
    }

    /// The surface at (theta, duty), J.
    pub fn at(&self, theta: f64, duty: Option<f64>) -> f64 {
        let b = basis(self, theta, duty);
        b.iter().zip(&self.coef).map(|(b, c)| b * c).sum()
    }
}

fn basis(f: &Fit, theta: f64, duty: Option<f64>) -> Vec<f64> {
    let x = (theta - f.center.0) / f.scale.0;
    match (f.coef.len(), duty) {
        (6, Some(d)) => {
            let y = (d - f.center.1) / f.scale.1;
            vec![1.0, x, x * x, y, x * y, y * y]
        }
        _ => vec![1.0, x, x * x],
    }
}

/// What the search found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The lattice searched.
    pub space: Space,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// The lowest mean sailed (None when no run gave a value).
    pub best: Option<Best>,
    /// The theta interval the minimum of the mean over the search's seeds lies in (where a
    /// grid on the same seeds would find it): the contenders, widened to any of their
    /// neighbours not yet sailed, degrees.
    pub theta_interval: (f64, f64),
    /// The theta range of the points within the seeds' noise of the optimum (see
    /// [`Sample::within_noise`]): where more seeds could still move the optimum, degrees.
    pub noise_theta_interval: (f64, f64),
    /// The same for the duty.
    pub duty_interval: Option<(f64, f64)>,
    /// The surface fitted last, and its continuous minimum within the lattice's range.
    pub fit: Option<Fit>,
    /// (theta, duty) where the fitted surface is lowest on a 10x finer lattice.
    pub fitted_minimum: Option<(f64, Option<f64>)>,
    /// Every point sailed.
    pub samples: Vec<Sample>,
    /// Runs the search used.
    pub runs: usize,
    /// Runs the full lattice on every seed would take.
    pub grid_runs: usize,
    /// Why it stopped.
    pub stop: StopReason,
    /// What each batch was for, in order.
    pub steps: Vec<String>,
}

/// Student t quantile at 97.5 % for `df` degrees of freedom (a table: df 1-30, then the
/// normal's 1.96), for the two-sided 95 % intervals and the one-sided contender test.
pub fn t975(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::INFINITY,
        d if d <= 30 => T[d - 1],
        _ => 1.96,
    }
}

/// Whether the paired differences `d` (at least one) are not significantly above zero: the
/// one-sided Student t bound at 97.5 % on the pooled `spread` (sd, degrees of freedom), with
/// the finite-population factor `sqrt(1 - k / n)` when `d` samples a population of `n` seeds.
/// With no spread yet nothing is significant.
fn not_above_zero(d: &[f64], spread: Option<(f64, usize)>, population: Option<usize>) -> bool {
    let Some((s, df)) = spread else {
        return true;
    };
    let k = d.len() as f64;
    let fpc = population.map_or(1.0, |n| (1.0 - k / n as f64).max(0.0).sqrt());
    mean_sd(d).0 - t975(df) * s * fpc / k.sqrt() <= 0.0
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len();
    if n == 0 {
        return (f64::NAN, 0.0);
    }
    let m = v.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    (m, sd)
}

/// The search's memory: per point, the value of each seed sailed (seed i at index i).
struct State<'a> {
    space: &'a Space,
    n_seeds: usize,
    samples: BTreeMap<Point, Vec<Option<f64>>>,
}

/// The analysis of the samples at one moment.
struct Analysis {
    best: Option<Point>,
    contenders: BTreeSet<Point>,
    fit: Option<Fit>,
}

impl State<'_> {
    fn have(&self, p: Point) -> usize {
        self.samples.get(&p).map_or(0, Vec::len)
    }

    fn values(&self, p: Point) -> Vec<f64> {
        self.samples
            .get(&p)
            .map(|v| v.iter().flatten().copied().collect())
            .unwrap_or_default()
    }

    /// Every seed sailed and none failed.
    fn feasible(&self, p: Point) -> bool {
        self.samples
            .get(&p)
            .is_some_and(|v| !v.is_empty() && v.iter().all(Option::is_some))
    }

    fn mean(&self, p: Point) -> f64 {
        mean_sd(&self.values(p)).0
    }

    /// The paired differences `p - q` on the seeds both have.
    fn diffs(&self, p: Point, q: Point) -> Vec<f64> {
        match (self.samples.get(&p), self.samples.get(&q)) {
            (Some(a), Some(b)) => a
                .iter()
                .zip(b)
                .filter_map(|(x, y)| Some((*x)? - (*y)?))
                .collect(),
            _ => Vec::new(),
        }
    }

    /// The lowest mean among the points sailed on every seed (or, before any is, among all).
    fn best(&self) -> Option<Point> {
        let pick = |complete: bool| {
            self.samples
                .keys()
                .copied()
                .filter(|p| self.feasible(*p) && (!complete || self.have(*p) == self.n_seeds))
                .min_by(|a, b| self.mean(*a).total_cmp(&self.mean(*b)).then(a.cmp(b)))
        };
        pick(true).or_else(|| pick(false))
    }

    /// The spread of the paired differences to `best`, pooled over every point with at least
    /// two common seeds (each point's differences about their own mean): its standard
    /// deviation and degrees of freedom. Pooling assumes one spread for every point's
    /// difference, as the same seeds give the same waves everywhere; it gives the test degrees
    /// of freedom that two or three seeds per point cannot.
    fn pooled_spread(&self, best: Point) -> Option<(f64, usize)> {
        let (mut ss, mut df) = (0.0, 0usize);
        for p in self.samples.keys().copied().filter(|p| *p != best) {
            let d = self.diffs(p, best);
            if d.len() >= 2 {
                let (m, _) = mean_sd(&d);
                ss += d.iter().map(|x| (x - m).powi(2)).sum::<f64>();
                df += d.len() - 1;
            }
        }
        (df > 0).then(|| ((ss / df as f64).sqrt(), df))
    }

    /// Whether `p` can still be the minimum of the mean over the search's seeds (the point a
    /// grid on the same seeds would find). With every seed sailed at both points the two means
    /// are known and compared as they are. Otherwise the paired differences `p - best` on
    /// their `k` common seeds predict the difference over all `n`: the seeds not sailed yet
    /// are the rest of a finite population, so the prediction's standard error is
    /// `s / sqrt(k)` times the finite-population factor `sqrt(1 - k / n)`, with `s` the pooled
    /// spread ([`Self::pooled_spread`]); `p` is a contender unless the one-sided Student t
    /// bound at 97.5 % is above zero. With no spread yet, nothing is excluded.
    fn contender(&self, p: Point, best: Point, spread: Option<(f64, usize)>) -> bool {
        if p == best {
            return true;
        }
        if !self.feasible(p) {
            return false;
        }
        let n = self.n_seeds;
        if self.have(p) == n && self.have(best) == n {
            return self.mean(p) <= self.mean(best);
        }
        let d = self.diffs(p, best);
        d.is_empty() || not_above_zero(&d, spread, Some(n))
    }

    /// Whether the population's mean at `p` (seeds beyond the search's) is not significantly
    /// above the best's: the same test as [`Self::contender`] without the finite-population
    /// factor, on the seeds `p` has. A point with no seed in common with the best is not
    /// judged (false).
    fn within_noise(&self, p: Point, best: Point, spread: Option<(f64, usize)>) -> bool {
        if p == best {
            return true;
        }
        let d = self.diffs(p, best);
        if !self.feasible(p) || d.is_empty() {
            return false;
        }
        not_above_zero(&d, spread, None)
    }

    /// The mean of `p` on the best point's seeds: best's mean plus the paired difference.
    fn adjusted_mean(&self, p: Point, best: Point) -> f64 {
        let d = self.diffs(p, best);
        if d.is_empty() || p == best {
            return self.mean(p);
        }
        self.mean(best) + mean_sd(&d).0
    }

    fn fit(&self, best: Point) -> Option<Fit> {
        let two_d = self.space.duty.is_some();
        let ncoef = if two_d { 6 } else { 3 };
        let (t, d) = (self.space.theta, self.space.duty);
        let scale = (
            ((t.hi - t.lo) / 2.0).max(t.step),
            d.map_or(1.0, |d| ((d.hi - d.lo) / 2.0).max(d.step)),
        );
        let mut pts: Vec<Point> = self
            .samples
            .keys()
            .copied()
            .filter(|p| self.feasible(*p))
            .collect();
        if pts.len() < ncoef {
            return None;
        }
        // The points nearest the best (normalised distance): a quadratic is a local model.
        let dist = |p: &Point| {
            let (a, b) = (self.space.value(*p), self.space.value(best));
            ((a.0 - b.0) / scale.0).powi(2)
                + match (a.1, b.1) {
                    (Some(x), Some(y)) => ((x - y) / scale.1).powi(2),
                    _ => 0.0,
                }
        };
        pts.sort_by(|a, b| dist(a).total_cmp(&dist(b)).then(a.cmp(b)));
        pts.truncate(if two_d { 10 } else { 5 });
        let (bt, bd) = self.space.value(best);
        let mut fit = Fit {
            center: (bt, bd.unwrap_or(0.0)),
            scale,
            coef: vec![0.0; ncoef],
            points: pts.iter().map(|p| self.space.value(*p)).collect(),
        };
        let rows: Vec<Vec<f64>> = pts
            .iter()
            .map(|p| {
                let (th, du) = self.space.value(*p);
                basis(&fit, th, du)
            })
            .collect();
        let w: Vec<f64> = pts
            .iter()
            .map(|p| (self.values(*p).len() as f64).sqrt())
            .collect();
        let a = nalgebra::DMatrix::from_fn(pts.len(), ncoef, |i, j| rows[i][j] * w[i]);
        let b =
            nalgebra::DVector::from_fn(pts.len(), |i, _| self.adjusted_mean(pts[i], best) * w[i]);
        let c = a.svd(true, true).solve(&b, 1e-10).ok()?;
        if c.iter().any(|v| !v.is_finite()) {
            return None;
        }
        fit.coef = c.iter().copied().collect();
        Some(fit)
    }

    /// The lattice point where the fit is lowest, within the fitted points' box widened by
    /// half its size (at least one step) on each side.
    fn fit_candidate(&self, fit: &Fit) -> Option<Point> {
        let s = self.space;
        let idx_t = |v: f64| ((v - s.theta.lo) / s.theta.step).round().max(0.0) as usize;
        let ts: Vec<usize> = fit.points.iter().map(|p| idx_t(p.0)).collect();
        let ds: Vec<usize> = match s.duty {
            Some(d) => fit
                .points
                .iter()
                .map(|p| ((p.1.unwrap_or(d.lo) - d.lo) / d.step).round().max(0.0) as usize)
                .collect(),
            None => vec![0],
        };
        let widen = |v: &[usize], n: usize| {
            let (lo, hi) = (*v.iter().min()?, *v.iter().max()?);
            let pad = ((hi - lo) / 2).max(1);
            Some((lo.saturating_sub(pad), (hi + pad).min(n - 1)))
        };
        let (t0, t1) = widen(&ts, s.theta.len())?;
        let (d0, d1) = widen(&ds, s.n_duty())?;
        (t0..=t1)
            .flat_map(|t| (d0..=d1).map(move |d| (t, d)))
            .min_by(|a, b| {
                let (fa, fb) = (s.value(*a), s.value(*b));
                fit.at(fa.0, fa.1)
                    .total_cmp(&fit.at(fb.0, fb.1))
                    .then(a.cmp(b))
            })
    }

    fn analyse(&self) -> Analysis {
        let Some(best) = self.best() else {
            return Analysis {
                best: None,
                contenders: BTreeSet::new(),
                fit: None,
            };
        };
        let spread = self.pooled_spread(best);
        let contenders = self
            .samples
            .keys()
            .copied()
            .filter(|p| self.contender(*p, best, spread))
            .collect();
        Analysis {
            best: Some(best),
            contenders,
            fit: self.fit(best),
        }
    }

    /// The hull of the contenders and of their neighbours not sailed yet, per axis.
    fn interval(&self, a: &Analysis) -> Option<((usize, usize), (usize, usize))> {
        let mut pts: Vec<Point> = a.contenders.iter().copied().collect();
        for c in &a.contenders {
            pts.extend(
                self.space
                    .neighbours(*c)
                    .into_iter()
                    .filter(|n| self.have(*n) == 0),
            );
        }
        let t = (
            pts.iter().map(|p| p.0).min()?,
            pts.iter().map(|p| p.0).max()?,
        );
        let d = (
            pts.iter().map(|p| p.1).min()?,
            pts.iter().map(|p| p.1).max()?,
        );
        Some((t, d))
    }

    /// The next batch: (point, seeds it should have), and what it is for.
    fn next(&self, a: &Analysis, first: usize) -> (Vec<(Point, usize)>, &'static str) {
        let all = self.n_seeds;
        let Some(best) = a.best else {
            // Nothing gave a value yet: the unsailed lattice points, a few at a time.
            let v: Vec<(Point, usize)> = (0..self.space.theta.len())
                .flat_map(|t| (0..self.space.n_duty()).map(move |d| (t, d)))
                .filter(|p| self.have(*p) == 0)
                .take(3)
                .map(|p| (p, first))
                .collect();
            return (v, "no run gave a value yet: more points");
        };
        if self.have(best) < all {
            return (vec![(best, all)], "the best point on every seed");
        }
        if let Some(c) = a
            .fit
            .as_ref()
            .filter(|f| f.convex())
            .and_then(|f| self.fit_candidate(f))
        {
            if self.have(c) == 0 {
                return (vec![(c, first)], "the fitted surface's minimum");
            }
        }
        let fresh = |p: &Point| self.have(*p) == 0;
        let v: Vec<(Point, usize)> = self
            .space
            .neighbours(best)
            .into_iter()
            .filter(fresh)
            .map(|p| (p, first))
            .collect();
        if !v.is_empty() {
            return (v, "the best point's neighbours");
        }
        let v: Vec<(Point, usize)> = a
            .contenders
            .iter()
            .filter(|p| self.have(**p) < all)
            .map(|p| (*p, all))
            .collect();
        if !v.is_empty() {
            return (v, "contenders on every seed");
        }
        let mut v: Vec<(Point, usize)> = a
            .contenders
            .iter()
            .flat_map(|c| self.space.neighbours(*c))
            .filter(fresh)
            .map(|p| (p, first))
            .collect();
        v.sort();
        v.dedup();
        (v, "the contenders' neighbours, to bracket them")
    }
}

/// Searches `space` for the lowest energy per loop, sailing through `sailor`; `log` hears a
/// line per batch.
pub fn search(
    space: &Space,
    settings: &Settings,
    sailor: &mut dyn Sailor,
    log: &mut dyn FnMut(&str),
) -> Result<Outcome, String> {
    let n_seeds = settings.seeds.len();
    if n_seeds == 0 {
        return Err("the search needs at least one seed".into());
    }
    let first = settings.first_seeds.clamp(1, n_seeds);
    let mut st = State {
        space,
        n_seeds,
        samples: BTreeMap::new(),
    };
    let mut runs = 0usize;
    let mut steps = Vec::new();
    let mut batch: Vec<(Point, usize)> = space.initial().into_iter().map(|p| (p, first)).collect();
    let mut why = "the first points";
    let stop = loop {
        let mut asks = Vec::new();
        let mut slots = Vec::new();
        for &(p, want) in &batch {
            let (theta_deg, motor_duty) = space.value(p);
            for k in st.have(p)..want.min(n_seeds) {
                asks.push(Ask {
                    theta_deg,
                    motor_duty,
                    seed: settings.seeds[k],
                });
                slots.push(p);
            }
        }
        let left = settings
            .max_runs
            .map_or(usize::MAX, |m| m.saturating_sub(runs));
        let cut = asks.len() > left;
        asks.truncate(left);
        slots.truncate(left);
        if !asks.is_empty() {
            let got = sailor.sail(&asks)?;
            if got.len() != asks.len() {
                return Err(format!(
                    "the sailor answered {} runs of {} asked",
                    got.len(),
                    asks.len()
                ));
            }
            for (p, v) in slots.iter().zip(got) {
                st.samples.entry(*p).or_default().push(v);
            }
            runs += asks.len();
            let line = format!(
                "{why}: {} runs at {} ({runs} runs so far)",
                asks.len(),
                describe(space, &batch)
            );
            log(&line);
            steps.push(line);
        }
        if cut || settings.max_runs.is_some_and(|m| runs >= m) {
            break StopReason::Budget;
        }
        let a = st.analyse();
        if let (Some(tol), Some(b), Some((t, d))) =
            (settings.tolerance_deg, a.best, st.interval(&a))
        {
            let t_ok = (space.theta.value(t.1) - space.theta.value(t.0)) <= tol + 1e-9;
            let d_ok = match (space.duty, settings.duty_tolerance) {
                (Some(ax), Some(dt)) => ax.value(d.1) - ax.value(d.0) <= dt + 1e-9,
                _ => true,
            };
            if t_ok && d_ok && st.have(b) == n_seeds {
                break StopReason::Tolerance;
            }
        }
        let (next, w) = st.next(&a, first);
        if next.is_empty() {
            let complete =
                st.samples.len() == space.size() && st.samples.values().all(|v| v.len() == n_seeds);
            break if complete {
                StopReason::Exhausted
            } else {
                StopReason::Converged
            };
        }
        batch = next;
        why = w;
    };
    Ok(outcome(&st, settings, runs, stop, steps))
}

fn describe(space: &Space, batch: &[(Point, usize)]) -> String {
    batch
        .iter()
        .map(|(p, _)| match space.value(*p) {
            (t, Some(d)) => format!("θ {t}° duty {d}"),
            (t, None) => format!("θ {t}°"),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn outcome(
    st: &State<'_>,
    settings: &Settings,
    runs: usize,
    stop: StopReason,
    steps: Vec<String>,
) -> Outcome {
    let space = *st.space;
    let a = st.analyse();
    let best = a.best.map(|b| {
        let v = st.values(b);
        let (m, sd) = mean_sd(&v);
        let half = if v.len() > 1 {
            t975(v.len() - 1) * sd / (v.len() as f64).sqrt()
        } else {
            f64::INFINITY
        };
        let (theta_deg, motor_duty) = space.value(b);
        Best {
            theta_deg,
            motor_duty,
            energy_j: m,
            energy_ci_j: (m - half, m + half),
            seeds: v.len(),
        }
    });
    let (ti, di) = st
        .interval(&a)
        .unwrap_or(((0, space.theta.len() - 1), (0, 0)));
    let fitted_minimum = a.fit.as_ref().map(|f| {
        let fine = |ax: Axis| Axis {
            step: ax.step / 10.0,
            ..ax
        };
        let (ft, fd) = (fine(space.theta), space.duty.map(fine));
        let nd = fd.map_or(1, |d| d.len());
        (0..ft.len())
            .flat_map(|t| (0..nd).map(move |d| (t, d)))
            .map(|(t, d)| (ft.value(t), fd.map(|a| a.value(d))))
            .min_by(|x, y| f.at(x.0, x.1).total_cmp(&f.at(y.0, y.1)))
            .unwrap_or((space.theta.lo, None))
    });
    let spread = a.best.and_then(|b| st.pooled_spread(b));
    let samples = st
        .samples
        .iter()
        .map(|(p, v)| {
            let (theta_deg, motor_duty) = space.value(*p);
            let (mean_j, sd_j) = mean_sd(&st.values(*p));
            Sample {
                theta_deg,
                motor_duty,
                energies_j: settings
                    .seeds
                    .iter()
                    .copied()
                    .zip(v.iter().copied())
                    .collect(),
                mean_j,
                sd_j,
                contender: a.contenders.contains(p),
                within_noise: a.best.is_some_and(|b| st.within_noise(*p, b, spread)),
            }
        })
        .collect::<Vec<Sample>>();
    let noise_theta_interval = samples
        .iter()
        .filter(|s| s.within_noise)
        .map(|s| s.theta_deg)
        .fold(None, |acc: Option<(f64, f64)>, t| {
            Some(acc.map_or((t, t), |(a, b)| (a.min(t), b.max(t))))
        });
    Outcome {
        space,
        seeds: settings.seeds.clone(),
        best,
        theta_interval: (space.theta.value(ti.0), space.theta.value(ti.1)),
        noise_theta_interval: noise_theta_interval
            .unwrap_or((space.theta.value(ti.0), space.theta.value(ti.1))),
        duty_interval: space.duty.map(|d| (d.value(di.0), d.value(di.1))),
        fit: a.fit,
        fitted_minimum,
        samples,
        runs,
        grid_runs: space.size() * settings.seeds.len(),
        stop,
        steps,
    }
}

/// Sails the runs of a search through the campaign machinery: the scenario's setup, on its
/// rig (or the `--rig` it was loaded on), into `out` (`runs/<id>/` as a campaign's, with
/// `campaign.json`, `results.csv` and `summary.json` of every run the search sailed). A run
/// found finished in `out` is read back, not sailed again: a second search resumes.
#[derive(Debug)]
pub struct CampaignSailor<'a> {
    campaign: &'a Campaign,
    out: PathBuf,
    opts: campaign::Options,
    base: RunKey,
    keys: Vec<RunKey>,
    /// Runs sailed now (the others were read back).
    pub sailed: usize,
    /// Runs read back from an earlier search.
    pub kept: usize,
    /// Runs that failed, with why.
    pub failed: Vec<(String, String)>,
    /// Sim seconds sailed now.
    pub sim_s: f64,
}

impl<'a> CampaignSailor<'a> {
    /// A sailor of `campaign`'s setup into `out`. The wind and the bound are the scenario's
    /// (a list of one value is that value; more than one is refused by [`space_of`]).
    pub fn new(campaign: &'a Campaign, out: &Path, opts: campaign::Options) -> Self {
        let r = &campaign.scenario.runs;
        let one = |v: &Option<Vec<f64>>| v.as_ref().and_then(|v| v.first().copied());
        Self {
            campaign,
            out: out.to_path_buf(),
            opts,
            base: RunKey::new(
                0.0,
                one(&r.wind_speed_m_s),
                one(&r.motor_duty),
                one(&r.motor_bound_deg),
                0,
            ),
            keys: Vec::new(),
            sailed: 0,
            kept: 0,
            failed: Vec::new(),
            sim_s: 0.0,
        }
    }

    fn key(&self, a: &Ask) -> RunKey {
        RunKey::new(
            a.theta_deg,
            self.base.wind_m_s,
            a.motor_duty.or(self.base.motor_duty),
            self.base.motor_bound_deg,
            a.seed,
        )
    }

    /// Writes the directory's `campaign.json`, `results.*` and `summary.json` over every run
    /// the search sailed (sailing none).
    pub fn finish(
        &mut self,
    ) -> Result<sailbench_scenarios::summary::Summary, campaign::CampaignError> {
        let c = self.with(self.keys.clone());
        let opts = campaign::Options {
            max_runs: Some(0),
            ..self.opts.clone()
        };
        Ok(campaign::run(&c, &self.out, opts)?.summary)
    }

    fn with(&self, keys: Vec<RunKey>) -> Campaign {
        Campaign {
            runs: self.campaign.runs.with_keys(keys),
            ..self.campaign.clone()
        }
    }
}

impl Sailor for CampaignSailor<'_> {
    fn sail(&mut self, asks: &[Ask]) -> Result<Vec<Option<f64>>, String> {
        let keys: Vec<RunKey> = asks.iter().map(|a| self.key(a)).collect();
        for k in &keys {
            if !self.keys.iter().any(|h| h.id == k.id) {
                self.keys.push(k.clone());
            }
        }
        let c = self.with(keys.clone());
        let o = campaign::run(&c, &self.out, self.opts.clone()).map_err(|e| e.to_string())?;
        self.sailed += o.ran;
        self.kept += o.skipped;
        self.sim_s += o.sim_s;
        for e in &o.errors {
            self.failed.push((e.id.clone(), e.reason.clone()));
        }
        if self
            .opts
            .stop
            .as_ref()
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst))
        {
            return Err(
                "stopped by a signal: the finished runs are kept, `optimize` again resumes".into(),
            );
        }
        Ok(keys
            .iter()
            .map(|k| {
                o.results.iter().find(|r| r.id == k.id).and_then(|r| {
                    let n = r.record.loops.len();
                    (n > 0).then(|| r.record.total_energy_j / n as f64)
                })
            })
            .collect())
    }
}

/// The search space of a scenario: theta from its smallest to its largest `runs.theta_deg`
/// every `theta_step` degrees; the duty likewise over `runs.motor_duty` when it lists more
/// than one. A swept wind or bound (more than one value) is refused: the search is over
/// theta and duty only.
pub fn space_of(campaign: &Campaign, theta_step: f64, duty_step: f64) -> Result<Space, String> {
    let r = &campaign.scenario.runs;
    let file = campaign.file.display();
    for (key, v) in [
        ("runs.wind_speed_m_s", &r.wind_speed_m_s),
        ("runs.motor_bound_deg", &r.motor_bound_deg),
    ] {
        if let Some(v) = v.as_ref().filter(|v| v.len() > 1) {
            return Err(format!(
                "{file}: key `{key}`: {} values: expected at most one for `optimize` (it \
                 searches theta and the motor duty; run one search per value)",
                v.len()
            ));
        }
    }
    let range = |v: &[f64]| {
        (
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    let (lo, hi) = range(&r.theta_deg);
    // theta is in (0, 90) and the duty in (0, 1) (the scenario's rules): a step is at most
    // that wide, so every value the search and its plot compute stays finite.
    let theta = lattice(
        "--theta-step",
        " degrees",
        (lo, hi),
        theta_step,
        sailbench_geometry::THETA_MAX_DEG - sailbench_geometry::THETA_MIN_DEG,
        "runs.theta_deg",
    )?;
    let duty = match &r.motor_duty {
        Some(d) if d.len() > 1 => Some(lattice(
            "--duty-step",
            "",
            range(d),
            duty_step,
            1.0,
            "runs.motor_duty",
        )?),
        _ => {
            // Not searched, but a step given must still be one.
            lattice("--duty-step", "", (0.0, 0.0), duty_step, 1.0, "")?;
            None
        }
    };
    let space = Space { theta, duty };
    let points = space.theta.len().saturating_mul(space.n_duty());
    if points > MAX_LATTICE_POINTS {
        return Err(format!(
            "--theta-step {theta_step} and --duty-step {duty_step}: {} x {} = {points} \
             lattice points from {file}: expected at most {MAX_LATTICE_POINTS} (larger steps)",
            space.theta.len(),
            space.n_duty()
        ));
    }
    Ok(space)
}

/// The most lattice points a search may have, its axes together. A search sails a few dozen;
/// 100 000 is theta every 0.001 degrees over the whole of (0, 90), far finer than the
/// seeds' noise resolves, and it keeps the outcome's fitted minimum (sought on a lattice
/// ten times finer per axis) within 10^7 evaluations of the fit.
pub const MAX_LATTICE_POINTS: usize = 100_000;

/// The axis `lo..=hi` every `step` for the option `flag`: `step` must be finite, positive,
/// at most `width` (the whole range its values may take) and give at most
/// [`MAX_LATTICE_POINTS`] values; the count is worked out in floating point before any
/// lattice exists. `unit` follows `width` in the error (" degrees", or nothing for a duty);
/// `key` names the scenario's list the range comes from.
fn lattice(
    flag: &str,
    unit: &str,
    (lo, hi): (f64, f64),
    step: f64,
    width: f64,
    key: &str,
) -> Result<Axis, String> {
    // As given on the command line, not 309 digits long.
    let shown = |v: f64| {
        if v != 0.0 && !(1e-6..1e9).contains(&v.abs()) {
            format!("{v:e}")
        } else {
            format!("{v}")
        }
    };
    let step_shown = shown(step);
    if !(step.is_finite() && step > 0.0 && step <= width) {
        return Err(format!(
            "{flag} {step_shown}: expected a positive step of at most {width}{unit} (the width \
             of the range it divides)"
        ));
    }
    let count = ((hi - lo) / step).floor() + 1.0;
    // Also refuses a count that is not a number.
    if count.is_nan() || count > MAX_LATTICE_POINTS as f64 {
        return Err(format!(
            "{flag} {step_shown}: {} lattice points from {lo} to {hi} (`{key}`): expected at \
             most {MAX_LATTICE_POINTS} (a larger step)",
            shown(count)
        ));
    }
    Ok(Axis { lo, hi, step })
}

/// What `sailbench optimize` is asked: the scenario, where, and how the search goes.
#[derive(Debug, Clone)]
pub struct Request {
    /// The scenario file.
    pub file: PathBuf,
    /// The rig instead of the scenario's (a shipped rig's name or a rig file's path).
    pub rig: Option<String>,
    /// The output directory (a search's directory is resumed).
    pub out: PathBuf,
    /// How the runs are sailed (jobs, processes, Ctrl-C); `max_runs` and `shard` are unused.
    pub campaign: campaign::Options,
    /// Theta lattice spacing, degrees.
    pub theta_step: f64,
    /// Duty lattice spacing.
    pub duty_step: f64,
    /// Seeds a new point is first sailed on.
    pub first_seeds: usize,
    /// Run budget of one search.
    pub max_runs: Option<usize>,
    /// Theta interval width to stop at, degrees.
    pub tolerance_deg: Option<f64>,
    /// Duty interval width to stop at.
    pub duty_tolerance: Option<f64>,
}

/// One search done: what it found and how its runs went.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Report {
    /// The scenario's name.
    pub scenario: String,
    /// The rig the runs sailed on.
    pub rig: String,
    /// Its directory.
    pub dir: PathBuf,
    /// Gust strength: the factor on the scenario's gust sigmas (1: as the scenario says).
    pub gust_scale: f64,
    /// The gusts' speed and direction sigmas, m/s and degrees.
    pub gust_sigma: (f64, f64),
    /// The search.
    pub outcome: Outcome,
    /// Runs sailed now.
    pub sailed: usize,
    /// Runs read back from an earlier search in the directory.
    pub kept: usize,
    /// Runs that failed (id, why).
    pub failed: Vec<(String, String)>,
    /// Sim seconds sailed now.
    pub sim_s: f64,
    /// Files written (`optimize.json`, the plot).
    pub written: Vec<PathBuf>,
}

impl Report {
    /// The search's closing lines: its runs, why it stopped, where its results are, then
    /// each failed run.
    pub fn closing_text(&self) -> String {
        format!(
            "optimize: {} runs ({} sailed now, {:.0} s sim), stopped: {}; plot and results in {}\n{}",
            self.outcome.runs,
            self.sailed,
            self.sim_s,
            self.outcome.stop,
            self.dir.display(),
            sailbench_scenarios::summary::failed_lines(self.failed.iter().map(|(id, why)| (id, why)))
        )
    }
}

/// The rig a search of `file` (on `rig`, when given) sails on, as far as it resolves; a rig
/// that does not resolve is the search's error to report.
pub fn rig_of(file: &Path, rig: Option<&str>) -> Option<sailbench_rigs::rig::Rig> {
    match rig {
        Some(r) => sailbench_rigs::rig::Rig::resolve(r).ok(),
        None => <sailbench_scenarios::Scenario as sailbench_params::ParamsFile>::load(file)
            .ok()
            .and_then(|s| sailbench_rigs::rig::Rig::resolve(&s.rig).ok()),
    }
}

/// Why `optimize` could not run (the search's own errors are [`crate::study::StudyError::Input`]).
pub type OptimizeError = crate::study::StudyError;

/// One search of `req` with the gusts' sigmas scaled by `gust_scale`, into `dir`.
fn search_one(
    req: &Request,
    gust_scale: f64,
    dir: &Path,
    log: &mut dyn FnMut(&str),
) -> Result<Report, OptimizeError> {
    let plain = Campaign::load_on(&req.file, req.rig.as_deref())?;
    let w0 = plain
        .runs
        .get(0)
        .map(|r| r.setup.physics.env.wind)
        .ok_or_else(|| crate::study::StudyError::Input("the scenario has no runs".into()))?;
    let sigma = (
        w0.gust_speed_sigma_m_s * gust_scale,
        w0.gust_direction_sigma_deg * gust_scale,
    );
    let c = if gust_scale == 1.0 {
        plain
    } else {
        Campaign::load_edited(&req.file, req.rig.as_deref(), |s| {
            s.wind.gust_speed_sigma_m_s = Some(sigma.0);
            s.wind.gust_direction_sigma_deg = Some(sigma.1);
        })?
    };
    let space =
        space_of(&c, req.theta_step, req.duty_step).map_err(crate::study::StudyError::Input)?;
    let settings = Settings {
        seeds: c.scenario.seeds(),
        first_seeds: req.first_seeds,
        max_runs: req.max_runs,
        tolerance_deg: req.tolerance_deg,
        duty_tolerance: req.duty_tolerance,
    };
    let opts = campaign::Options {
        progress: false,
        max_runs: None,
        shard: None,
        ..req.campaign.clone()
    };
    let mut sailor = CampaignSailor::new(&c, dir, opts);
    let outcome =
        search(&space, &settings, &mut sailor, log).map_err(crate::study::StudyError::Input)?;
    sailor.finish()?;
    let title = format!(
        "{}: energy per loop, gusts x{gust_scale} (σ {:.3} m/s, {:.1}°)",
        c.scenario.name, sigma.0, sigma.1
    );
    let mut report = Report {
        scenario: c.scenario.name.clone(),
        rig: c.layout.name().to_string(),
        dir: dir.to_path_buf(),
        gust_scale,
        gust_sigma: sigma,
        outcome,
        sailed: sailor.sailed,
        kept: sailor.kept,
        failed: sailor.failed.clone(),
        sim_s: sailor.sim_s,
        written: Vec::new(),
    };
    report.written = crate::optimize_report::write(dir, &report, &title)?;
    Ok(report)
}

/// `sailbench optimize`: the search of `req` into `req.out`; with `gust_scales`, one search
/// per gust strength into `req.out/gusts-x<scale>/` and a summary of how the optimum moves
/// (`robustness.md`, `robustness.svg`/`.png` in `req.out`).
pub fn optimize(
    req: &Request,
    gust_scales: &[f64],
    log: &mut dyn FnMut(&str),
) -> Result<Vec<Report>, OptimizeError> {
    if gust_scales.is_empty() {
        return Ok(vec![search_one(req, 1.0, &req.out, log)?]);
    }
    let mut reports = Vec::new();
    for &g in gust_scales {
        if !(g.is_finite() && g >= 0.0) {
            return Err(crate::study::StudyError::Input(format!(
                "--gust-scales: {g}: expected factors >= 0 on the scenario's gust sigmas"
            )));
        }
        let dir = req.out.join(format!("gusts-x{g}"));
        log(&format!(
            "gust strength x{g}: searching into {}",
            dir.display()
        ));
        reports.push(search_one(req, g, &dir, log)?);
    }
    crate::optimize_report::write_robustness(&req.out, &reports)?;
    Ok(reports)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic bench: a smooth bowl with its minimum between lattice points, a seed
    /// effect shared by every point (as the same seeds give the same waves everywhere) and a
    /// noise of its own per point and seed.
    struct Bowl {
        theta0: f64,
        duty0: f64,
        noise: f64,
        asked: usize,
    }

    fn hash(a: f64, b: f64, s: u64) -> f64 {
        let mut h =
            (a.to_bits() ^ b.to_bits().rotate_left(21) ^ s.wrapping_mul(0x9e37_79b9_7f4a_7c15))
                .wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h ^= h >> 31;
        h = h.wrapping_mul(0x94d0_49bb_1331_11eb);
        h ^= h >> 29;
        (h >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    impl Bowl {
        fn energy(&self, theta: f64, duty: Option<f64>, seed: u64) -> f64 {
            let d = duty.unwrap_or(self.duty0);
            400.0
                + 0.8 * (theta - self.theta0).powi(2)
                + 900.0 * (d - self.duty0).powi(2)
                + 15.0 * hash(1.0, 2.0, seed)
                + self.noise * hash(theta, d, seed)
        }
    }

    impl Sailor for Bowl {
        fn sail(&mut self, asks: &[Ask]) -> Result<Vec<Option<f64>>, String> {
            self.asked += asks.len();
            Ok(asks
                .iter()
                .map(|a| Some(self.energy(a.theta_deg, a.motor_duty, a.seed)))
                .collect())
        }
    }

    fn settings(seeds: u64) -> Settings {
        Settings {
            seeds: (1..=seeds).collect(),
            first_seeds: 2,
            max_runs: None,
            tolerance_deg: None,
            duty_tolerance: None,
        }
    }

    /// The lattice point with the lowest mean over the seeds, as a full grid would find it.
    fn grid_argmin(b: &Bowl, space: &Space, seeds: &[u64]) -> (f64, Option<f64>) {
        (0..space.theta.len())
            .flat_map(|t| (0..space.n_duty()).map(move |d| (t, d)))
            .map(|p| space.value(p))
            .min_by(|x, y| {
                let m = |p: &(f64, Option<f64>)| {
                    seeds.iter().map(|s| b.energy(p.0, p.1, *s)).sum::<f64>()
                };
                m(x).total_cmp(&m(y))
            })
            .expect("a lattice")
    }

    fn theta_space(lo: f64, hi: f64) -> Space {
        Space {
            theta: Axis { lo, hi, step: 1.0 },
            duty: None,
        }
    }

    #[test]
    fn finds_the_grids_minimum_in_a_third_of_its_runs() {
        for (theta0, noise) in [(41.3, 6.0), (36.6, 6.0), (52.8, 3.0), (44.5, 10.0)] {
            let mut b = Bowl {
                theta0,
                duty0: 0.6,
                noise,
                asked: 0,
            };
            let space = theta_space(30.0, 60.0);
            let s = settings(4);
            let o = search(&space, &s, &mut b, &mut |_| {}).expect("search");
            let want = grid_argmin(&b, &space, &s.seeds);
            let best = o.best.expect("a best point");
            assert_eq!(
                (best.theta_deg, best.motor_duty),
                want,
                "bowl at {theta0}: {:#?}",
                o.steps
            );
            assert_eq!(o.stop, StopReason::Converged);
            assert_eq!(o.runs, b.asked);
            assert!(
                o.runs * 3 <= o.grid_runs,
                "{} runs of a grid's {}",
                o.runs,
                o.grid_runs
            );
            assert!(o.theta_interval.0 <= best.theta_deg && best.theta_deg <= o.theta_interval.1);
            let (lo, hi) = best.energy_ci_j;
            assert!(lo < best.energy_j && best.energy_j < hi);
            // The fitted surface's continuous minimum is near the bowl's (a quadratic fits
            // a quadratic; the noise moves it a little).
            let (ft, _) = o.fitted_minimum.expect("a fit");
            assert!((ft - theta0).abs() < 2.0, "fitted {ft}, bowl {theta0}");
        }
    }

    #[test]
    fn a_free_duty_is_searched_in_two_dimensions() {
        let mut b = Bowl {
            theta0: 43.4,
            duty0: 0.47,
            noise: 4.0,
            asked: 0,
        };
        let space = Space {
            theta: Axis {
                lo: 30.0,
                hi: 60.0,
                step: 1.0,
            },
            duty: Some(Axis {
                lo: 0.2,
                hi: 1.0,
                step: 0.05,
            }),
        };
        let s = settings(3);
        let o = search(&space, &s, &mut b, &mut |_| {}).expect("search");
        let best = o.best.expect("best");
        assert_eq!(
            (best.theta_deg, best.motor_duty),
            grid_argmin(&b, &space, &s.seeds)
        );
        assert!(o.runs * 10 <= o.grid_runs, "{} of {}", o.runs, o.grid_runs);
        assert!(o.duty_interval.is_some());
    }

    #[test]
    fn the_budget_and_the_tolerance_stop_it_and_say_so() {
        let space = theta_space(30.0, 60.0);
        let mut b = Bowl {
            theta0: 41.3,
            duty0: 0.6,
            noise: 6.0,
            asked: 0,
        };
        let s = Settings {
            max_runs: Some(7),
            ..settings(4)
        };
        let o = search(&space, &s, &mut b, &mut |_| {}).expect("search");
        assert_eq!((o.stop, o.runs, b.asked), (StopReason::Budget, 7, 7));
        // A wide tolerance stops before convergence; a converged search used more runs.
        let full = search(&space, &settings(4), &mut b, &mut |_| {}).expect("search");
        let s = Settings {
            tolerance_deg: Some(6.0),
            ..settings(4)
        };
        let o = search(&space, &s, &mut b, &mut |_| {}).expect("search");
        assert_eq!(o.stop, StopReason::Tolerance);
        assert!(o.theta_interval.1 - o.theta_interval.0 <= 6.0);
        assert!(o.runs < full.runs, "{} vs {}", o.runs, full.runs);
    }

    #[test]
    fn failed_runs_never_win_and_a_lattice_sailed_whole_is_exhausted() {
        struct Cliff;
        impl Sailor for Cliff {
            fn sail(&mut self, asks: &[Ask]) -> Result<Vec<Option<f64>>, String> {
                // theta 31 would be the lowest, but its runs fail.
                Ok(asks
                    .iter()
                    .map(|a| (a.theta_deg != 31.0).then_some(90.0 + a.theta_deg + a.seed as f64))
                    .collect())
            }
        }
        let o = search(
            &theta_space(30.0, 32.0),
            &settings(2),
            &mut Cliff,
            &mut |_| {},
        )
        .expect("search");
        let best = o.best.expect("best");
        assert_ne!(best.theta_deg, 31.0);
        assert!(o
            .samples
            .iter()
            .any(|s| s.theta_deg == 31.0 && !s.contender));
        assert_eq!(o.stop, StopReason::Converged);
        // Two points, both sailed on every seed: nothing is left.
        let mut b = Bowl {
            theta0: 40.0,
            duty0: 0.6,
            noise: 1.0,
            asked: 0,
        };
        let o =
            search(&theta_space(40.0, 41.0), &settings(2), &mut b, &mut |_| {}).expect("search");
        assert_eq!((o.stop, o.runs), (StopReason::Exhausted, 4));
    }

    #[test]
    fn only_a_bowl_sends_the_search_to_its_minimum() {
        let f = |coef: Vec<f64>| Fit {
            center: (40.0, 0.6),
            scale: (10.0, 0.4),
            coef,
            points: Vec::new(),
        };
        assert!(f(vec![250.0, 1.0, 3.0]).convex());
        // Concave along theta: its lowest lattice point is an end of the box.
        assert!(!f(vec![250.0, 1.0, -3.0]).convex());
        assert!(f(vec![250.0, 1.0, 3.0, 0.5, 1.0, 2.0]).convex());
        // A saddle: both curvatures positive, the cross term larger.
        assert!(!f(vec![250.0, 1.0, 3.0, 0.5, 6.0, 2.0]).convex());
    }

    #[test]
    fn axes_count_and_round_their_values() {
        let a = Axis {
            lo: 0.2,
            hi: 1.0,
            step: 0.05,
        };
        assert_eq!(a.len(), 17);
        assert_eq!(a.value(7), 0.55);
        assert_eq!(theta_space(35.0, 35.0).theta.len(), 1);
        assert_eq!(t975(1), 12.706);
        assert_eq!(t975(100), 1.96);
    }

    #[test]
    fn a_step_must_be_finite_positive_and_give_a_bounded_lattice() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("s.toml");
        std::fs::write(
            &p,
            "name = \"s\"\n[runs]\ntheta_deg = [30, 50]\nmotor_duty = [0.3, 0.9]\nloops = 1\n\
             seeds = [1, 2]\n",
        )
        .unwrap();
        let c = Campaign::load(&p).unwrap();
        let ok = space_of(&c, 1.0, 0.05).unwrap();
        assert_eq!((ok.theta.len(), ok.n_duty()), (21, 13));
        for (t, d, flag) in [
            (1.7e308, 0.05, "--theta-step 1.7e308"),
            (1.0, 1e308, "--duty-step 1e308"),
            (f64::NAN, 0.05, "--theta-step NaN"),
            (f64::INFINITY, 0.05, "--theta-step inf"),
            (0.0, 0.05, "--theta-step 0"),
            (-1.0, 0.05, "--theta-step -1"),
            (91.0, 0.05, "--theta-step 91"),
            (1.0, -0.0, "--duty-step -0"),
            (1e-9, 0.05, "--theta-step 1e-9"),
            (1.0, 1e-300, "--duty-step 1e-300"),
            (0.001, 0.001, "--theta-step 0.001 and --duty-step 0.001"),
        ] {
            let e = space_of(&c, t, d).unwrap_err();
            assert!(
                e.starts_with(flag) && e.contains("expected"),
                "{t} {d}: {e}"
            );
        }
        assert!(space_of(&c, 1e-9, 0.05)
            .unwrap_err()
            .contains("lattice points"));
        // A fixed duty is not searched, but its step is checked all the same.
        std::fs::write(&p, "name = \"s\"\n[runs]\ntheta_deg = [40]\nloops = 1\n").unwrap();
        let c = Campaign::load(&p).unwrap();
        assert_eq!(space_of(&c, 5.0, 0.05).unwrap().size(), 1);
        assert!(space_of(&c, 1.0, 1e308)
            .unwrap_err()
            .starts_with("--duty-step"));
    }
}
