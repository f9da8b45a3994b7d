//! Stage 7: the neighbour test on slopes. A frame's slope estimates come
//! one per cell of the grid; terrain is smooth at the scale of a cell, so a
//! cell whose slope breaks from the slopes of the cells around it is far
//! more often a bad line (a snow-grain cell, a band seen near end-on, the
//! hood's edge, a rut) than a real step of the ground. This stage drops
//! such estimates.
//!
//! Input: one frame's slopes on a `rows` × `cols` grid (radians, any
//! estimator's, `NaN` or a missing cell = no estimate). Output: the same
//! grid with the inconsistent cells set to `NaN`, and how many were
//! dropped.
//!
//! Test: the median test of particle image velocimetry, the standard way
//! to drop spurious vectors from a grid of local estimates (Westerweel,
//! "Efficient detection of spurious vectors in particle image velocimetry
//! data", Experiments in Fluids 16, 1994; its normalised form in
//! Westerweel & Scarano, "Universal outlier detection for PIV data",
//! Experiments in Fluids 39, 2005). A cell keeps its estimate when it has
//! at least `min_neighbours` estimates among its 8 neighbours and differs
//! from their median by at most `max_deviation_rad`; every cell is judged
//! against the original grid (one pass, order-free). The plain threshold is
//! used rather than the normalised one: measured on the winding drive and
//! the straight traverse (see README), the normalised test kept more of
//! the bad lines at the same count, because a cell's neighbours on a hill
//! often disagree with each other by more than the estimate errors.
//!
//! Limits: a real slope change of more than `max_deviation_rad` between
//! neighbouring cells (a hill's rim seen at close range) loses the cell on
//! the far side of the change; a cell alone (no estimated neighbour) is
//! dropped; two bad neighbours that agree with each other outvote one good
//! cell between them.
//!
//! Does not: replace a dropped estimate (no smoothing: the kept values are
//! the cells' own), look across frames, or judge the paper's estimator,
//! which the simulator keeps as the paper describes it.

/// Parameters of the neighbour test.
#[derive(Clone, Debug, PartialEq)]
pub struct ConsistencyParams {
    /// Largest difference between a cell's slope and the median of its
    /// neighbours' that keeps the cell, radians (default 3°); non-positive
    /// or non-finite turns the test off.
    pub max_deviation_rad: f64,
    /// Neighbours with an estimate a cell needs to be kept (default 1).
    pub min_neighbours: usize,
}

impl Default for ConsistencyParams {
    fn default() -> Self {
        ConsistencyParams {
            max_deviation_rad: 3f64.to_radians(),
            min_neighbours: 1,
        }
    }
}

impl ConsistencyParams {
    /// Whether the test runs.
    pub fn enabled(&self) -> bool {
        self.max_deviation_rad.is_finite() && self.max_deviation_rad > 0.0
    }
}

/// The median of `diff(neighbour, value)` over the 8-neighbours of cell
/// `index` of a `rows` × `cols` grid that hold a value, or `None` when the
/// cell is empty or fewer than `min_neighbours` (at least 1) neighbours
/// hold one. Shared by the slope test here and the track cells' angle test
/// ([`crate::tracks`]).
pub fn neighbour_median(
    grid: &[Option<f64>],
    rows: usize,
    cols: usize,
    index: usize,
    min_neighbours: usize,
    diff: impl Fn(f64, f64) -> f64,
) -> Option<f64> {
    if rows == 0 || cols == 0 || grid.len() < rows * cols || index >= rows * cols {
        return None;
    }
    let value = grid[index]?;
    let (row, col) = ((index / cols) as i64, (index % cols) as i64);
    let mut diffs = [0.0f64; 8];
    let mut n = 0;
    for dr in -1i64..=1 {
        for dc in -1i64..=1 {
            let (r, k) = (row + dr, col + dc);
            if (dr, dc) == (0, 0) || r < 0 || k < 0 || r >= rows as i64 || k >= cols as i64 {
                continue;
            }
            if let Some(v) = grid[r as usize * cols + k as usize] {
                diffs[n] = diff(v, value);
                n += 1;
            }
        }
    }
    if n < min_neighbours.max(1) {
        return None;
    }
    let d = &mut diffs[..n];
    d.sort_by(f64::total_cmp);
    Some(if n % 2 == 1 {
        d[n / 2]
    } else {
        0.5 * (d[n / 2 - 1] + d[n / 2])
    })
}

/// Sets to `NaN` every slope of the `rows` × `cols` grid `slopes_rad`
/// (row-major, `NaN` = no estimate) that fails the neighbour test, judged
/// against the grid as given; returns how many were dropped. Does nothing
/// when the test is off or the grid's length is not `rows × cols`.
pub fn drop_inconsistent(
    slopes_rad: &mut [f64],
    rows: usize,
    cols: usize,
    params: &ConsistencyParams,
) -> usize {
    if !params.enabled() || slopes_rad.len() != rows * cols {
        return 0;
    }
    let grid: Vec<Option<f64>> = slopes_rad
        .iter()
        .map(|&s| s.is_finite().then_some(s))
        .collect();
    let mut dropped = 0;
    for (index, slope) in slopes_rad.iter_mut().enumerate() {
        if grid[index].is_none() {
            continue;
        }
        let keep = neighbour_median(&grid, rows, cols, index, params.min_neighbours, |n, v| {
            n - v
        })
        .is_some_and(|m| m.abs() <= params.max_deviation_rad);
        if !keep {
            *slope = f64::NAN;
            dropped += 1;
        }
    }
    dropped
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: usize = 8;
    const C: usize = 8;

    fn deg(grid: &[f64]) -> Vec<f64> {
        grid.iter().map(|d| d.to_radians()).collect()
    }

    #[test]
    fn a_lone_outlier_is_dropped_and_nothing_else() {
        // A smooth ramp of slopes (a hillside: 0.5° more per column) with
        // one cell 20° off.
        let mut g: Vec<f64> = (0..R * C).map(|i| 2.0 + 0.5 * (i % C) as f64).collect();
        g[3 * C + 4] = 25.0;
        let mut s = deg(&g);
        let dropped = drop_inconsistent(&mut s, R, C, &ConsistencyParams::default());
        assert_eq!(dropped, 1);
        for (i, v) in s.iter().enumerate() {
            assert_eq!(v.is_nan(), i == 3 * C + 4, "cell {i}");
        }
    }

    #[test]
    fn lone_cells_are_dropped_and_missing_cells_stay_missing() {
        let mut s = vec![f64::NAN; R * C];
        s[0] = 0.1; // no neighbour with an estimate
        s[5 * C + 5] = 0.05;
        s[5 * C + 6] = 0.06; // two agreeing neighbours
        let dropped = drop_inconsistent(&mut s, R, C, &ConsistencyParams::default());
        assert_eq!(dropped, 1);
        assert!(s[0].is_nan());
        assert_eq!((s[5 * C + 5], s[5 * C + 6]), (0.05, 0.06));
        assert_eq!(s.iter().filter(|v| v.is_finite()).count(), 2);
    }

    #[test]
    fn each_cell_is_judged_against_the_original_grid() {
        // A 3-cell row 0°, 10°, 0°: the middle one is dropped, and the
        // outer ones (whose only neighbour was the middle one, 10° off)
        // too, because they are judged before the middle one is removed.
        let mut s = deg(&[0.0, 10.0, 0.0]);
        let dropped = drop_inconsistent(&mut s, 1, 3, &ConsistencyParams::default());
        assert_eq!(dropped, 3);
        // Within the threshold nothing changes.
        let mut s = deg(&[0.0, 2.5, 0.0]);
        assert_eq!(
            drop_inconsistent(&mut s, 1, 3, &ConsistencyParams::default()),
            0
        );
    }

    #[test]
    fn off_or_misshapen_does_nothing() {
        let g = deg(&[0.0, 30.0, 0.0, 0.0]);
        for p in [
            ConsistencyParams {
                max_deviation_rad: 0.0,
                ..Default::default()
            },
            ConsistencyParams {
                max_deviation_rad: f64::NAN,
                ..Default::default()
            },
        ] {
            let mut s = g.clone();
            assert_eq!(drop_inconsistent(&mut s, 2, 2, &p), 0);
            assert_eq!(s, g);
        }
        let mut s = g.clone();
        assert_eq!(
            drop_inconsistent(&mut s, 3, 3, &ConsistencyParams::default()),
            0
        );
        assert_eq!(s, g);
    }

    #[test]
    fn the_median_of_an_even_count_is_the_mean_of_the_middle_two() {
        let grid = [Some(0.0), Some(1.0), Some(3.0), None];
        // Cell 3 is empty: no median.
        assert_eq!(neighbour_median(&grid, 2, 2, 3, 1, |n, v| n - v), None);
        // Cell 0's neighbours: 1 and 3 → median 2.
        assert_eq!(neighbour_median(&grid, 2, 2, 0, 1, |n, v| n - v), Some(2.0));
        assert_eq!(neighbour_median(&grid, 2, 2, 0, 3, |n, v| n - v), None);
    }
}
