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

/// The drive is done when the rover is this close to the last waypoint
/// (half the look-ahead, at most 1 m: a long look-ahead must not end the
/// drive metres short of its end), or has it inside the look-ahead and
/// behind it.
pub(crate) fn arrival_radius_m(lookahead_m: f64) -> f64 {
    (0.5 * lookahead_m).min(1.0)
}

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
        let to_last = last - p;
        // Arrived, or passed it within the look-ahead: a waypoint inside
        // the rover's turning circle would otherwise be circled for ever.
        let (fwd, _) = rover::heading_axes(s.heading_rad);
        if to_last.length() < arrival_radius_m(lookahead_m) || to_last.dot(fwd) <= 0.0 {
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

#[cfg(test)]
mod tests {
    use super::pure_pursuit;
    use crate::model::rover::RoverState;
    use glam::DVec3;

    fn at(x: f64, y: f64, heading_deg: f64) -> RoverState {
        RoverState {
            position_in_world: DVec3::new(x, y, 0.0),
            heading_rad: heading_deg.to_radians(),
            yaw_rate_rad_s: 0.0,
            roll_rad: 0.0,
            pitch_rad: 0.0,
        }
    }

    #[test]
    fn a_target_dead_ahead_needs_no_turn() {
        let mut next = 0;
        let (rate, done) = pure_pursuit(&at(0.0, 0.0, 0.0), &[[10.0, 0.0]], &mut next, 2.0, 1.0);
        assert_eq!((rate, done), (0.0, false));
    }

    #[test]
    fn the_rate_is_speed_times_the_arc_curvature_and_turns_toward_the_target() {
        // Target 3 m ahead and 4 m left: L = 5 m, sin(alpha) = 4/5, so the
        // arc through it has curvature 2 sin(alpha) / L = 0.32 per metre.
        for (heading_deg, target) in [(0.0, [3.0, 4.0]), (90.0, [-4.0, 3.0])] {
            let mut next = 0;
            let (rate, done) =
                pure_pursuit(&at(0.0, 0.0, heading_deg), &[target], &mut next, 1.0, 2.0);
            assert!(!done);
            assert!(
                (rate - 2.0 * 0.32).abs() < 1e-12,
                "heading {heading_deg}: {rate}"
            );
        }
        // Mirrored, to the right: the same rate, negative (right turn).
        let mut next = 0;
        let (rate, _) = pure_pursuit(&at(0.0, 0.0, 0.0), &[[3.0, -4.0]], &mut next, 1.0, 2.0);
        assert!((rate + 0.64).abs() < 1e-12, "{rate}");
    }

    #[test]
    fn a_target_behind_turns_at_the_full_rate() {
        let mut next = 0;
        let (rate, _) = pure_pursuit(&at(0.0, 0.0, 0.0), &[[-5.0, 0.5]], &mut next, 1.0, 1.0);
        assert!((rate - 2.0 / 0.5f64.hypot(5.0)).abs() < 1e-12, "{rate}");
    }

    #[test]
    fn waypoints_inside_the_lookahead_are_passed_and_the_last_one_ends_the_drive() {
        let wps = [[1.0, 0.0], [2.0, 0.0], [20.0, 0.0]];
        let mut next = 0;
        let (_, done) = pure_pursuit(&at(0.0, 0.0, 0.0), &wps, &mut next, 3.0, 1.0);
        assert_eq!((next, done), (2, false));
        let (rate, done) = pure_pursuit(&at(19.5, 0.0, 0.0), &wps, &mut next, 3.0, 1.0);
        assert_eq!((rate, done, next), (0.0, true, 3));
        // Past the look-ahead of the last waypoint but not yet near it: keep
        // steering to it.
        let mut next = 3;
        let (rate, done) = pure_pursuit(&at(17.0, 1.0, 0.0), &wps, &mut next, 2.5, 1.0);
        assert!(!done && rate < 0.0, "rate {rate}, done {done}");
        assert_eq!(next, 2);
    }

    #[test]
    fn a_single_waypoint_is_driven_to_not_ended_at_the_look_ahead() {
        // 5 m ahead with an 8 m look-ahead: the rover still drives to it.
        let mut next = 0;
        let (rate, done) = pure_pursuit(&at(0.0, 0.0, 0.0), &[[5.0, 0.0]], &mut next, 8.0, 1.0);
        assert_eq!((rate, done), (0.0, false));
        // Done within 1 m of it, whatever the look-ahead.
        let (_, done) = pure_pursuit(&at(3.5, 0.0, 0.0), &[[5.0, 0.0]], &mut next, 8.0, 1.0);
        assert!(!done);
        let (_, done) = pure_pursuit(&at(4.1, 0.0, 0.0), &[[5.0, 0.0]], &mut next, 8.0, 1.0);
        assert!(done);
        assert_eq!(super::arrival_radius_m(2.0), 1.0);
        assert_eq!(super::arrival_radius_m(1.0), 0.5);
    }

    #[test]
    fn a_waypoint_inside_the_turning_circle_ends_the_drive_once_passed() {
        // 1.5 m abeam on the left, inside the look-ahead, not yet passed.
        let mut next = 0;
        let (_, done) = pure_pursuit(&at(0.0, 0.0, 0.0), &[[0.5, 1.5]], &mut next, 2.0, 1.0);
        assert!(!done);
        // The same waypoint now behind the rover: done, no orbit.
        let (_, done) = pure_pursuit(&at(1.0, 0.0, 0.0), &[[0.5, 1.5]], &mut next, 2.0, 1.0);
        assert!(done);
    }
}
