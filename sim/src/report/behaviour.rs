//! The six Table I behaviours, measured on the paths of trials 1-6.
//!
//! Input: one [`Track`] per trial (time, position, heading, roll, pitch,
//! terrain slope under the rover and command, one sample per step, as in
//! `path.csv`; degrees and metres) and trial 4's world (for the side of the
//! edge at its start). Output: one [`Check`] per trial and behaviour with its
//! key number, the threshold it is held to and how many samples it compared.
//! The behaviours (after Williams & Howard 2008, Table I and Sec. VI-A):
//!
//! - trials 1-3 start at least 2 m apart; over the last 40 % of its path each
//!   stays within 1.5 m of the other two (points beyond either end of the
//!   other path are not compared); each turns both ways by at least 15°;
//! - trial 4 starts on a hilltop at least 1.5 m above the lowest point of its
//!   path, first turns away from the edge (towards the side where the ground
//!   ahead is higher), comes down the fall line (median |roll| ≤ 3° while
//!   |pitch| ≥ 5°) and rejoins trial 1's route;
//! - trial 5 makes a U-turn (a heading change of at least 150°) within its
//!   first 90 s, on the shallow outskirts of a hill (terrain under the rover
//!   between 1° and 10° for at least a quarter of the turn, never over 15°;
//!   without a U-turn this fails too), and rejoins trial 1's route;
//! - "rejoins the route": the run did not tip over, drove at least 2 m, and
//!   ends within 2 m of trial 1's route (a rover that never moved, or
//!   tipped over where it stood, has not rejoined it);
//! - trial 6 stays level (|roll| ≤ 5°) on a run that drove at least 2 m
//!   and did not tip over;
//! - no trial tips over or rolls past 15°.
//!
//! Also the command's chatter: sign changes of the yaw-rate command per 10 s.
//! Does not run anything and reads no files.

use crate::closed_loop::StepRow;

/// One trial's path, one sample per step (degrees, metres, seconds).
#[derive(Clone, Debug, Default)]
pub struct Track {
    /// Simulated time, s.
    pub t_s: Vec<f64>,
    /// East, m.
    pub x_m: Vec<f64>,
    /// North, m.
    pub y_m: Vec<f64>,
    /// Height of the rover origin, m.
    pub z_m: Vec<f64>,
    /// Heading, degrees CCW from east (as logged, wrapped).
    pub heading_deg: Vec<f64>,
    /// Roll, degrees.
    pub roll_deg: Vec<f64>,
    /// Pitch, degrees.
    pub pitch_deg: Vec<f64>,
    /// Steepest terrain slope under the rover origin, degrees.
    pub terrain_slope_deg: Vec<f64>,
    /// Yaw-rate command, deg/s.
    pub cmd_deg_s: Vec<f64>,
    /// Whether the run tipped over.
    pub tipped: bool,
}

impl Track {
    /// The track of a run's steps.
    pub fn from_steps(steps: &[StepRow], tipped: bool) -> Track {
        let mut t = Track {
            tipped,
            ..Default::default()
        };
        for r in steps {
            let p = r.state.position_in_world;
            t.t_s.push(r.t_s);
            t.x_m.push(p.x);
            t.y_m.push(p.y);
            t.z_m.push(p.z);
            t.heading_deg.push(r.state.heading_rad.to_degrees());
            t.roll_deg.push(r.state.roll_rad.to_degrees());
            t.pitch_deg.push(r.state.pitch_rad.to_degrees());
            t.terrain_slope_deg.push(r.terrain_slope_rad.to_degrees());
            t.cmd_deg_s.push(r.yaw_rate_cmd_rad_s.to_degrees());
        }
        t
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The path as points.
    pub fn xy(&self) -> Vec<[f64; 2]> {
        self.x_m
            .iter()
            .zip(&self.y_m)
            .map(|(x, y)| [*x, *y])
            .collect()
    }

    /// Heading unwrapped (continuous), degrees.
    pub fn unwrapped_heading_deg(&self) -> Vec<f64> {
        let mut out: Vec<f64> = Vec::with_capacity(self.len());
        for &h in &self.heading_deg {
            match out.last() {
                None => out.push(h),
                Some(&prev) => {
                    let mut d = h - prev;
                    d -= 360.0 * (d / 360.0).round();
                    out.push(prev + d);
                }
            }
        }
        out
    }
}

/// One behaviour of one trial.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// Trial number, 1-6 (0: all trials).
    pub trial: usize,
    /// Short name of the behaviour.
    pub behaviour: &'static str,
    /// Whether it holds.
    pub pass: bool,
    /// The key number, in `unit`.
    pub value: f64,
    /// Unit of `value`.
    pub unit: &'static str,
    /// The condition it is held to, e.g. `<= 1.5`.
    pub threshold: &'static str,
    /// Samples (points, frames) the number was computed from.
    pub n: usize,
}

impl Check {
    /// The key number with `decimals` decimals, or `n/a` when there was
    /// nothing to compute it from (no sample met the behaviour's condition).
    pub fn value_text(&self, decimals: usize) -> String {
        if self.value.is_finite() {
            format!("{:.*}", decimals, self.value)
        } else {
            "n/a".to_owned()
        }
    }
}

/// Distance from `p` to the polyline `path`, and whether the nearest point
/// is one of the polyline's two ends. Repeated consecutive points (a rover
/// standing still) are one point, so a path that ends standing still still
/// has an end.
pub fn nearest_on_path(p: [f64; 2], path: &[[f64; 2]]) -> (f64, bool) {
    let mut distinct: Vec<[f64; 2]> = Vec::with_capacity(path.len());
    for &q in path {
        if distinct.last() != Some(&q) {
            distinct.push(q);
        }
    }
    let path = &distinct[..];
    if path.is_empty() {
        return (f64::INFINITY, false);
    }
    if path.len() == 1 {
        let d = ((p[0] - path[0][0]).powi(2) + (p[1] - path[0][1]).powi(2)).sqrt();
        return (d, true);
    }
    let mut best = (f64::INFINITY, false);
    let last = path.len().saturating_sub(2);
    for (i, w) in path.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l2 = dx * dx + dy * dy;
        let t = if l2 > 0.0 {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (qx, qy) = (a[0] + t * dx, a[1] + t * dy);
        let d = ((p[0] - qx).powi(2) + (p[1] - qy).powi(2)).sqrt();
        if d < best.0 {
            best = (d, (i == 0 && t == 0.0) || (i == last && t == 1.0));
        }
    }
    best
}

/// Length of a path, metres.
fn travelled_m(path: &[[f64; 2]]) -> f64 {
    path.windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// Largest heading increase (left turn) and decrease (right turn) over any
/// interval of an unwrapped heading, degrees.
pub fn largest_turns(h: &[f64]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut left, mut right) = (0.0f64, 0.0f64);
    for &x in h {
        lo = lo.min(x);
        hi = hi.max(x);
        left = left.max(x - lo);
        right = right.max(hi - x);
    }
    (left, right)
}

/// Worst distance (m) of the last 40 % of `path` to each of `others`, and
/// the number of points compared (points whose nearest point on the other
/// path is one of its ends are not compared).
pub fn late_separation_m(path: &[[f64; 2]], others: &[&[[f64; 2]]]) -> (f64, usize) {
    let late = &path[(path.len() as f64 * 0.6) as usize..];
    let (mut worst, mut n) = (0.0f64, 0usize);
    for other in others {
        for p in late {
            let (d, at_end) = nearest_on_path(*p, other);
            if !at_end {
                worst = worst.max(d);
                n += 1;
            }
        }
    }
    (worst, n)
}

/// The largest heading change (degrees) between two samples no later than
/// `within_s`, and the times of its start and end.
pub fn largest_heading_change(t: &Track, within_s: f64) -> (f64, f64, f64) {
    let h = t.unwrapped_heading_deg();
    let n = t.t_s.iter().take_while(|&&s| s <= within_s).count();
    // Running min and max: the best change ending at i starts at the
    // extreme seen so far.
    let (mut best, mut t0, mut t1) = (0.0, 0.0, 0.0);
    let (mut imin, mut imax) = (0usize, 0usize);
    for i in 0..n {
        if h[i] < h[imin] {
            imin = i;
        }
        if h[i] > h[imax] {
            imax = i;
        }
        for j in [imin, imax] {
            let d = (h[i] - h[j]).abs();
            if d > best {
                best = d;
                t0 = t.t_s[j];
                t1 = t.t_s[i];
            }
        }
    }
    (best, t0, t1)
}

/// Sign changes of the command per 10 s of run (a command below 0.5 deg/s
/// in size counts as no sign; a change across it still counts once).
pub fn chatter_per_10s(t: &Track) -> f64 {
    let mut last = 0.0f64;
    let mut changes = 0usize;
    for &c in &t.cmd_deg_s {
        if c.abs() < 0.5 {
            continue;
        }
        if last != 0.0 && c.signum() != last {
            changes += 1;
        }
        last = c.signum();
    }
    let dur = t.t_s.last().copied().unwrap_or(0.0) - t.t_s.first().copied().unwrap_or(0.0);
    if dur > 0.0 {
        10.0 * changes as f64 / dur
    } else {
        0.0
    }
}

/// The side on which the ground ahead of a pose is higher: positive when
/// the left is higher (the edge is on the right), from the world heights
/// 2-6 m ahead and 2 m either side.
pub fn higher_side(world: &worlds::World, x_m: f64, y_m: f64, heading_deg: f64) -> f64 {
    let (s, c) = heading_deg.to_radians().sin_cos();
    let (fx, fy, lx, ly) = (c, s, -s, c);
    let mut sum = 0.0;
    for k in 0..5 {
        let d = 2.0 + k as f64;
        let (px, py) = (x_m + fx * d, y_m + fy * d);
        let hl = world.height_m(px + 2.0 * lx, py + 2.0 * ly);
        let hr = world.height_m(px - 2.0 * lx, py - 2.0 * ly);
        if let (Some(hl), Some(hr)) = (hl, hr) {
            sum += hl - hr;
        }
    }
    sum
}

/// Every behaviour of the six trials (`tracks[i]` is trial `i + 1`;
/// `trial4_world` is the world trial 4 ran on).
pub fn evaluate(tracks: &[Track], trial4_world: &worlds::World) -> Vec<Check> {
    let mut out = Vec::new();
    if tracks.len() < 6 || tracks.iter().any(Track::is_empty) {
        return out;
    }
    let paths: Vec<Vec<[f64; 2]>> = tracks.iter().map(Track::xy).collect();
    let route = &paths[0];
    // Trials 1-3.
    for i in 0..3 {
        let start_gap = (0..3)
            .filter(|&j| j != i)
            .map(|j| {
                let (a, b) = (paths[i][0], paths[j][0]);
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        out.push(Check {
            trial: i + 1,
            behaviour: "starts apart",
            pass: start_gap >= 2.0,
            value: start_gap,
            unit: "m",
            threshold: ">= 2",
            n: 2,
        });
        let others: Vec<&[[f64; 2]]> = (0..3)
            .filter(|&j| j != i)
            .map(|j| paths[j].as_slice())
            .collect();
        let (worst, n) = late_separation_m(&paths[i], &others);
        out.push(Check {
            trial: i + 1,
            behaviour: "converges",
            pass: n > 0 && worst <= 1.5,
            // Nothing compared (a rover that barely moved): no distance.
            value: if n > 0 { worst } else { f64::NAN },
            unit: "m",
            threshold: "<= 1.5",
            n,
        });
        let (left, right) = largest_turns(&tracks[i].unwrapped_heading_deg());
        out.push(Check {
            trial: i + 1,
            behaviour: "turns both ways",
            pass: left.min(right) >= 15.0,
            value: left.min(right),
            unit: "deg",
            threshold: ">= 15",
            n: tracks[i].len(),
        });
    }
    // Trial 4.
    let t4 = &tracks[3];
    let zmin = t4.z_m.iter().copied().fold(f64::INFINITY, f64::min);
    out.push(Check {
        trial: 4,
        behaviour: "starts on a hilltop",
        pass: t4.z_m[0] - zmin >= 1.5,
        value: t4.z_m[0] - zmin,
        unit: "m",
        threshold: ">= 1.5",
        n: t4.len(),
    });
    let side = higher_side(trial4_world, t4.x_m[0], t4.y_m[0], t4.heading_deg[0]);
    let h = t4.unwrapped_heading_deg();
    let first = h.iter().map(|x| x - h[0]).find(|d| d.abs() >= 10.0);
    let away = match first {
        Some(d) => side.abs() > 0.05 && d.signum() == side.signum(),
        None => false,
    };
    out.push(Check {
        trial: 4,
        behaviour: "first turns away from the edge",
        pass: away,
        value: first.unwrap_or(0.0),
        unit: "deg (+ left)",
        threshold: "towards the higher side",
        n: t4.len(),
    });
    let mut rolls: Vec<f64> = t4
        .pitch_deg
        .iter()
        .zip(&t4.roll_deg)
        .filter(|(p, _)| p.abs() >= 5.0)
        .map(|(_, r)| r.abs())
        .collect();
    rolls.sort_by(f64::total_cmp);
    // The median: the mean of the two middle values of an even count.
    let n = rolls.len();
    let med = match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => rolls[n / 2],
        _ => 0.5 * (rolls[n / 2 - 1] + rolls[n / 2]),
    };
    out.push(Check {
        trial: 4,
        behaviour: "comes down the fall line",
        pass: !rolls.is_empty() && med <= 3.0,
        value: med,
        unit: "deg median |roll|",
        threshold: "<= 3",
        n: rolls.len(),
    });
    for trial in [4, 5] {
        let path = &paths[trial - 1];
        let p = *path.last().unwrap_or(&[f64::NAN; 2]);
        let (d, _) = nearest_on_path(p, route);
        out.push(Check {
            trial,
            behaviour: "rejoins the route",
            pass: d <= 2.0 && travelled_m(path) >= 2.0 && !tracks[trial - 1].tipped,
            value: d,
            unit: "m",
            threshold: "<= 2, moved >= 2, not tipped",
            n: route.len(),
        });
    }
    // Trial 5.
    let t5 = &tracks[4];
    let (turn, ta, tb) = largest_heading_change(t5, 90.0);
    let n90 = t5.t_s.iter().filter(|&&s| s <= 90.0).count();
    out.push(Check {
        trial: 5,
        behaviour: "U-turns within 90 s",
        pass: turn >= 150.0,
        value: turn,
        unit: "deg",
        threshold: ">= 150",
        n: n90,
    });
    let during: Vec<f64> = t5
        .t_s
        .iter()
        .zip(&t5.terrain_slope_deg)
        .filter(|(s, _)| **s >= ta && **s <= tb)
        .map(|(_, g)| *g)
        .collect();
    let on_outskirts = during.iter().filter(|g| (1.0..10.0).contains(*g)).count();
    let frac = on_outskirts as f64 / during.len().max(1) as f64;
    let steepest = during.iter().copied().fold(0.0, f64::max);
    out.push(Check {
        trial: 5,
        behaviour: "on a hill's shallow outskirts during the U-turn",
        pass: turn >= 150.0 && !during.is_empty() && frac >= 0.25 && steepest <= 15.0,
        value: frac,
        unit: "fraction at 1-10 deg",
        threshold: ">= 0.25, max <= 15 deg",
        n: during.len(),
    });
    // Trial 6: level all the way, on a run that went somewhere and ended
    // upright.
    let roll6 = tracks[5]
        .roll_deg
        .iter()
        .map(|r| r.abs())
        .fold(0.0, f64::max);
    out.push(Check {
        trial: 6,
        behaviour: "stays level",
        pass: roll6 <= 5.0 && travelled_m(&paths[5]) >= 2.0 && !tracks[5].tipped,
        value: roll6,
        unit: "deg max |roll|",
        threshold: "<= 5, moved >= 2, not tipped",
        n: tracks[5].len(),
    });
    // All.
    for (i, t) in tracks.iter().enumerate() {
        out.push(Check {
            trial: i + 1,
            behaviour: "does not tip over",
            pass: !t.tipped,
            value: if t.tipped { 1.0 } else { 0.0 },
            unit: "tipped",
            threshold: "0",
            n: t.len(),
        });
        let roll = t.roll_deg.iter().map(|r| r.abs()).fold(0.0, f64::max);
        out.push(Check {
            trial: i + 1,
            behaviour: "rolls at most 15 deg",
            pass: roll <= 15.0,
            value: roll,
            unit: "deg max |roll|",
            threshold: "<= 15",
            n: t.len(),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(heading_deg: &[f64], cmd_deg_s: &[f64]) -> Track {
        let n = heading_deg.len();
        Track {
            t_s: (0..n).map(|i| i as f64).collect(),
            x_m: (0..n).map(|i| i as f64).collect(),
            y_m: vec![0.0; n],
            z_m: vec![0.0; n],
            heading_deg: heading_deg.to_vec(),
            roll_deg: vec![0.0; n],
            pitch_deg: vec![0.0; n],
            terrain_slope_deg: vec![0.0; n],
            cmd_deg_s: cmd_deg_s.to_vec(),
            tipped: false,
        }
    }

    #[test]
    fn paths_turns_and_chatter() {
        let path = [[0.0, 0.0], [10.0, 0.0]];
        assert_eq!(nearest_on_path([5.0, 2.0], &path), (2.0, false));
        assert_eq!(nearest_on_path([-3.0, 4.0], &path), (5.0, true));
        // A path that ends (or starts) standing still still has its ends.
        let still = [[0.0, 0.0], [0.0, 0.0], [10.0, 0.0], [10.0, 0.0]];
        assert_eq!(nearest_on_path([13.0, 4.0], &still), (5.0, true));
        assert_eq!(nearest_on_path([-3.0, 4.0], &still), (5.0, true));
        assert_eq!(nearest_on_path([5.0, 2.0], &still), (2.0, false));
        assert_eq!(largest_turns(&[0.0, 20.0, 5.0, 30.0]), (30.0, 15.0));
        // Unwrapping across ±180 and a 200° turn within the window.
        let t = track(&[170.0, -170.0, -90.0, -10.0, 10.0], &[0.0; 5]);
        assert_eq!(
            t.unwrapped_heading_deg(),
            vec![170.0, 190.0, 270.0, 350.0, 370.0]
        );
        assert_eq!(largest_heading_change(&t, 10.0), (200.0, 0.0, 4.0));
        assert_eq!(largest_heading_change(&t, 2.0).0, 100.0);
        // Four sign changes in 5 s (zeros skipped) = 8 per 10 s.
        let c = track(&[0.0; 6], &[8.0, -8.0, 0.0, 8.0, -8.0, 8.0]);
        assert_eq!(chatter_per_10s(&c), 8.0);
    }

    /// "Rejoins the route" needs a run that moved and did not tip over, and
    /// the check on the U-turn's terrain needs a U-turn.
    #[test]
    fn rejoining_needs_a_run_that_moved_and_the_u_turn_terrain_needs_a_u_turn() {
        let world = worlds::World::new(worlds::WorldSpec::default()).expect("flat world");
        let on_route = track(&[0.0; 20], &[0.0; 20]);
        let mut away = on_route.clone();
        for (k, y) in away.y_m.iter_mut().enumerate() {
            *y = if (5..12).contains(&k) { 4.0 } else { 0.0 };
        }
        let mut shallow = on_route.clone();
        shallow.terrain_slope_deg = vec![5.0; 20];
        let get = |checks: &[Check], trial: usize, name: &str| {
            checks
                .iter()
                .find(|c| c.trial == trial && c.behaviour == name)
                .cloned()
                .expect("check present")
        };
        let mut tracks = vec![on_route.clone(); 6];
        tracks[4] = shallow.clone();
        let mut still = on_route.clone();
        still.x_m = vec![3.0; 20];
        tracks[3] = still;
        let checks = evaluate(&tracks, &world);
        // Never moved (though it ends on the route, 0 m).
        let c = get(&checks, 4, "rejoins the route");
        assert!(!c.pass && c.value == 0.0, "{c:?}");
        // Shallow ground all along, but no U-turn.
        let c = get(
            &checks,
            5,
            "on a hill's shallow outskirts during the U-turn",
        );
        assert!(!c.pass, "{c:?}");
        // Leaves and comes back: rejoins; the same run tipped over does not.
        // (A run along the route rejoins too: it drove and ends on it.)
        tracks[3] = away.clone();
        assert!(get(&evaluate(&tracks, &world), 4, "rejoins the route").pass);
        tracks[3].tipped = true;
        assert!(!get(&evaluate(&tracks, &world), 4, "rejoins the route").pass);
        // A number that could not be computed reads n/a, not NaN.
        let c = get(&checks, 4, "comes down the fall line");
        assert!(!c.pass && c.value_text(2) == "n/a", "{c:?}");
        // Trial 6 stays level only on a run that drove and did not tip; a
        // trial 1 that compared nothing has no convergence distance.
        assert!(get(&checks, 6, "stays level").pass);
        let mut t = tracks.clone();
        t[5].tipped = true;
        // Trial 1 ends beyond both ends of the others: nothing to compare.
        t[0].x_m = vec![100.0; 20];
        let checks = evaluate(&t, &world);
        assert!(!get(&checks, 6, "stays level").pass);
        let mut stood = on_route.clone();
        stood.x_m = vec![3.0; 20];
        t[5] = stood;
        assert!(!get(&evaluate(&t, &world), 6, "stays level").pass);
        let c = get(&checks, 1, "converges");
        assert!(!c.pass && c.n == 0 && c.value_text(2) == "n/a", "{c:?}");
    }
}
