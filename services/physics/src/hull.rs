//! Hull hydrodynamics (surge/sway/yaw damping, leeway) and above-water windage.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Hull coefficients. Forces in the body frame (x forward, y starboard).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HullParams {
    /// Linear surge drag, N per (m/s).
    pub surge_linear_n_s_m: f64,
    /// Quadratic surge drag, N per (m/s)^2.
    pub surge_quadratic_n_s2_m2: f64,
    /// Wave-making surge drag, `-c * u^3 * |u|`, N per (m/s)^4: the steep
    /// rise toward hull speed (~0.9 m/s for a 0.5 m hull).
    pub surge_wave_n_s4_m4: f64,
    /// Linear sway drag, N per (m/s).
    pub sway_linear_n_s_m: f64,
    /// Quadratic sway (cross-flow) drag, N per (m/s)^2.
    pub sway_quadratic_n_s2_m2: f64,
    /// Hull side force from leeway, `Y = -c * |u| * v`, N per (m/s)^2.
    pub sway_lift_n_s2_m2: f64,
    /// Body x (m, forward +) where the leeway side force acts.
    pub lateral_centre_x_m: f64,
    /// Linear yaw damping at rest (speed-independent part), N*m per (rad/s).
    pub yaw_linear_n_m_s: f64,
    /// Linear yaw damping that grows with the surge speed, `N = -c * |u| * r`, N*m per
    /// ((rad/s)*(m/s)): the leeway side force of the hulls' strips, `-(sway_lift / L) * |u| *
    /// r * x` per unit length at body x, times its arm x, integrated over a hull of length L
    /// (strip theory: `c = sway_lift * L^2 / 12`). 0 leaves the yaw damping independent of
    /// speed.
    pub yaw_lift_n_s2: f64,
    /// Quadratic yaw damping, N*m per (rad/s)^2.
    pub yaw_quadratic_n_m_s2: f64,
    /// Above-water area (hulls, mast, electronics) exposed to the wind, m^2.
    pub windage_area_m2: f64,
    /// Drag coefficient of that area.
    pub windage_cd: f64,
    /// Radius of the circle around the centre of gravity used for wall contact, m.
    pub collision_radius_m: f64,
}

/// Hydrodynamic hull force `(X, Y, N)` for body velocity `nu = (u, v, r)`.
#[inline]
pub fn hull_force(p: &HullParams, nu: &Vector3<f64>) -> Vector3<f64> {
    let (u, v, r) = (nu.x, nu.y, nu.z);
    let u_abs = u.abs();
    let x = -(p.surge_linear_n_s_m * u
        + p.surge_quadratic_n_s2_m2 * u * u_abs
        + p.surge_wave_n_s4_m4 * u * u * u * u_abs);
    let lift = -p.sway_lift_n_s2_m2 * u_abs * v;
    let y = lift - (p.sway_linear_n_s_m * v + p.sway_quadratic_n_s2_m2 * v * v.abs());
    let n = p.lateral_centre_x_m * lift
        - ((p.yaw_linear_n_m_s + p.yaw_lift_n_s2 * u_abs) * r
            + p.yaw_quadratic_n_m_s2 * r * r.abs());
    Vector3::new(x, y, n)
}

/// Windage drag (N, body frame) from the apparent wind at the centre of gravity.
#[inline]
pub fn windage_force(half_rho_cd_area: f64, apparent: Vector2<f64>) -> Vector2<f64> {
    apparent * (half_rho_cd_area * apparent.norm())
}

/// The windage yaw moment (`boat.toml` `[windage_moment]`, off unless `enabled`): the
/// side-on windage of hulls, mast, motors and electronics acts at a centre ahead of (+) or
/// behind the centre of gravity, so a wind from abeam turns the boat.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindageMomentParams {
    /// Off: the windage is the drag of `hull.windage_area_m2` at the centre of gravity, as
    /// before (no moment).
    pub enabled: bool,
    /// Body x of the centre of the side-on windage area, m (+ forward of the CG).
    pub centre_x_m: f64,
    /// Above-water area seen from the side (hulls, mast, motors, electronics), m^2: the side
    /// component of the windage uses it (with `hull.windage_cd`); the fore-and-aft
    /// component keeps `hull.windage_area_m2`, the area seen from ahead.
    pub side_area_m2: f64,
}

/// Windage force and moment `(X, Y, N)` (body frame) with a windage centre at body
/// `(centre_x, 0)`: the apparent wind there is `wind_body - (u, v + r * centre_x)`; the drag
/// is `0.5 rho cd |a| (A_front a_x, A_side a_y)` (`half_rho_cd_front`, `half_rho_cd_side`
/// are `0.5 rho cd A`), and its moment about the CG `centre_x * Y`.
#[inline]
pub fn windage_load(
    half_rho_cd_front: f64,
    half_rho_cd_side: f64,
    centre_x: f64,
    wind_body: Vector2<f64>,
    nu: &Vector3<f64>,
) -> Vector3<f64> {
    let a = wind_body - Vector2::new(nu.x, nu.y + nu.z * centre_x);
    let speed = a.norm();
    let x = half_rho_cd_front * speed * a.x;
    let y = half_rho_cd_side * speed * a.y;
    Vector3::new(x, y, centre_x * y)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> HullParams {
        HullParams {
            surge_linear_n_s_m: 0.02,
            surge_quadratic_n_s2_m2: 0.15,
            surge_wave_n_s4_m4: 0.1,
            sway_linear_n_s_m: 0.1,
            sway_quadratic_n_s2_m2: 10.0,
            sway_lift_n_s2_m2: 4.0,
            lateral_centre_x_m: 0.0,
            yaw_linear_n_m_s: 0.005,
            yaw_lift_n_s2: 0.27,
            yaw_quadratic_n_m_s2: 0.01,
            windage_area_m2: 0.02,
            windage_cd: 1.0,
            collision_radius_m: 0.25,
        }
    }

    #[test]
    fn sway_resists_much_more_than_surge() {
        let p = params();
        let surge = hull_force(&p, &Vector3::new(0.5, 0.0, 0.0)).x.abs();
        let sway = hull_force(&p, &Vector3::new(0.0, 0.5, 0.0)).y.abs();
        assert!(sway > 10.0 * surge);
    }

    #[test]
    fn yaw_damping_grows_with_surge_speed() {
        let p = params();
        let r = 0.5;
        let still = hull_force(&p, &Vector3::new(0.0, 0.0, r)).z;
        let sailing = hull_force(&p, &Vector3::new(0.45, 0.0, r)).z;
        let expected = p.yaw_linear_n_m_s * r + p.yaw_quadratic_n_m_s2 * r * r;
        assert!((still + expected).abs() < 1e-12, "{still}");
        assert!((sailing - still + p.yaw_lift_n_s2 * 0.45 * r).abs() < 1e-12);
        let astern = hull_force(&p, &Vector3::new(-0.45, 0.0, r)).z;
        assert!(
            (astern - sailing).abs() < 1e-12,
            "damps whichever way the water flows"
        );
    }

    /// A wind from starboard on a windage centre forward of the CG pushes the bow to port
    /// (a counter-clockwise moment, negative here): the boat bears away. Its size is the
    /// side drag times the arm; behind the CG the sign flips; head to wind there is none.
    #[test]
    fn windage_ahead_of_the_cg_turns_the_bow_away_from_the_wind() {
        let (rho, cd, front, side, x) = (1.2, 1.0, 0.01, 0.033, 0.02);
        let (kf, ks) = (0.5 * rho * cd * front, 0.5 * rho * cd * side);
        let still = Vector3::zeros();
        // Air moving from starboard to port at 1.3 m/s, boat at rest.
        let abeam = Vector2::new(0.0, -1.3);
        let f = windage_load(kf, ks, x, abeam, &still);
        let drag = 0.5 * rho * cd * side * 1.3 * 1.3;
        assert!((f.y + drag).abs() < 1e-12, "side force {}", f.y);
        assert!(
            (f.z + x * drag).abs() < 1e-12,
            "moment {} vs {}",
            f.z,
            -x * drag
        );
        assert!(f.z < 0.0, "bow to port");
        assert!(
            windage_load(kf, ks, -x, abeam, &still).z > 0.0,
            "behind: bow to starboard"
        );
        let ahead = windage_load(kf, ks, x, Vector2::new(-1.3, 0.0), &still);
        assert!(ahead.y.abs() < 1e-15 && ahead.z.abs() < 1e-15);
        assert!((ahead.x + 0.5 * rho * cd * front * 1.69).abs() < 1e-12);
        // The centre's own velocity counts: yawing clockwise, a forward centre moves to
        // starboard into a still air, which pushes it back to port.
        let turning = windage_load(kf, ks, x, Vector2::zeros(), &Vector3::new(0.0, 0.0, 1.0));
        assert!(turning.z < 0.0, "windage damps the yaw: {}", turning.z);
    }

    /// With the side area equal to the area seen from ahead and the centre at the CG, the
    /// load is the plain windage drag at the CG and no moment.
    #[test]
    fn windage_load_at_the_cg_is_the_plain_drag() {
        let k = 0.006;
        let wind = Vector2::new(-0.7, 1.1);
        let nu = Vector3::new(0.3, -0.05, 0.4);
        let f = windage_load(k, k, 0.0, wind, &nu);
        let plain = windage_force(k, wind - Vector2::new(nu.x, nu.y));
        assert!((f.x - plain.x).abs() < 1e-15 && (f.y - plain.y).abs() < 1e-15);
        assert_eq!(f.z, 0.0);
    }

    #[test]
    fn forces_oppose_motion() {
        let p = params();
        let f = hull_force(&p, &Vector3::new(0.3, -0.1, 0.2));
        assert!(f.x < 0.0 && f.y > 0.0 && f.z < 0.0);
    }
}
