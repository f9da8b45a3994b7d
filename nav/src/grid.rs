//! The slope grid from the vision stage and its reduction to the
//! controller's 12 inputs: 4×4 block averages of the cells that have an
//! estimate, the far block row dropped, named `s_r{row}_c{col}`.
//!
//! Inputs: slopes in degrees, global frame, positive when the terrain rises
//! to the right; row 0 is the far (top) row. Does not evaluate anything.

use crate::{Controller, NavError, N_COLS, N_INPUTS, N_ROWS};

/// Slope grid from the vision stage. Row-major, row 0 = top (far) row,
/// col 0 = left. `None` = no estimate for that cell.
#[derive(Debug, Clone, PartialEq)]
pub struct SlopeGrid {
    /// Number of rows (multiple of 4).
    pub rows: usize,
    /// Number of columns (multiple of 4).
    pub cols: usize,
    /// `rows * cols` slopes in degrees, global frame, + = rises to the right.
    pub slopes_deg: Vec<Option<f64>>,
}

/// Name of input `index` (row-major): `s_r{row}_c{col}`.
pub fn input_name(index: usize) -> String {
    format!("s_r{}_c{}", index / N_COLS, index % N_COLS)
}

/// The input index of `s_r{row}_c{col}`, or None for any other name.
pub(crate) fn input_index(name: &str) -> Option<usize> {
    let rest = name.strip_prefix("s_r")?;
    let (r, c) = rest.split_once("_c")?;
    let r: usize = r.parse().ok()?;
    let c: usize = c.parse().ok()?;
    (r < N_ROWS && c < N_COLS && name == input_name(r * N_COLS + c)).then_some(r * N_COLS + c)
}

impl Controller {
    /// Reduces a grid to the 12 inputs: 4×4 block averages of the available
    /// cells (`None` if a block has none), top block row dropped, row-major.
    /// Mirroring the grid (columns reversed, values negated) mirrors the
    /// inputs exactly.
    pub fn inputs_from_grid(&self, grid: &SlopeGrid) -> Result<[Option<f64>; N_INPUTS], NavError> {
        let SlopeGrid { rows, cols, .. } = *grid;
        if rows == 0
            || cols == 0
            || rows % 4 != 0
            || cols % 4 != 0
            || grid.slopes_deg.len() != rows * cols
        {
            return Err(NavError::GridShape {
                rows,
                cols,
                len: grid.slopes_deg.len(),
            });
        }
        for (k, s) in grid.slopes_deg.iter().enumerate() {
            if let Some(v) = s {
                if !v.is_finite() {
                    return Err(NavError::NonFiniteSlope {
                        row: k / cols,
                        col: k % cols,
                        value: *v,
                    });
                }
            }
        }
        let (bh, bw) = (rows / 4, cols / 4);
        let mut out = [None; N_INPUTS];
        for br in 1..4 {
            for bc in 0..4 {
                let mut sum = 0.0;
                let mut n = 0usize;
                // Each block row is summed in mirror pairs (outermost first,
                // then the middle cell of an odd width) so that the mirrored
                // grid gives exactly the negated mirrored inputs.
                for r in br * bh..(br + 1) * bh {
                    let row = &grid.slopes_deg[r * cols + bc * bw..r * cols + (bc + 1) * bw];
                    for k in 0..bw.div_ceil(2) {
                        let (a, b) = (row[k], row[bw - 1 - k]);
                        let pair = if k == bw - 1 - k { (a, None) } else { (a, b) };
                        match pair {
                            (Some(x), Some(y)) => {
                                sum += x + y;
                                n += 2;
                            }
                            (Some(x), None) | (None, Some(x)) => {
                                sum += x;
                                n += 1;
                            }
                            (None, None) => {}
                        }
                    }
                }
                out[(br - 1) * N_COLS + bc] = (n > 0).then(|| sum / n as f64);
            }
        }
        Ok(out)
    }
}
