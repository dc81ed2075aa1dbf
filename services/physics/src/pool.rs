//! The 8 m x 12 m pool and its walls.

use crate::state::BoatState;
use serde::{Deserialize, Serialize};

/// Pool geometry (world frame: x across in [0, width], y along in [0, length]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoolParams {
    /// Extent along world x, m.
    pub width_m: f64,
    /// Extent along world y (the fans stand at y = length), m.
    pub length_m: f64,
}

/// Which walls the boat touched during a step, and how hard.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WallContact {
    /// Wall at x = 0.
    pub left: bool,
    /// Wall at x = width.
    pub right: bool,
    /// Wall at y = 0 (far from the fans).
    pub bottom: bool,
    /// Wall at y = length (the fans' end).
    pub top: bool,
    /// Largest speed into a wall that was removed, m/s (>= 0).
    pub impact_speed_m_s: f64,
}

/// Keeps the boat's collision circle inside the pool. A boat that touches or
/// crosses a wall is put back on it and its velocity component into the wall
/// is removed (the tangential part and the yaw rate are kept). Never panics;
/// a non-finite position is put back at the pool centre.
pub fn enforce_walls(pool: &PoolParams, radius_m: f64, s: &mut BoatState) -> Option<WallContact> {
    if !(s.x.is_finite() && s.y.is_finite()) {
        s.x = 0.5 * pool.width_m;
        s.y = 0.5 * pool.length_m;
    }
    let r = radius_m.min(0.5 * pool.width_m).min(0.5 * pool.length_m);
    let (x_lo, x_hi) = (r, pool.width_m - r);
    let (y_lo, y_hi) = (r, pool.length_m - r);
    let mut c = WallContact::default();
    let (mut vx, mut vy) = s.world_velocity();
    let impact = &mut c.impact_speed_m_s;
    (c.left, c.right) = clamp_axis(&mut s.x, &mut vx, (x_lo, x_hi), impact);
    (c.bottom, c.top) = clamp_axis(&mut s.y, &mut vy, (y_lo, y_hi), impact);
    if c.left || c.right || c.bottom || c.top {
        s.set_world_velocity(vx, vy);
        Some(c)
    } else {
        None
    }
}

/// One axis of [`enforce_walls`]: puts `pos` back on the wall at `lo` or `hi` it touched or
/// crossed and removes the part of `vel` into that wall, raising `impact` to its speed.
/// Returns which wall was touched, `(low, high)`.
fn clamp_axis(
    pos: &mut f64,
    vel: &mut f64,
    (lo, hi): (f64, f64),
    impact: &mut f64,
) -> (bool, bool) {
    let (touched, into) = if *pos <= lo {
        *pos = lo;
        ((true, false), *vel < 0.0)
    } else if *pos >= hi {
        *pos = hi;
        ((false, true), *vel > 0.0)
    } else {
        return (false, false);
    };
    if into {
        *impact = impact.max(vel.abs());
        *vel = 0.0;
    }
    touched
}

#[cfg(test)]
mod tests {
    use super::*;

    const POOL: PoolParams = PoolParams {
        width_m: 8.0,
        length_m: 12.0,
    };

    #[test]
    fn boat_past_the_right_wall_is_clamped_and_stopped() {
        let mut s = BoatState {
            x: 8.3,
            y: 6.0,
            heading_rad: core::f64::consts::FRAC_PI_2,
            u: 0.5,
            v: 0.0,
            r: 0.1,
        };
        let c = enforce_walls(&POOL, 0.25, &mut s).expect("contact");
        assert!(c.right && !c.left && !c.top && !c.bottom);
        assert!((c.impact_speed_m_s - 0.5).abs() < 1e-12);
        assert_eq!(s.x, 7.75);
        assert!(s.world_velocity().0.abs() < 1e-12);
        assert_eq!(s.r, 0.1);
    }

    #[test]
    fn inside_is_untouched() {
        let mut s = BoatState::at_rest(4.0, 6.0, 0.0);
        let before = s;
        assert!(enforce_walls(&POOL, 0.25, &mut s).is_none());
        assert_eq!(s, before);
    }

    #[test]
    fn nan_position_never_panics() {
        let mut s = BoatState::at_rest(f64::NAN, 6.0, 0.0);
        let _ = enforce_walls(&POOL, 0.25, &mut s);
        assert!(s.x.is_finite());
    }

    #[test]
    fn an_axis_is_clamped_to_the_wall_it_crossed_keeping_the_largest_impact() {
        let walls = (0.25, 7.75);
        let mut impact = 0.3;
        let (mut pos, mut vel) = (-0.1, -0.5);
        let touched = clamp_axis(&mut pos, &mut vel, walls, &mut impact);
        assert_eq!((touched, pos, vel, impact), ((true, false), 0.25, 0.0, 0.5));
        // On the high wall moving away from it: put back, its velocity kept.
        let (mut pos, mut vel) = (7.8, -0.2);
        let touched = clamp_axis(&mut pos, &mut vel, walls, &mut impact);
        assert_eq!(
            (touched, pos, vel, impact),
            ((false, true), 7.75, -0.2, 0.5)
        );
        let (mut pos, mut vel) = (4.0, 1.0);
        let touched = clamp_axis(&mut pos, &mut vel, walls, &mut impact);
        assert_eq!((touched, pos, vel, impact), ((false, false), 4.0, 1.0, 0.5));
    }
}
