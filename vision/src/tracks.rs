//! Stage 6: snow-track cells. The paper's Fig. 3e failure: vehicle tracks
//! are long, straight, high-contrast lines that the Hough transform reads
//! as striations. This stage flags the cells whose line does not belong to
//! the striation family around them; flagged cells get no estimate.
//!
//! Input: the cell estimates of one frame (grid rows × cols, angles in
//! radians). Output: one flag per estimate, true for a suspected track.
//!
//! Cue: the striations are one family of roughly parallel lines on the
//! ground, so neighbouring cells see them at similar image angles (the
//! family's vanishing point moves slowly across the image, and a slope
//! tilts a region of cells together). A track runs in its own ground
//! direction and converges on another vanishing point, so where its ruts
//! win a cell's Hough vote the cell's angle breaks from its neighbours'.
//! The test is robust to the track's own neighbours: a cell is flagged when
//! the median of the wrapped angle differences `θ_neighbour − θ_cell` (in
//! `(−π/2, π/2]`) over its 8-neighbours with an estimate exceeds
//! `max_deviation_rad` in magnitude, given at least `min_neighbours` of
//! them. A track crossing the view covers a chain of cells, so most of each
//! of its cells' neighbours are striation cells and the median is theirs.
//! This is the vanishing-point argument of the paper's Sec. VII made local:
//! consistent lines converge together, tracks do not (cf. Rasmussen,
//! "Grouping dominant orientations for ill-structured road following",
//! CVPR 2004, where a road's ruts are found by their vote for a vanishing
//! point).
//!
//! Limits: a track that runs almost along the striations (within
//! `max_deviation_rad` in the image) is not flagged; it also bends the
//! estimates little. A region where several tracks cross, covering most of
//! a neighbourhood, can outvote the striations. An abrupt real change of
//! slope between neighbouring cells of more than `max_deviation_rad` in
//! image angle is flagged too.
//!
//! Does not: look at pixels (the ruts' darkness or their pair at a gauge),
//! or use the rover's knowledge of its own path.

use crate::CellEstimate;

/// Parameters of the track-cell test.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackParams {
    /// Run the test (default true).
    pub enabled: bool,
    /// Largest median angle difference to the neighbours for a striation
    /// cell, radians (default 20°).
    pub max_deviation_rad: f64,
    /// Cells with fewer neighbouring estimates are not judged (default 3).
    pub min_neighbours: usize,
}

impl Default for TrackParams {
    fn default() -> Self {
        Self {
            enabled: true,
            max_deviation_rad: 20f64.to_radians(),
            min_neighbours: 3,
        }
    }
}

/// `a − b` wrapped into `(−π/2, π/2]` (line angles are modulo π).
fn line_angle_diff(a: f64, b: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let d = (a - b).rem_euclid(PI);
    if d > FRAC_PI_2 {
        d - PI
    } else {
        d
    }
}

/// One flag per entry of `cells` (a `rows` × `cols` grid, at most one
/// estimate per cell): true where the cell's line breaks from its
/// neighbours' (see the module docs). All false when disabled.
pub fn flag_cells(
    cells: &[CellEstimate],
    rows: usize,
    cols: usize,
    params: &TrackParams,
) -> Vec<bool> {
    let mut flags = vec![false; cells.len()];
    if !params.enabled || rows == 0 || cols == 0 || !params.max_deviation_rad.is_finite() {
        return flags;
    }
    let mut grid: Vec<Option<f64>> = vec![None; rows * cols];
    for c in cells {
        if c.row < rows && c.col < cols {
            grid[c.row * cols + c.col] = Some(c.angle_rad);
        }
    }
    let mut diffs = Vec::with_capacity(8);
    for (flag, c) in flags.iter_mut().zip(cells) {
        if c.row >= rows || c.col >= cols {
            continue;
        }
        diffs.clear();
        for dr in -1i64..=1 {
            for dc in -1i64..=1 {
                let (r, k) = (c.row as i64 + dr, c.col as i64 + dc);
                if (dr, dc) == (0, 0) || r < 0 || k < 0 || r >= rows as i64 || k >= cols as i64 {
                    continue;
                }
                if let Some(a) = grid[r as usize * cols + k as usize] {
                    diffs.push(line_angle_diff(a, c.angle_rad));
                }
            }
        }
        if diffs.len() < params.min_neighbours.max(1) {
            continue;
        }
        diffs.sort_by(f64::total_cmp);
        let n = diffs.len();
        let median = if n % 2 == 1 {
            diffs[n / 2]
        } else {
            0.5 * (diffs[n / 2 - 1] + diffs[n / 2])
        };
        *flag = median.abs() > params.max_deviation_rad;
    }
    flags
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(row: usize, col: usize, deg: f64) -> CellEstimate {
        CellEstimate {
            row,
            col,
            angle_rad: deg.to_radians(),
            confidence: 1.0,
            u_px: 0.0,
            v_px: 0.0,
            inliers: 10,
        }
    }

    /// A 6 × 6 grid of striations at `base` degrees, with a diagonal track
    /// at `track` degrees through cells (r, r).
    fn grid(base: f64, track: f64) -> Vec<CellEstimate> {
        let mut v = Vec::new();
        for r in 0..6 {
            for c in 0..6 {
                v.push(cell(
                    r,
                    c,
                    if r == c { track } else { base + 0.5 * c as f64 },
                ));
            }
        }
        v
    }

    #[test]
    fn a_track_across_the_striations_is_flagged_and_only_it() {
        let cells = grid(2.0, 50.0);
        let flags = flag_cells(&cells, 6, 6, &TrackParams::default());
        let n = flags.iter().filter(|&&f| f).count();
        assert_eq!(n, 6, "{flags:?}");
        for (f, c) in flags.iter().zip(&cells) {
            assert_eq!(*f, c.row == c.col, "{c:?}");
        }
    }

    #[test]
    fn angles_wrap_at_the_vertical() {
        // Striations near vertical on both sides of ±90°: one family.
        let mut cells = grid(89.0, 89.0);
        for c in cells.iter_mut() {
            if (c.row + c.col) % 2 == 0 {
                c.angle_rad = (-88f64).to_radians();
            }
        }
        let flags = flag_cells(&cells, 6, 6, &TrackParams::default());
        assert!(flags.iter().all(|&f| !f), "{flags:?}");
        assert!(
            (line_angle_diff(89f64.to_radians(), (-89f64).to_radians()).to_degrees() - (-2.0))
                .abs()
                < 1e-9
        );
    }

    #[test]
    fn a_smooth_slope_change_and_a_disabled_test_flag_nothing() {
        // Angles rising 8° per column: a hill flank coming into view.
        let mut cells = Vec::new();
        for r in 0..6 {
            for c in 0..6 {
                cells.push(cell(r, c, 8.0 * c as f64));
            }
        }
        let flags = flag_cells(&cells, 6, 6, &TrackParams::default());
        assert!(flags.iter().all(|&f| !f), "{flags:?}");
        let off = TrackParams {
            enabled: false,
            ..TrackParams::default()
        };
        assert!(flag_cells(&grid(0.0, 60.0), 6, 6, &off).iter().all(|&f| !f));
        // Isolated cells are not judged.
        let lone = vec![cell(0, 0, 0.0), cell(3, 3, 70.0)];
        assert!(flag_cells(&lone, 6, 6, &TrackParams::default())
            .iter()
            .all(|&f| !f));
    }
}
