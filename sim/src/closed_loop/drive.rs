//! The scripted drive: pure pursuit along a waypoint polyline at the
//! rover's speed, for scenarios with a `[drive]` table (the accuracy
//! traverses), in place of the fuzzy controller.
//!
//! Input: the rover's true state (world frame, heading counter-clockwise
//! from +x), the waypoints (metres), the look-ahead. Output: a yaw-rate
//! command, rad/s. Reference: Coulter, "Implementation of the pure pursuit
//! path tracking algorithm", CMU-RI-TR-92-01, 1992.

use glam::DVec2;

use crate::model::rover::{self, RoverState};

/// Pure pursuit along a waypoint polyline (Coulter, "Implementation of the
/// pure pursuit path tracking algorithm", CMU-RI-TR-92-01). Returns the yaw
/// rate command (rad/s) and whether the last waypoint has been reached.
pub(super) fn pure_pursuit(
    s: &RoverState,
    waypoints: &[[f64; 2]],
    next: &mut usize,
    lookahead_m: f64,
    speed_m_s: f64,
) -> (f64, bool) {
    let p = s.position_in_world.truncate();
    // Advance past waypoints already within the look-ahead circle.
    while *next < waypoints.len() && (DVec2::from(waypoints[*next]) - p).length() < lookahead_m {
        *next += 1;
    }
    if *next >= waypoints.len() {
        let last = DVec2::from(waypoints[waypoints.len() - 1]);
        if (last - p).length() < 0.5 * lookahead_m || waypoints.len() == 1 {
            return (0.0, true);
        }
        *next = waypoints.len() - 1;
    }
    let target = DVec2::from(waypoints[*next]);
    let (fwd, left) = rover::heading_axes(s.heading_rad);
    let d = target - p;
    let ld = d.length().max(1e-6);
    let sin_alpha = d.dot(left) / ld;
    let curvature = 2.0 * sin_alpha / ld;
    // Behind the rover: turn at the full rate toward the target.
    let rate = if d.dot(fwd) < 0.0 && sin_alpha.abs() < 0.2 {
        speed_m_s * 2.0 / ld
    } else {
        speed_m_s * curvature
    };
    (rate, false)
}
