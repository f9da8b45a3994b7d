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
//! Test: the normalised median test of particle image velocimetry, the
//! standard way to drop spurious vectors from a grid of local estimates
//! (Westerweel & Scarano, "Universal outlier detection for PIV data",
//! Experiments in Fluids 39, 2005). For a cell with value `v` whose
//! 8-neighbours with an estimate have median `m`, and whose neighbours'
//! residuals `|v_i − m|` have median `r_m`, the normalised residual is
//! `|v − m| / (r_m + ε)`; the cell keeps its estimate when that is at most
//! `threshold` (2 in Westerweel & Scarano) and it has at least `min_neighbours`
//! estimated neighbours. `ε` (`noise_rad`) is the estimates' own noise
//! level, so that agreeing neighbours do not make the test arbitrarily
//! strict. Normalising by the neighbours' own spread is what lets a real
//! change of slope through: on a hill's flank seen at close range the
//! neighbours disagree with each other, the tolerance widens, and the steep
//! cells stay, where a fixed threshold of a few degrees drops most of them
//! (measured on the straight traverse: a fixed 3° kept 65 of the 168
//! estimates on ground steeper than 10°, this test 102). Every cell is
//! judged against the original grid (one pass, order-free).
//!
//! Limits: a real slope change at a cell whose neighbours all agree with
//! each other (one steep cell at the rim of level ground) is dropped; a
//! cell alone (no estimated neighbour) is dropped; bad neighbours that
//! agree with each other outvote a good cell among them.
//!
//! Does not: replace a dropped estimate (no smoothing: the kept values are
//! the cells' own), look across frames, or choose the estimators it is
//! applied to (the simulator applies it to all but the paper's, which it
//! keeps as the paper describes it).

/// Parameters of the neighbour test.
#[derive(Clone, Debug, PartialEq)]
pub struct ConsistencyParams {
    /// Largest normalised residual `|v − m| / (r_m + ε)` that keeps a
    /// cell (default 2, Westerweel & Scarano's); non-positive or
    /// non-finite turns the test off.
    pub threshold: f64,
    /// `ε`: the estimates' noise level, radians (default 0.5°).
    pub noise_rad: f64,
    /// Neighbours with an estimate a cell needs to be kept (default 1).
    pub min_neighbours: usize,
}

impl Default for ConsistencyParams {
    fn default() -> Self {
        ConsistencyParams {
            threshold: 2.0,
            noise_rad: 0.5f64.to_radians(),
            min_neighbours: 1,
        }
    }
}

impl ConsistencyParams {
    /// Whether the test runs.
    pub fn enabled(&self) -> bool {
        self.threshold.is_finite() && self.threshold > 0.0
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
    median_in_place(&mut diffs[..n])
}

/// The median of `values` (sorted in place; the mean of the middle two for
/// an even count), `None` when empty. Shared with [`crate::crossed`].
pub(crate) fn median_in_place(values: &mut [f64]) -> Option<f64> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    values.sort_by(f64::total_cmp);
    Some(if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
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
    let eps = params.noise_rad.max(0.0);
    let mut dropped = 0;
    for (index, slope) in slopes_rad.iter_mut().enumerate() {
        let Some(v) = grid[index] else {
            continue;
        };
        // m − v, then the neighbours' own spread around m.
        let keep = neighbour_median(&grid, rows, cols, index, params.min_neighbours, |n, v| {
            n - v
        })
        .is_some_and(|m_minus_v| {
            let m = v + m_minus_v;
            let spread =
                neighbour_median(&grid, rows, cols, index, 1, |n, _| (n - m).abs()).unwrap_or(0.0);
            m_minus_v.abs() <= params.threshold * (spread + eps)
        });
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
        // Within the tolerance (2 × (0 + 0.5°) for agreeing neighbours)
        // nothing changes.
        let mut s = deg(&[0.0, 0.8, 0.0]);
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
                threshold: 0.0,
                ..Default::default()
            },
            ConsistencyParams {
                threshold: f64::NAN,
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
    fn the_tolerance_widens_with_the_neighbours_own_spread() {
        // A steep cell on a hill's flank: its neighbours range from 0° to
        // 25° (median 11°, residual median 5°), so the tolerance is
        // 2 × (5° + 0.5°) = 11° and 20° is kept.
        let flank = [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 12.0, 8.0];
        let mut g = vec![0.0; 9];
        let mut k = 0;
        for (i, v) in g.iter_mut().enumerate() {
            if i != 4 {
                *v = flank[k];
                k += 1;
            }
        }
        g[4] = 20.0;
        let mut s = deg(&g);
        drop_inconsistent(&mut s, 3, 3, &ConsistencyParams::default());
        assert!(s[4].is_finite(), "the flank cell was dropped");
        // The same 20° among neighbours that agree on level ground is not.
        let mut s = deg(&[0.1, -0.1, 0.2, 0.0, 20.0, 0.1, -0.2, 0.0, 0.1]);
        drop_inconsistent(&mut s, 3, 3, &ConsistencyParams::default());
        assert!(s[4].is_nan(), "the outlier was kept");
        assert_eq!(s.iter().filter(|v| v.is_finite()).count(), 8);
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
