//! Stage 5a: the grid of cells (paper Sec. IV-C: "the image is divided into
//! smaller subimages, and the Hough transform is applied separately to each").
//!
//! Input: image size and [`GridParams`]. Output: cell rectangles in pixel
//! indices (cell `c` spans columns `floor(c·W/cols) .. floor((c+1)·W/cols)`,
//! likewise rows) and the edge pixels bucketed per cell, row-major cells.
//! Images narrower than the grid have empty cells, which get no estimate.

use crate::canny::{EdgeMap, EdgePoint};

/// Smallest cell side, pixels, that callers should accept: in smaller
/// cells a line's angle rests on a handful of edge pixels.
pub const MIN_CELL_PX: usize = 8;

/// Parameters of the cell grid.
#[derive(Clone, Debug, PartialEq)]
pub struct GridParams {
    /// Rows of cells (the paper: 8).
    pub rows: usize,
    /// Columns of cells (the paper: 8).
    pub cols: usize,
}

impl Default for GridParams {
    fn default() -> Self {
        Self { rows: 8, cols: 8 }
    }
}

/// A cell's pixel range: columns `x0..x1`, rows `y0..y1` (exclusive ends).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellRect {
    /// First column.
    pub x0: usize,
    /// First row.
    pub y0: usize,
    /// One past the last column.
    pub x1: usize,
    /// One past the last row.
    pub y1: usize,
}

impl CellRect {
    /// Width, pixels.
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }
    /// Height, pixels.
    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }
}

/// The cell grid of one image size.
#[derive(Clone, Debug)]
pub struct CellLayout {
    xs: Vec<usize>,
    ys: Vec<usize>,
}

impl CellLayout {
    /// Layout of a `w` × `h` image; zero rows or columns are treated as one.
    pub fn new(w: usize, h: usize, params: &GridParams) -> Self {
        let (rows, cols) = (params.rows.max(1), params.cols.max(1));
        let xs = (0..=cols).map(|c| c * w / cols).collect();
        let ys = (0..=rows).map(|r| r * h / rows).collect();
        Self { xs, ys }
    }
    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.xs.len() - 1
    }
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.ys.len() - 1
    }
    /// Rectangle of cell `idx` (row-major).
    pub fn rect(&self, idx: usize) -> CellRect {
        let (r, c) = (idx / self.cols(), idx % self.cols());
        CellRect {
            x0: self.xs[c],
            x1: self.xs[c + 1],
            y0: self.ys[r],
            y1: self.ys[r + 1],
        }
    }
    /// The edge pixels of each cell, row-major cells, each list in row-major
    /// pixel order.
    pub fn bucket_edges(&self, edges: &EdgeMap) -> Vec<Vec<EdgePoint>> {
        let (rows, cols) = (self.rows(), self.cols());
        let mut out = vec![Vec::new(); rows * cols];
        let col_of = index_map(&self.xs, edges.width);
        let row_of = index_map(&self.ys, edges.height);
        for p in &edges.points {
            if let (Some(&c), Some(&r)) = (col_of.get(p.x as usize), row_of.get(p.y as usize)) {
                out[r * cols + c].push(*p);
            }
        }
        out
    }
}

/// For each pixel index, which interval of `bounds` it is in.
fn index_map(bounds: &[usize], n: usize) -> Vec<usize> {
    let mut m = vec![0; n];
    for k in 0..bounds.len() - 1 {
        for v in m.iter_mut().take(bounds[k + 1].min(n)).skip(bounds[k]) {
            *v = k;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_tile_the_image() {
        for (w, h) in [(640, 480), (7, 3), (1, 1), (0, 5), (100, 1)] {
            let l = CellLayout::new(w, h, &GridParams::default());
            let mut covered = vec![0u32; w * h];
            for i in 0..64 {
                let r = l.rect(i);
                for y in r.y0..r.y1 {
                    for x in r.x0..r.x1 {
                        covered[y * w + x] += 1;
                    }
                }
            }
            assert!(covered.iter().all(|&c| c == 1));
        }
    }
}
