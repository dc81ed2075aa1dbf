//! The paper's forward force (eq. 3-4) and the forward-force map over
//! (theta, Phi) for right and left tacking, in the CSV format of the top-level
//! `CONVENTIONS.md` (section "Forward-force map CSV").
//!
//! Eq. (4) is `tau = 5 pi/2 - theta - Phi - atan2(Fx, Fy)` and eq. (3) is
//! `F_forward = |F_oxy| cos(tau)`. With the sail frame of [`crate::sail`]
//! (`+y_s` along the boom, `+x_s` 90 deg clockwise of it), the compass
//! direction of the sail force is `Phi + atan2(Fx, Fy)`, so `tau` is a
//! projection on the heading exactly when the `theta` fed to eq. (4) is the
//! heading's MATHEMATICAL angle, counter-clockwise from the wind frame's
//! "right" axis: `theta_eq4 = 90 deg - theta_s`, where `theta_s` is the
//! conventions' signed heading (clockwise from the wind's FROM direction).
//! Feeding the clockwise `theta_s` itself cannot work for any rigid sensor
//! frame: the projection depends on `theta_s - Phi`, eq. (4) on `theta + Phi`
//! (the test `eq4_with_clockwise_theta_is_not_a_projection` shows it).

use crate::error::MapError;
use crate::foil::Foil;
use crate::params::Params;
use crate::sail::SailGeometry;
use nalgebra::Vector2;
use sailbench_geometry::angle::wrap180;
pub use sailbench_geometry::Tack;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::fmt::Write as _;

/// Reference condition and grid of the map generator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceMapParams {
    /// True wind speed of the reference condition, m/s.
    pub wind_speed_m_s: f64,
    /// Boat speed (pure surge, no leeway) of the reference condition, m/s.
    pub boat_speed_m_s: f64,
    /// Spacing of theta (0..=180), degrees.
    pub theta_step_deg: f64,
    /// Spacing of Phi (0..360), degrees.
    pub phi_step_deg: f64,
}

/// Eq. (4) verbatim (radians).
#[inline]
pub fn paper_tau(theta_rad: f64, phi_rad: f64, fx: f64, fy: f64) -> f64 {
    5.0 * core::f64::consts::FRAC_PI_2 - theta_rad - phi_rad - fx.atan2(fy)
}

/// Eq. (3) with eq. (4) verbatim: `|F_oxy| cos(tau)` (radians, N).
#[inline]
pub fn paper_forward_force(theta_rad: f64, phi_rad: f64, fx: f64, fy: f64) -> f64 {
    fx.hypot(fy) * paper_tau(theta_rad, phi_rad, fx, fy).cos()
}

/// The theta eq. (4) needs for a conventions heading `theta_s_deg`
/// (clockwise from the wind's FROM direction): `90 deg - theta_s`, radians.
#[inline]
pub fn eq4_theta_rad(theta_s_deg: f64) -> f64 {
    (90.0 - theta_s_deg).to_radians()
}

/// Forward force (N) from a sensor reading `(fx, fy)` (sail frame) with the
/// conventions' signed heading `theta_s_deg` and `phi_deg`.
#[inline]
pub fn forward_force_from_sensor(theta_s_deg: f64, phi_deg: f64, fx: f64, fy: f64) -> f64 {
    paper_forward_force(eq4_theta_rad(theta_s_deg), phi_deg.to_radians(), fx, fy)
}

/// Sail angle relative to the hull (degrees, + = boom to starboard) for
/// `phi_deg` at signed heading `theta_s_deg` (conventions).
#[inline]
pub fn sail_angle_from_phi(phi_deg: f64, theta_s_deg: f64) -> f64 {
    -wrap180(phi_deg - theta_s_deg - 180.0)
}

/// Phi (degrees, [0, 360)) of a sail angle relative to the hull.
#[inline]
pub fn phi_from_sail_angle(sail_deg: f64, theta_s_deg: f64) -> f64 {
    sailbench_geometry::angle::wrap360(theta_s_deg + 180.0 - sail_deg)
}

/// Sail force in the sail frame `(Fx, Fy)` (N) at the map's reference
/// condition for signed heading `theta_s_deg` and boom direction `phi_deg`.
/// The boat moves straight ahead at `boat_speed_m_s` in a steady wind of
/// `wind_speed_m_s` from the reference direction; no gusts.
pub fn reference_sail_force(params: &Params, theta_s_deg: f64, phi_deg: f64) -> (f64, f64) {
    let (geometry, force) = reference_force_body(params, theta_s_deg, phi_deg);
    geometry.to_sail_frame(force)
}

fn reference_force_body(
    params: &Params,
    theta_s_deg: f64,
    phi_deg: f64,
) -> (SailGeometry, Vector2<f64>) {
    let sail = &params.boat.sail;
    let m = &params.env.force_map;
    let foil = Foil::new(&sail.aero, sail.area_m2, params.env.fluid.air_density_kg_m3)
        .with_soft(&sail.aero, &sail.soft);
    let sail_deg = sail_angle_from_phi(phi_deg, theta_s_deg);
    let geometry = SailGeometry::new(sail, sail_deg.to_radians());
    let (s, c) = theta_s_deg.to_radians().sin_cos();
    let wind_body = Vector2::new(-c, s) * m.wind_speed_m_s;
    let apparent = wind_body - Vector2::new(m.boat_speed_m_s, 0.0);
    (geometry, foil.force(apparent, geometry.boom))
}

/// One tack's rectangular grid, theta-major.
#[derive(Debug, Clone, PartialEq)]
pub struct TackGrid {
    /// Sorted distinct theta values, degrees.
    pub theta_deg: Vec<f64>,
    /// Sorted distinct Phi values, degrees.
    pub phi_deg: Vec<f64>,
    /// `f_forward_n[i_theta * phi_deg.len() + i_phi]`, N.
    pub f_forward_n: Vec<f64>,
}

/// The best reachable trim of a map row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BestTrim {
    /// Theta row used (nearest to the one asked), degrees.
    pub theta_deg: f64,
    /// Phi, degrees.
    pub phi_deg: f64,
    /// Sail angle relative to the hull, degrees.
    pub sail_angle_deg: f64,
    /// Forward force, N.
    pub f_forward_n: f64,
}

impl TackGrid {
    /// Value at grid indices.
    pub fn get(&self, i_theta: usize, i_phi: usize) -> f64 {
        self.f_forward_n[i_theta * self.phi_deg.len() + i_phi]
    }

    /// Best reachable (sail angle within +-90 deg) Phi in the theta row
    /// nearest to `theta_deg`.
    pub fn best(&self, tack: Tack, theta_deg: f64) -> Option<BestTrim> {
        let i_theta = (0..self.theta_deg.len()).min_by(|&a, &b| {
            let da = (self.theta_deg[a] - theta_deg).abs();
            let db = (self.theta_deg[b] - theta_deg).abs();
            da.total_cmp(&db)
        })?;
        let theta = self.theta_deg[i_theta];
        let mut best: Option<BestTrim> = None;
        for (i_phi, &phi) in self.phi_deg.iter().enumerate() {
            let sail = sail_angle_from_phi(phi, tack.sign() * theta);
            if sail.abs() > 90.0 {
                continue;
            }
            let f = self.get(i_theta, i_phi);
            if best.is_none_or(|b| f > b.f_forward_n) {
                best = Some(BestTrim {
                    theta_deg: theta,
                    phi_deg: phi,
                    sail_angle_deg: sail,
                    f_forward_n: f,
                });
            }
        }
        best
    }
}

/// Forward-force maps for both tacks.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceMap {
    /// Right tacking (heading +theta).
    pub right: TackGrid,
    /// Left tacking (heading -theta).
    pub left: TackGrid,
}

impl ForceMap {
    /// The grid of one tack.
    pub fn tack(&self, tack: Tack) -> &TackGrid {
        match tack {
            Tack::Right => &self.right,
            Tack::Left => &self.left,
        }
    }

    /// The map as CSV text (`CONVENTIONS.md` format, with comment lines).
    pub fn to_csv(&self, comment: &str) -> String {
        let mut out = String::new();
        for line in comment.lines() {
            let _ = writeln!(out, "# {line}");
        }
        out.push_str("tack,theta_deg,phi_deg,f_forward_n\n");
        for tack in [Tack::Right, Tack::Left] {
            let g = self.tack(tack);
            for (i, theta) in g.theta_deg.iter().enumerate() {
                for (j, phi) in g.phi_deg.iter().enumerate() {
                    let _ = writeln!(out, "{},{theta},{phi},{:.6}", tack.as_str(), g.get(i, j));
                }
            }
        }
        out
    }

    /// Writes [`ForceMap::to_csv`] to a file.
    pub fn write_csv_file(&self, path: &std::path::Path, comment: &str) -> std::io::Result<()> {
        std::fs::write(path, self.to_csv(comment))
    }
}

fn axis(step: f64, end: f64, inclusive: bool) -> Vec<f64> {
    let mut v = Vec::new();
    let mut i = 0u32;
    loop {
        let x = f64::from(i) * step;
        if x > end || (!inclusive && x >= end) {
            break;
        }
        v.push(x);
        i += 1;
    }
    if inclusive && v.last().is_some_and(|&l| l < end) {
        v.push(end);
    }
    v
}

/// Generates the map at the reference condition of `params.env.force_map`,
/// using eq. (3)-(4) on the emulated sensor's (noise-free) `Fx, Fy`.
pub fn generate(params: &Params) -> ForceMap {
    let m = &params.env.force_map;
    let thetas = axis(m.theta_step_deg, 180.0, true);
    let phis = axis(m.phi_step_deg, 360.0, false);
    let grid = |tack: Tack| {
        let mut values = Vec::with_capacity(thetas.len() * phis.len());
        for &theta in &thetas {
            let theta_s = tack.sign() * theta;
            for &phi in &phis {
                let (fx, fy) = reference_sail_force(params, theta_s, phi);
                values.push(forward_force_from_sensor(theta_s, phi, fx, fy));
            }
        }
        TackGrid {
            theta_deg: thetas.clone(),
            phi_deg: phis.clone(),
            f_forward_n: values,
        }
    };
    ForceMap {
        right: grid(Tack::Right),
        left: grid(Tack::Left),
    }
}

/// Reads and validates a map in the CSV format of `CONVENTIONS.md`.
pub fn read_csv(text: &str) -> Result<ForceMap, MapError> {
    let mut header_seen = false;
    let mut cells: [Vec<(f64, f64, f64)>; 2] = [Vec::new(), Vec::new()];
    let mut seen = HashSet::new();
    for (line_no, line) in sailbench_params::content_lines(text) {
        if !header_seen {
            let normalized: String = line.split(',').map(str::trim).collect::<Vec<_>>().join(",");
            if normalized != "tack,theta_deg,phi_deg,f_forward_n" {
                return Err(MapError::Header {
                    line: line_no,
                    found: line.to_owned(),
                });
            }
            header_seen = true;
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 4 {
            return Err(MapError::FieldCount {
                line: line_no,
                found: fields.len(),
            });
        }
        let tack = match fields[0] {
            "right" => Tack::Right,
            "left" => Tack::Left,
            other => {
                return Err(MapError::Tack {
                    line: line_no,
                    found: other.to_owned(),
                })
            }
        };
        let num = |i: usize, column: &'static str, expected: &'static str, ok: fn(f64) -> bool| {
            fields[i]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && ok(*v))
                .ok_or_else(|| MapError::Value {
                    line: line_no,
                    column,
                    found: fields[i].to_owned(),
                    expected,
                })
        };
        let theta = num(1, "theta_deg", "a number in [0, 180]", |v| {
            (0.0..=180.0).contains(&v)
        })?;
        let phi = num(2, "phi_deg", "a number in [0, 360)", |v| {
            (0.0..360.0).contains(&v)
        })?;
        let f = num(3, "f_forward_n", "a finite number (N)", |_| true)?;
        // -0.0 and 0.0 are the same cell.
        let key = (tack, (theta + 0.0).to_bits(), (phi + 0.0).to_bits());
        if !seen.insert(key) {
            return Err(MapError::Duplicate {
                line: line_no,
                tack: tack.as_str(),
                theta_deg: theta,
                phi_deg: phi,
            });
        }
        cells[usize::from(tack == Tack::Left)].push((theta + 0.0, phi + 0.0, f));
    }
    if !header_seen {
        return Err(MapError::Header {
            line: text.lines().count() + 1,
            found: String::new(),
        });
    }
    let [right, left] = cells;
    Ok(ForceMap {
        right: build_grid(Tack::Right, right)?,
        left: build_grid(Tack::Left, left)?,
    })
}

fn build_grid(tack: Tack, cells: Vec<(f64, f64, f64)>) -> Result<TackGrid, MapError> {
    if cells.is_empty() {
        return Err(MapError::EmptyTack {
            tack: tack.as_str(),
        });
    }
    let distinct = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let thetas = distinct(cells.iter().map(|c| c.0).collect());
    let phis = distinct(cells.iter().map(|c| c.1).collect());
    if cells.len() != thetas.len() * phis.len() {
        return Err(MapError::NotRectangular {
            tack: tack.as_str(),
            cells: cells.len(),
            thetas: thetas.len(),
            phis: phis.len(),
        });
    }
    let mut values = vec![0.0; cells.len()];
    for (theta, phi, f) in cells {
        // Both searches succeed: the axes were built from these cells.
        let i = thetas
            .binary_search_by(|t| t.total_cmp(&theta))
            .unwrap_or(0);
        let j = phis.binary_search_by(|p| p.total_cmp(&phi)).unwrap_or(0);
        values[i * phis.len() + j] = f;
    }
    Ok(TackGrid {
        theta_deg: thetas,
        phi_deg: phis,
        f_forward_n: values,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phi_and_sail_angle_follow_the_conventions_example() {
        // theta_s = 0, boom pointing 135 -> sail out 45 to starboard.
        assert!((sail_angle_from_phi(135.0, 0.0) - 45.0).abs() < 1e-12);
        assert!((phi_from_sail_angle(45.0, 0.0) - 135.0).abs() < 1e-12);
        assert!(
            (phi_from_sail_angle(sail_angle_from_phi(300.0, -40.0), -40.0) - 300.0).abs() < 1e-9
        );
    }

    #[test]
    fn axes_cover_their_ranges() {
        assert_eq!(axis(45.0, 180.0, true), vec![0.0, 45.0, 90.0, 135.0, 180.0]);
        assert_eq!(axis(100.0, 180.0, true), vec![0.0, 100.0, 180.0]);
        assert_eq!(axis(90.0, 360.0, false), vec![0.0, 90.0, 180.0, 270.0]);
    }
}
