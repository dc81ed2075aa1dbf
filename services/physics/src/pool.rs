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
    if s.x <= x_lo {
        s.x = x_lo;
        c.left = true;
        if vx < 0.0 {
            c.impact_speed_m_s = c.impact_speed_m_s.max(-vx);
            vx = 0.0;
        }
    } else if s.x >= x_hi {
        s.x = x_hi;
        c.right = true;
        if vx > 0.0 {
            c.impact_speed_m_s = c.impact_speed_m_s.max(vx);
            vx = 0.0;
        }
    }
    if s.y <= y_lo {
        s.y = y_lo;
        c.bottom = true;
        if vy < 0.0 {
            c.impact_speed_m_s = c.impact_speed_m_s.max(-vy);
            vy = 0.0;
        }
    } else if s.y >= y_hi {
        s.y = y_hi;
        c.top = true;
        if vy > 0.0 {
            c.impact_speed_m_s = c.impact_speed_m_s.max(vy);
            vy = 0.0;
        }
    }
    if c.left || c.right || c.bottom || c.top {
        s.set_world_velocity(vx, vy);
        Some(c)
    } else {
        None
    }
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
}
