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
//! point). A cell that keeps fewer than `min_neighbours` neighbouring
//! estimates after that test cannot be confirmed as striation and is
//! dropped as well (`drop_unconfirmed`): near the camera a rut is wide,
//! the pixel cue below removes the cells around it, and what is left is
//! a lone cell, or a pair of cells along the same rut that agree with each
//! other and with nothing else. The project's neighbour test on slopes
//! ([`crate::consistency`]) drops such cells for its estimators; this rule
//! gives the paper's estimator the same protection while the track stage
//! is on.
//!
//! A second cue works on pixels, before the edges: ruts are pressed snow
//! in shade, darker than any band around them. A pixel darker than
//! `(1 − dark_ratio)` times the mean gray of the square window of radius
//! `dark_window_px` around it is a rut pixel; rut pixels, dilated by
//! `dark_dilate_px` (the band-pass spreads a rut's edges about that far),
//! leave the region mask, so a rut makes no edges and the cell's line comes
//! from the striations beside it; a cell with more than
//! `dark_cell_fraction` of its pixels so marked gets no estimate (a rut
//! on a light band can be lighter than the ratio, and its remains would
//! still draw a line). This catches the near ruts that cover a
//! whole group of neighbouring cells, where the angle test has no
//! striation majority to compare with. The bands' dark halves stay below
//! the ratio for the contrasts of snow (the default 0.25 assumes the dark
//! half of a band is at most about a fifth below its surroundings).
//!
//! Limits: a track that runs almost along the striations (within
//! `max_deviation_rad` in the image) is not flagged; it also bends the
//! estimates little. A region where several tracks cross, covering most of
//! a neighbourhood, can outvote the striations. An abrupt real change of
//! slope between neighbouring cells of more than `max_deviation_rad` in
//! image angle is flagged too. Dropping unconfirmed cells costs estimates
//! at the grid's edges and corners next to a flagged or empty cell (a
//! corner cell has only three neighbours), and every estimate of a frame
//! whose estimates are sparse.
//!
//! Does not: look for the ruts' pair at a gauge, or use the rover's
//! knowledge of its own path.

use crate::CellEstimate;

/// Parameters of the track-cell test.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackParams {
    /// Run both cues (default false: an opt-in stage).
    pub enabled: bool,
    /// Largest median angle difference to the neighbours for a striation
    /// cell, radians (default 20°).
    pub max_deviation_rad: f64,
    /// Cells with fewer neighbouring estimates are not judged by the angle
    /// test (default 3).
    pub min_neighbours: usize,
    /// After the angle test, drop every cell left with fewer than
    /// `min_neighbours` neighbouring estimates that passed it (default
    /// true; false keeps such cells, as before this rule).
    pub drop_unconfirmed: bool,
    /// A pixel this fraction darker than its window's mean is a rut pixel
    /// (default 0.25; 0 or less turns the pixel cue off).
    pub dark_ratio: f64,
    /// Radius of the square window of the mean, pixels (default 10 % of
    /// the width).
    pub dark_window_px: usize,
    /// Dilation of the rut pixels before they leave the mask, pixels
    /// (default twice the band-pass σ_low, 6 px at 640).
    pub dark_dilate_px: usize,
    /// A cell with more than this fraction of its pixels (dilated) rut
    /// pixels gets no estimate at all (default 0.01).
    pub dark_cell_fraction: f64,
}

impl TrackParams {
    /// Defaults for a `width`-pixel-wide image.
    pub fn for_size(width: u32, _height: u32) -> Self {
        Self {
            enabled: false,
            max_deviation_rad: 20f64.to_radians(),
            min_neighbours: 3,
            drop_unconfirmed: true,
            dark_ratio: 0.25,
            dark_window_px: ((f64::from(width) * 0.1).round() as usize).max(2),
            dark_dilate_px: ((f64::from(width) / 100.0).round() as usize).max(1),
            dark_cell_fraction: 0.01,
        }
    }
}

impl Default for TrackParams {
    fn default() -> Self {
        Self::for_size(640, 480)
    }
}

/// Rut pixels (see the module docs): 1 where a pixel of the `w` × `h` gray
/// image (row-major) is, or is within `dark_dilate_px` of, a pixel darker
/// than `(1 − dark_ratio)` times its window's mean; all 0 when the cue is
/// off.
pub fn dark_mask(gray: &[u8], w: usize, h: usize, params: &TrackParams) -> Vec<u8> {
    let mut out = vec![0u8; gray.len()];
    if !(params.enabled && params.dark_ratio > 0.0 && params.dark_ratio < 1.0)
        || w == 0
        || h == 0
        || gray.len() != w * h
    {
        return out;
    }
    // Integral image, (w + 1) × (h + 1).
    let iw = w + 1;
    let mut integral = vec![0u64; iw * (h + 1)];
    for y in 0..h {
        let mut row = 0u64;
        for x in 0..w {
            row += u64::from(gray[y * w + x]);
            integral[(y + 1) * iw + x + 1] = integral[y * iw + x + 1] + row;
        }
    }
    let r = params.dark_window_px.max(1);
    let keep = 1.0 - params.dark_ratio;
    let mut dark = vec![0u8; w * h];
    for y in 0..h {
        let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(h));
        for x in 0..w {
            let (x0, x1) = (x.saturating_sub(r), (x + r + 1).min(w));
            let sum = integral[y1 * iw + x1] + integral[y0 * iw + x0]
                - integral[y0 * iw + x1]
                - integral[y1 * iw + x0];
            let n = ((y1 - y0) * (x1 - x0)) as f64;
            dark[y * w + x] = u8::from(f64::from(gray[y * w + x]) * n < keep * sum as f64);
        }
    }
    // Square dilation, separable: rows, then columns.
    let d = params.dark_dilate_px;
    let mut rows = vec![0u8; w * h];
    for y in 0..h {
        let line = &dark[y * w..(y + 1) * w];
        let mut last: Option<usize> = None;
        // Distance to the nearest dark pixel on the left, then the right.
        for x in 0..w {
            if line[x] != 0 {
                last = Some(x);
            }
            if last.is_some_and(|l| x - l <= d) {
                rows[y * w + x] = 1;
            }
        }
        last = None;
        for x in (0..w).rev() {
            if line[x] != 0 {
                last = Some(x);
            }
            if last.is_some_and(|l| l - x <= d) {
                rows[y * w + x] = 1;
            }
        }
    }
    for x in 0..w {
        let mut last: Option<usize> = None;
        for y in 0..h {
            if rows[y * w + x] != 0 {
                last = Some(y);
            }
            if last.is_some_and(|l| y - l <= d) {
                out[y * w + x] = 1;
            }
        }
        last = None;
        for y in (0..h).rev() {
            if rows[y * w + x] != 0 {
                last = Some(y);
            }
            if last.is_some_and(|l| l - y <= d) {
                out[y * w + x] = 1;
            }
        }
    }
    out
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
/// neighbours', or, with `drop_unconfirmed`, where fewer than
/// `min_neighbours` neighbouring cells pass that test (see the module
/// docs). All false when disabled.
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
    for (flag, c) in flags.iter_mut().zip(cells) {
        if c.row >= rows || c.col >= cols {
            continue;
        }
        let median = crate::consistency::neighbour_median(
            &grid,
            rows,
            cols,
            c.row * cols + c.col,
            params.min_neighbours,
            line_angle_diff,
        );
        *flag = median.is_some_and(|m| m.abs() > params.max_deviation_rad);
    }
    if params.drop_unconfirmed {
        // Judged against the cells that passed the angle test, all at once.
        let mut passed: Vec<Option<f64>> = vec![None; rows * cols];
        for (c, &f) in cells.iter().zip(&flags) {
            if !f && c.row < rows && c.col < cols {
                passed[c.row * cols + c.col] = Some(c.angle_rad);
            }
        }
        for (flag, c) in flags.iter_mut().zip(cells) {
            if *flag || c.row >= rows || c.col >= cols {
                continue;
            }
            let index = c.row * cols + c.col;
            let confirmed = crate::consistency::neighbour_median(
                &passed,
                rows,
                cols,
                index,
                params.min_neighbours,
                |_, _| 0.0,
            )
            .is_some();
            *flag = !confirmed;
        }
    }
    flags
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on() -> TrackParams {
        TrackParams {
            enabled: true,
            ..TrackParams::default()
        }
    }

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
        let flags = flag_cells(&cells, 6, 6, &on());
        let n = flags.iter().filter(|&&f| f).count();
        assert_eq!(n, 6, "{flags:?}");
        for (f, c) in flags.iter().zip(&cells) {
            assert_eq!(*f, c.row == c.col, "{c:?}");
        }
    }

    #[test]
    fn dark_ruts_are_found_and_striations_are_not() {
        // Bands ±20 % around 150 (period 40 px) with two 6 px ruts at 50 %.
        let (w, h) = (200, 120);
        let mut g: Vec<u8> = (0..w * h)
            .map(|i| {
                let y = (i / w) as f64;
                (150.0 + 30.0 * (y * std::f64::consts::TAU / 40.0).sin()) as u8
            })
            .collect();
        let p = TrackParams {
            enabled: true,
            ..TrackParams::for_size(w as u32, h as u32)
        };
        assert!(dark_mask(&g, w, h, &p).iter().all(|&m| m == 0));
        for y in 0..h {
            for x in [60usize, 120] {
                for k in x..x + 6 {
                    let v = &mut g[y * w + k];
                    *v = (f64::from(*v) * 0.5) as u8;
                }
            }
        }
        let m = dark_mask(&g, w, h, &p);
        for y in 0..h {
            assert_eq!(m[y * w + 62], 1, "row {y}");
            assert_eq!(m[y * w + 62 - 6 - p.dark_dilate_px], 0);
            assert_eq!(m[y * w + 30], 0);
        }
        let off = TrackParams {
            dark_ratio: 0.0,
            ..p
        };
        assert!(dark_mask(&g, w, h, &off).iter().all(|&m| m == 0));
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
        let flags = flag_cells(&cells, 6, 6, &on());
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
        let flags = flag_cells(&cells, 6, 6, &on());
        assert!(flags.iter().all(|&f| !f), "{flags:?}");
        let off = TrackParams::default();
        assert!(flag_cells(&grid(0.0, 60.0), 6, 6, &off).iter().all(|&f| !f));
        // Isolated cells are not judged by the angle test...
        let lone = vec![cell(0, 0, 0.0), cell(3, 3, 70.0)];
        let keep_lone = TrackParams {
            drop_unconfirmed: false,
            ..on()
        };
        assert!(flag_cells(&lone, 6, 6, &keep_lone).iter().all(|&f| !f));
        // ...and are dropped as unconfirmed.
        assert!(flag_cells(&lone, 6, 6, &on()).iter().all(|&f| f));
    }

    #[test]
    fn cells_left_without_confirming_neighbours_are_dropped() {
        // A full striation field keeps every cell, corners (3 neighbours)
        // included.
        let field = grid(2.0, 2.0);
        assert!(flag_cells(&field, 6, 6, &on()).iter().all(|&f| !f));
        // Two neighbouring cells along one near rut, agreeing with each
        // other, with every other cell around them empty (the pixel cue
        // took them): neither has three confirming neighbours.
        let pair = vec![cell(5, 2, 70.0), cell(5, 3, 68.0)];
        assert_eq!(flag_cells(&pair, 6, 6, &on()), vec![true, true]);
        // One track cell inside a striation field: only it goes, its
        // neighbours keep enough confirming ones (a corner cell next to it
        // would keep two and go too).
        let mut cells = field;
        cells[3 * 6 + 2].angle_rad = 60f64.to_radians();
        let flags = flag_cells(&cells, 6, 6, &on());
        for (f, c) in flags.iter().zip(&cells) {
            assert_eq!(*f, (c.row, c.col) == (3, 2), "{c:?}");
        }
        // On a 3 × 3 patch the same cell also leaves the patch's corners
        // with two confirming neighbours each.
        let patch: Vec<CellEstimate> = cells
            .iter()
            .filter(|c| (2..5).contains(&c.row) && (1..4).contains(&c.col))
            .cloned()
            .collect();
        let flags = flag_cells(&patch, 6, 6, &on());
        let dropped: Vec<(usize, usize)> = patch
            .iter()
            .zip(&flags)
            .filter(|(_, &f)| f)
            .map(|(c, _)| (c.row, c.col))
            .collect();
        assert_eq!(dropped, vec![(2, 1), (2, 3), (3, 2), (4, 1), (4, 3)]);
    }
}
