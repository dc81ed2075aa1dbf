//! Sail chooser: the Phi of greatest forward force for the current tack and |theta|, converted
//! to the sail angle relative to the hull (paper section II-C; top-level `CONVENTIONS.md`,
//! section "Sail angle and Phi").

use std::path::Path;

use crate::error::{MapError, SailError};
use crate::force_map::ForceMap;
use sailbench_geometry::angle::phi_to_sail_angle;
use sailbench_geometry::Tack;

/// Reachable sail angles relative to the hull, degrees (servo range).
pub const SAIL_LIMIT_DEG: f64 = 90.0;

/// The chooser's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SailChoice {
    /// The tack the map was read for.
    pub tack: Tack,
    /// `|theta|` asked for, degrees.
    pub theta_deg: f64,
    /// Signed heading relative to the wind used for the conversion: `+theta` on the right tack,
    /// `-theta` on the left.
    pub theta_s_deg: f64,
    /// The chosen Phi (a column of the map), degrees in [0, 360).
    pub phi_deg: f64,
    /// Sail angle relative to the hull, degrees in [-90, 90]; + = boom out to starboard.
    pub sail_angle_deg: f64,
    /// Forward force at the choice, newtons, linearly interpolated between theta rows.
    pub f_forward_n: f64,
}

/// Picks the sail setting from a loaded [`ForceMap`]. There is no fallback rule: without a valid
/// map there is no chooser (a missing or bad map is a [`MapError`]).
#[derive(Debug, Clone)]
pub struct SailChooser {
    /// Shared: every run of a campaign sails with one map, and a copy is 0.2 MB.
    map: std::sync::Arc<ForceMap>,
    /// Per tack (right, left), per theta row interval: the map's columns by an upper bound of
    /// their interpolated force, greatest first (see [`ScanOrder`]). Shared like the map.
    order: std::sync::Arc<[ScanOrder; 2]>,
}

/// The columns of one tack's grid in the order [`SailChooser::choose`] tries them: for row
/// interval `i` (rows `i` and `i + 1`, or the last row alone), `(bound, k)` with `bound =
/// max(f[i][k], f[i + 1][k])`, greatest bound first, then the smaller column. A force
/// interpolated between the two rows never exceeds its bound, so once the best force found
/// is above the next bound (by more than the rounding of the interpolation) no later column
/// can win or tie: the scan of every Phi on every step, a quarter of a run's time, ends after
/// a few columns with the same answer.
#[derive(Debug)]
struct ScanOrder {
    by_interval: Vec<Vec<(f64, usize)>>,
    /// Allowance for the interpolation's rounding: 1e-9 of the largest |force| of the grid.
    margin: f64,
}

impl ScanOrder {
    fn new(g: &crate::force_map::TackGrid) -> Self {
        let n = g.thetas.len();
        let by_interval = (0..n)
            .map(|i| {
                let j = (i + 1).min(n - 1);
                let mut v: Vec<(f64, usize)> = (0..g.phis.len())
                    .map(|k| (g.f[i][k].max(g.f[j][k]), k))
                    .collect();
                v.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
                v
            })
            .collect();
        let max_abs = g.f.iter().flatten().fold(0.0f64, |m, f| m.max(f.abs()));
        Self {
            by_interval,
            margin: 1e-9 * max_abs + f64::MIN_POSITIVE,
        }
    }
}

impl SailChooser {
    /// A chooser over an already loaded map.
    pub fn new(map: ForceMap) -> Self {
        let order = [
            ScanOrder::new(map.grid(Tack::Right)),
            ScanOrder::new(map.grid(Tack::Left)),
        ];
        Self {
            map: std::sync::Arc::new(map),
            order: std::sync::Arc::new(order),
        }
    }

    /// Loads the map file and builds the chooser.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, MapError> {
        ForceMap::load(path).map(Self::new)
    }

    /// The map in use.
    pub fn map(&self) -> &ForceMap {
        &self.map
    }

    /// The best sail setting for `tack` at `|theta| = theta_deg`.
    ///
    /// F_forward is interpolated linearly between the two theta rows around `theta_deg` (each
    /// tack's grid shares its Phi columns). Each Phi column is converted with
    /// `sail = -wrap180(Phi - theta_s - 180)` at `theta_s = tack.sign() * theta_deg`; columns
    /// whose sail angle is outside [-90, 90] are skipped. Among the rest the greatest force wins;
    /// ties go to the smaller Phi.
    pub fn choose(&self, tack: Tack, theta_deg: f64) -> Result<SailChoice, SailError> {
        let g = self.map.grid(tack);
        let (min, max) = (g.thetas[0], g.thetas[g.thetas.len() - 1]);
        if !(theta_deg >= min && theta_deg <= max) {
            return Err(SailError::ThetaOutOfRange {
                tack,
                theta_deg,
                min,
                max,
            });
        }
        let (i, j, w) = rows(g, theta_deg);
        let theta_s = tack.sign() * theta_deg;
        let order = &self.order[match tack {
            Tack::Right => 0,
            Tack::Left => 1,
        }];
        // (column, force) of the best so far: the greatest force, ties to the smaller column,
        // as a scan of every column in order finds it.
        let mut best: Option<(usize, f64)> = None;
        for &(bound, k) in &order.by_interval[i] {
            if best.is_some_and(|(_, f)| bound + order.margin < f) {
                break;
            }
            if sail_angle_in_range(g.phis[k], theta_s).abs() > SAIL_LIMIT_DEG {
                continue;
            }
            let f = g.f[i][k] + w * (g.f[j][k] - g.f[i][k]);
            if best.is_none_or(|(bk, bf)| f > bf || (f == bf && k < bk)) {
                best = Some((k, f));
            }
        }
        let (k, f) = best.ok_or(SailError::NoReachableCell { tack, theta_deg })?;
        Ok(SailChoice {
            tack,
            theta_deg,
            theta_s_deg: theta_s,
            phi_deg: g.phis[k],
            sail_angle_deg: sail_angle_in_range(g.phis[k], theta_s),
            f_forward_n: f,
        })
    }

    /// [`Self::choose`] by a scan of every column, as it was written first: the reference the
    /// ordered scan is tested against.
    #[cfg(test)]
    fn choose_by_full_scan(&self, tack: Tack, theta_deg: f64) -> Option<SailChoice> {
        let g = self.map.grid(tack);
        let (i, j, w) = rows(g, theta_deg);
        let theta_s = tack.sign() * theta_deg;
        let mut best: Option<SailChoice> = None;
        for (k, &phi) in g.phis.iter().enumerate() {
            let sail = sail_angle_in_range(phi, theta_s);
            if sail.abs() > SAIL_LIMIT_DEG {
                continue;
            }
            let f = g.f[i][k] + w * (g.f[j][k] - g.f[i][k]);
            if best.is_none_or(|b| f > b.f_forward_n) {
                best = Some(SailChoice {
                    tack,
                    theta_deg,
                    theta_s_deg: theta_s,
                    phi_deg: phi,
                    sail_angle_deg: sail,
                    f_forward_n: f,
                });
            }
        }
        best
    }
    /// Same as [`choose`](Self::choose) with the tack taken from the sign of the signed heading
    /// relative to the wind (`theta_s >= 0` is the right tack) and `|theta_s|`. Use this with
    /// the measured heading so the map side always matches the side the wind is on, also in the
    /// middle of a tack.
    pub fn choose_for_heading(&self, theta_s_deg: f64) -> Result<SailChoice, SailError> {
        self.choose(Tack::of_theta_s(theta_s_deg), theta_s_deg.abs())
    }
}

/// The row interval `[i, j]` holding theta (`j == i` on the last row) and theta's weight
/// `w` in it, for the linear interpolation `f[i] + w * (f[j] - f[i])`.
fn rows(g: &crate::force_map::TackGrid, theta_deg: f64) -> (usize, usize, f64) {
    let i = g
        .thetas
        .partition_point(|&t| t <= theta_deg)
        .saturating_sub(1);
    let j = (i + 1).min(g.thetas.len() - 1);
    let w = if j == i {
        0.0
    } else {
        (theta_deg - g.thetas[i]) / (g.thetas[j] - g.thetas[i])
    };
    (i, j, w)
}

/// [`phi_to_sail_angle`] bit for bit, without the floating remainder for the arguments the
/// chooser meets (Phi in [0, 360), theta_s in [-180, 180]): the sail chooser scans every Phi
/// of the map on every step, and the remainder was a third of a campaign's time.
#[inline]
fn sail_angle_in_range(phi_deg: f64, theta_s_deg: f64) -> f64 {
    let d = phi_deg - theta_s_deg - 180.0;
    // `wrap180` keeps d on (-180, 180]; on (180, 540) its remainder is d - 360 and on
    // (-360, -180] it is d + 360, exactly (Sterbenz). At -360 the remainder is -0.0, whose
    // sign the exact path keeps.
    let w = if d > -180.0 && d <= 180.0 {
        d
    } else if d > 180.0 && d < 540.0 {
        d - 360.0
    } else if d <= -180.0 && d > -360.0 {
        d + 360.0
    } else {
        return phi_to_sail_angle(phi_deg, theta_s_deg);
    };
    -w
}

#[cfg(test)]
mod fast_angle_tests {
    use super::*;
    use proptest::prelude::*;

    fn shipped() -> SailChooser {
        let map = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../hil-rigs/maps/forward-force.csv"
        );
        SailChooser::load(map).expect("the shipped map")
    }

    /// A map with ties and flat stretches, where a bound and a force are often equal.
    fn plateaus() -> SailChooser {
        let mut csv = String::from("tack,theta_deg,phi_deg,f_forward_n\n");
        for tack in ["right", "left"] {
            for t in (0..=180).step_by(30) {
                for p in (0..360).step_by(10) {
                    let f = ((p / 40 + t / 30) % 3) as f64 * 0.25 - 0.1;
                    csv.push_str(&format!("{tack},{t},{p},{f}\n"));
                }
            }
        }
        SailChooser::new(ForceMap::from_csv_str(&csv, "plateaus").expect("map"))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn the_ordered_scan_chooses_what_a_full_scan_chooses(theta in 0.0f64..=180.0, left in any::<bool>(), on_row in 0u32..37) {
            let tack = if left { Tack::Left } else { Tack::Right };
            static MAPS: std::sync::OnceLock<[SailChooser; 2]> = std::sync::OnceLock::new();
            for c in MAPS.get_or_init(|| [shipped(), plateaus()]) {
                // Every other case sits on a row of the grid, where w is 0.
                let theta = if on_row % 2 == 0 { f64::from(on_row * 5).min(180.0) } else { theta };
                let fast = c.choose(tack, theta).ok();
                let full = c.choose_by_full_scan(tack, theta);
                prop_assert_eq!(format!("{fast:?}"), format!("{full:?}"));
            }
        }

        #[test]
        fn the_fast_sail_angle_is_the_exact_one(phi in 0.0f64..360.0, theta_s in -180.0f64..=180.0) {
            prop_assert_eq!(sail_angle_in_range(phi, theta_s).to_bits(), phi_to_sail_angle(phi, theta_s).to_bits());
        }
    }

    #[test]
    fn edges_match_too() {
        for phi in [0.0, 1.0, 90.0, 179.0, 180.0, 270.0, 359.0] {
            for theta_s in [-180.0, -90.0, -40.0, -0.0, 0.0, 35.0, 90.0, 180.0] {
                assert_eq!(
                    sail_angle_in_range(phi, theta_s).to_bits(),
                    phi_to_sail_angle(phi, theta_s).to_bits(),
                    "phi {phi} theta_s {theta_s}"
                );
            }
        }
    }
}
