//! Lift and drag of a thin foil (sail or rudder) over the full circle of
//! angles of attack, with stall.
//!
//! Attached flow (|alpha| below the stall angle): lift rises almost
//! linearly, `cl = a * sin(alpha)` (slope `a` at zero, within 2 % of
//! `a * alpha` up to 20 deg), drag is `cd0 + k * cl^2`. Separated flow: flat
//! plate, `cl = cd90 * sin(alpha) * cos(alpha)`, `cd = cd0 + cd90 * sin^2(alpha)`.
//! Between `stall_angle` and `stall_angle + stall_width` a smoothstep (in
//! `sin|alpha|`) blends the two, so lift peaks near the stall angle and then
//! drops. Reversed flow (|alpha| > 90 deg) is always separated. Working in
//! `sin`/`cos` of alpha keeps the step free of `atan2`.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Aerodynamic (or hydrodynamic) coefficients of one foil.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoilParams {
    /// Lift slope of attached flow, per radian.
    pub lift_slope_per_rad: f64,
    /// Angle of attack where the flow starts to separate, degrees.
    pub stall_angle_deg: f64,
    /// Width of the stall transition, degrees.
    pub stall_width_deg: f64,
    /// Zero-lift (profile) drag coefficient.
    pub cd0: f64,
    /// Induced-drag factor k in `cd = cd0 + k * cl^2` (attached flow).
    pub induced_drag_factor: f64,
    /// Flat-plate drag coefficient at 90 degrees (separated flow).
    pub cd90: f64,
}

/// The soft-sail regime of a membrane sail (`boat.toml` `[sail.soft]`, off unless
/// `enabled`): below the luffing angle of attack the sail luffs and flogs (lift toward 0,
/// drag toward a flogging drag), and past the stall its lift holds at a plateau instead of
/// dropping to a flat plate's.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoftSailParams {
    /// Off: the rigid foil of [`FoilParams`] alone.
    pub enabled: bool,
    /// Angle of attack below which the sail luffs, degrees (below the stall angle).
    pub luff_angle_deg: f64,
    /// Drag coefficient of the flogging sail at zero angle of attack.
    pub flog_cd: f64,
    /// Lift coefficient the stalled sail holds past the stall; from the stall's end it
    /// falls as `cos(alpha)` toward 0 at 90 deg, never below the flat plate's.
    pub plateau_cl: f64,
}

/// [`SoftSailParams`] in the form the integrator uses.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Soft {
    sin_luff: f64,
    flog_cd: f64,
    plateau_cl: f64,
    inv_cos_end: f64,
}

/// Precomputed form of [`FoilParams`] used inside the integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Foil {
    a: f64,
    sin_stall: f64,
    inv_width: f64,
    cd0: f64,
    k: f64,
    cd90: f64,
    /// `0.5 * rho * area`, N per (m/s)^2.
    half_rho_area: f64,
    /// The soft-sail regime, when enabled.
    soft: Option<Soft>,
}

impl Foil {
    /// Builds a foil of `area_m2` in a fluid of density `rho_kg_m3`.
    pub fn new(p: &FoilParams, area_m2: f64, rho_kg_m3: f64) -> Self {
        let stall = p.stall_angle_deg.to_radians();
        let end = (p.stall_angle_deg + p.stall_width_deg)
            .min(89.0)
            .to_radians();
        let sin_stall = stall.sin();
        Self {
            a: p.lift_slope_per_rad,
            sin_stall,
            inv_width: 1.0 / (end.sin() - sin_stall).max(1e-6),
            cd0: p.cd0,
            k: p.induced_drag_factor,
            cd90: p.cd90,
            half_rho_area: 0.5 * rho_kg_m3 * area_m2,
            soft: None,
        }
    }

    /// The same foil with the soft-sail regime of `soft` (unchanged when it is off).
    pub fn with_soft(self, p: &FoilParams, soft: &SoftSailParams) -> Self {
        if !soft.enabled {
            return self;
        }
        let end = (p.stall_angle_deg + p.stall_width_deg)
            .min(89.0)
            .to_radians();
        Self {
            soft: Some(Soft {
                sin_luff: soft.luff_angle_deg.to_radians().sin(),
                flog_cd: soft.flog_cd,
                plateau_cl: soft.plateau_cl,
                inv_cos_end: 1.0 / end.cos(),
            }),
            ..self
        }
    }

    /// Lift and drag coefficients `(cl, cd)` at angle of attack `alpha`
    /// (radians, any value). `cl` is odd, `cd` even in alpha.
    #[inline]
    pub fn coefficients(&self, alpha: f64) -> (f64, f64) {
        let (s, c) = alpha.sin_cos();
        self.coefficients_sc(s, c)
    }

    /// [`Foil::coefficients`] from `sin(alpha)`, `cos(alpha)`.
    #[inline]
    pub fn coefficients_sc(&self, s: f64, c: f64) -> (f64, f64) {
        let t = if c > 0.0 {
            (s.abs() - self.sin_stall) * self.inv_width
        } else {
            1.0
        };
        let cl_att = self.a * s;
        let cd_att = self.cd0 + self.k * cl_att * cl_att;
        if t <= 0.0 {
            return match &self.soft {
                Some(soft) if c > 0.0 && s.abs() < soft.sin_luff => {
                    // Luffing: a smoothstep in sin|alpha| from flogging (0) to full (1).
                    let x = s.abs() / soft.sin_luff;
                    let g = x * x * (3.0 - 2.0 * x);
                    (g * cl_att, g * cd_att + (1.0 - g) * soft.flog_cd)
                }
                _ => (cl_att, cd_att),
            };
        }
        let flat = self.cd90 * s * c;
        let cl_sep = match &self.soft {
            Some(soft) if c > 0.0 => {
                let plateau = soft.plateau_cl * (c * soft.inv_cos_end).min(1.0);
                s.signum() * flat.abs().max(plateau)
            }
            _ => flat,
        };
        let cd_sep = self.cd0 + self.cd90 * s * s;
        if t >= 1.0 {
            (cl_sep, cd_sep)
        } else {
            let w = 1.0 - t * t * (3.0 - 2.0 * t);
            (
                w * cl_att + (1.0 - w) * cl_sep,
                w * cd_att + (1.0 - w) * cd_sep,
            )
        }
    }

    /// Force (N) on the foil from the fluid velocity `flow` relative to the
    /// foil (m/s), with `chord` the unit vector from leading to trailing edge.
    /// Both vectors in the same 2-D frame. Drag acts along `flow`, lift is
    /// `flow` turned by +90 degrees in that frame's algebra (x -> y), scaled
    /// by `cl(alpha)` where alpha is the signed angle from `chord` to `flow`.
    #[inline]
    pub fn force(&self, flow: Vector2<f64>, chord: Vector2<f64>) -> Vector2<f64> {
        let speed2 = flow.norm_squared();
        if speed2 < 1e-18 {
            return Vector2::zeros();
        }
        let speed = speed2.sqrt();
        let inv = 1.0 / speed;
        // `chord` is a unit vector: these are cos and sin of alpha.
        let cos_a = chord.dot(&flow) * inv;
        let sin_a = (chord.x * flow.y - chord.y * flow.x) * inv;
        let (cl, cd) = self.coefficients_sc(sin_a, cos_a);
        let lift_dir = Vector2::new(-flow.y, flow.x);
        (lift_dir * cl + flow * cd) * (self.half_rho_area * speed)
    }
}

/// Coefficients like the sail's, for the unit tests of the foil and of the sail.
#[cfg(test)]
pub(crate) fn sail_like_params() -> FoilParams {
    FoilParams {
        lift_slope_per_rad: 3.5,
        stall_angle_deg: 20.0,
        stall_width_deg: 8.0,
        cd0: 0.04,
        induced_drag_factor: 0.16,
        cd90: 1.2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sail_like() -> Foil {
        Foil::new(&sail_like_params(), 1.0, 2.0)
    }

    #[test]
    fn lift_peaks_near_stall_then_drops() {
        let f = sail_like();
        let cl = |deg: f64| f.coefficients(deg.to_radians()).0;
        assert!(cl(10.0) < cl(19.0));
        assert!(cl(20.0) > cl(30.0) * 1.5, "no stall drop");
        assert!((cl(-15.0) + cl(15.0)).abs() < 1e-12, "cl must be odd");
        let cd = |deg: f64| f.coefficients(deg.to_radians()).1;
        assert!((cd(90.0) - 1.24).abs() < 1e-9);
        assert!((cd(-40.0) - cd(40.0)).abs() < 1e-12, "cd must be even");
    }

    fn soft() -> SoftSailParams {
        SoftSailParams {
            enabled: true,
            luff_angle_deg: 10.0,
            flog_cd: 0.15,
            plateau_cl: 0.9,
        }
    }

    #[test]
    fn a_soft_sail_that_is_off_is_the_rigid_foil() {
        let off = SoftSailParams {
            enabled: false,
            ..soft()
        };
        assert_eq!(
            sail_like().with_soft(&sail_like_params(), &off),
            sail_like()
        );
    }

    /// Below the luffing angle lift goes to 0 and drag to the flogging drag; at and above
    /// it the soft sail is the rigid foil until the stall.
    #[test]
    fn a_soft_sail_luffs_below_its_luffing_angle() {
        let rigid = sail_like();
        let soft = rigid.with_soft(&sail_like_params(), &soft());
        let c = |f: &Foil, deg: f64| f.coefficients(f64::to_radians(deg));
        let (cl0, cd0) = c(&soft, 0.0);
        assert!(
            cl0.abs() < 1e-15 && (cd0 - 0.15).abs() < 1e-12,
            "{cl0} {cd0}"
        );
        for deg in [1.0, 3.0, 5.0, 8.0] {
            let (cl_s, cd_s) = c(&soft, deg);
            let (cl_r, cd_r) = c(&rigid, deg);
            assert!(
                cl_s < cl_r && cl_s > 0.0,
                "{deg}: cl {cl_s} vs rigid {cl_r}"
            );
            assert!(cd_s > cd_r, "{deg}: cd {cd_s} vs rigid {cd_r}");
            let (cl_n, cd_n) = c(&soft, -deg);
            assert!((cl_n + cl_s).abs() < 1e-12 && (cd_n - cd_s).abs() < 1e-12);
        }
        // Tiny angles: the lift vanishes faster than the rigid foil's linear rise.
        assert!(c(&soft, 0.5).0 < 0.1 * c(&rigid, 0.5).0);
        for deg in [10.0, 15.0, 19.9] {
            assert_eq!(c(&soft, deg), c(&rigid, deg), "{deg}");
        }
    }

    /// Past the stall the soft sail holds its plateau instead of dropping to a flat plate,
    /// and still carries no lift broadside.
    #[test]
    fn a_soft_sail_holds_a_lift_plateau_past_the_stall() {
        let rigid = sail_like();
        let soft = rigid.with_soft(&sail_like_params(), &soft());
        let cl = |f: &Foil, deg: f64| f.coefficients(f64::to_radians(deg)).0;
        // Stall ends at 20 + 8 = 28 deg.
        assert!((cl(&soft, 28.0) - 0.9).abs() < 1e-9, "{}", cl(&soft, 28.0));
        assert!(
            (cl(&rigid, 28.0) - 1.2 * 28f64.to_radians().sin() * 28f64.to_radians().cos()).abs()
                < 1e-9
        );
        for deg in [30.0f64, 40.0, 50.0] {
            let expected = 0.9 * deg.to_radians().cos() / 28f64.to_radians().cos();
            assert!((cl(&soft, deg) - expected).abs() < 1e-9, "{deg}");
            assert!(cl(&soft, deg) > cl(&rigid, deg), "{deg}");
            assert!((cl(&soft, -deg) + cl(&soft, deg)).abs() < 1e-12);
        }
        // Near broadside the flat plate's lift is the larger, and both vanish at 90.
        assert_eq!(cl(&soft, 80.0), cl(&rigid, 80.0));
        assert!(cl(&soft, 90.0).abs() < 1e-12);
        // Drag past the stall is the flat plate's, as before.
        let cd = |f: &Foil, deg: f64| f.coefficients(f64::to_radians(deg)).1;
        assert_eq!(cd(&soft, 45.0), cd(&rigid, 45.0));
    }

    #[test]
    fn drag_is_along_the_flow_at_zero_alpha() {
        let f = sail_like();
        let flow = Vector2::new(-2.0, 0.0);
        let force = f.force(flow, Vector2::new(-1.0, 0.0));
        assert!(force.y.abs() < 1e-12);
        assert!(force.x < 0.0);
    }
}
