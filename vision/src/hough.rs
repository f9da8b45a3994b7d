//! Stage 5b-6: the dominant line of one grid cell, by a Hough transform, and
//! its angle, centre and confidence (paper Sec. IV-C).
//!
//! Input: the cell's edge pixels (pixel indices and Sobel gradient, see
//! [`crate::canny`]) and the cell rectangle. Output: a [`LineFit`]: the image
//! line angle (radians, counter-clockwise from the image horizontal, in
//! (-π/2, π/2], positive when the line rises to the right; v points down),
//! the centre of the fitted line's segment inside the cell (full-image pixel
//! coordinates, pixel (i, j) centred at (i + 0.5, j + 0.5)), the inlier count
//! and a confidence.
//!
//! Two transforms find the initial line, selected by [`HoughMethod`]:
//!
//! * [`HoughMethod::Fast`]: the dyadic Fast Hough Transform (M. L. Brady,
//!   "A fast discrete approximation algorithm for the Radon transform", SIAM
//!   J. Comput. 27(1), 1998; also D. Nikolaev et al., "Hough transform:
//!   underestimated tool in the computer vision field", ECMS 2008), the
//!   integer-shift transform the paper cites as \[10\]. In each of four
//!   quadrants of line direction (two mostly-horizontal, two mostly-vertical,
//!   by flips and a transpose) it sums the binary edge image along every
//!   dyadic digital line from column 0 to column N-1 (N a power of two,
//!   ≥ `fht_min_size`, so the slope step `1/(N-1)` is ≤ 0.45° for N = 128) with
//!   `log2 N` passes of integer additions and index shifts, no trigonometry.
//!   An edge pixel enters only the quadrants its gradient direction allows
//!   (± `vote_window_rad`), and empty quadrants are skipped.
//! * [`HoughMethod::Accumulator`]: the conventional ρ-θ accumulator
//!   (ρ = x cos θ + y sin θ about the cell centre, 1 px ρ bins,
//!   `theta_step_rad` θ bins, fixed-point integer ρ). Each edge pixel votes
//!   only for θ within ± `vote_window_rad` of its gradient direction, which
//!   cuts the votes by an order of magnitude (41 instead of 360 at 0.5°, ±10°).
//!
//! Refinement (both methods): parabolic interpolation of the peak in both
//! parameters, then `refit_iterations` rounds of a total-least-squares line
//! fit on the inliers (edge pixels within `inlier_dist_px` of the line whose
//! gradient is within `vote_window_rad` of the line normal).
//!
//! Confidence: the product of three factors in [0, 1], each a piece of line
//! evidence:
//!
//! * support: the inlier count divided by the number of pixels of a
//!   full-length 8-connected edge line through the cell centre at the fitted
//!   angle (the chord length times max(|cos|, |sin|)), clamped to [0, 1]: 1
//!   means an edge that crosses the whole cell without gaps (the paper's
//!   measure);
//! * family: striations are a family of parallel edges, a tree trunk, a
//!   skyline or the edge of an object is one or two. The edge pixels whose
//!   gradient agrees with the line normal are binned by their offset from the
//!   line (bins of 2 × `inlier_dist_px`); bins holding at least
//!   `family_min_support` × the full-length pixel count, not adjacent to a
//!   fuller one, count as parallel lines, and the factor is
//!   min(1, lines / `family_lines`). `family_lines` ≤ 1 turns it off;
//! * coherence: the share of the cell's edge pixels whose gradient agrees
//!   with the line normal, divided by `coherence_full` and clamped to 1
//!   (branches, rocks and clutter have edges in every direction; oriented
//!   texture is coherent, as in the orientation-coherence measure of M. Kass,
//!   A. Witkin, "Analyzing oriented patterns", CVGIP 37, 1987).
//!   `coherence_full` ≤ 0 turns it off.
//!
//! Does not: report more than one line per cell, or tell snow tracks from
//! striations (both are families of parallel edges).

use crate::canny::EdgePoint;
use crate::grid::CellRect;
use std::f64::consts::{FRAC_PI_2, PI};

/// Which Hough transform finds the initial line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HoughMethod {
    /// Dyadic Fast Hough Transform (integer additions and shifts).
    Fast,
    /// Conventional ρ-θ accumulator.
    Accumulator,
}

/// Parameters of the per-cell line finder.
#[derive(Clone, Debug, PartialEq)]
pub struct HoughParams {
    /// Which transform to use.
    pub method: HoughMethod,
    /// θ bin width of the accumulator, radians (default 0.5°).
    pub theta_step_rad: f64,
    /// Minimum FHT size N (a power of two, rounded up); the slope resolution
    /// near the axes is atan(1/(N-1)): 0.45° for 128.
    pub fht_min_size: usize,
    /// Cells needing a larger FHT than this (or than 8192) use the
    /// accumulator (memory bound).
    pub fht_max_size: usize,
    /// Half-width of the voting window about each pixel's gradient direction,
    /// radians; also the gradient-consistency tolerance of the inliers.
    pub vote_window_rad: f64,
    /// Inlier distance from the line, pixels.
    pub inlier_dist_px: f64,
    /// Least-squares refit rounds (at least one is done).
    pub refit_iterations: usize,
    /// Cells with fewer edge pixels, or fewer final inliers, get no line.
    pub min_edge_pixels: usize,
    /// Parallel lines for a full family factor of the confidence (see the
    /// module doc); 0 or 1 disables the factor.
    pub family_lines: usize,
    /// A parallel line needs at least this fraction of a full-length line's
    /// pixels.
    pub family_min_support: f64,
    /// Share of orientation-consistent edge pixels for a full coherence
    /// factor; 0 disables the factor.
    pub coherence_full: f64,
}

impl HoughParams {
    /// Defaults for a `width`-pixel-wide image; the inlier distance grows with
    /// the width (edges of a more strongly blurred image wander more).
    pub fn for_size(width: u32, _height: u32) -> Self {
        Self {
            method: HoughMethod::Fast,
            theta_step_rad: 0.5f64.to_radians(),
            fht_min_size: 128,
            fht_max_size: 2048,
            vote_window_rad: 10f64.to_radians(),
            inlier_dist_px: (1.5 * width as f64 / 640.0).max(1.5),
            refit_iterations: 3,
            min_edge_pixels: 10,
            family_lines: 3,
            family_min_support: 0.25,
            coherence_full: 0.6,
        }
    }
}

impl Default for HoughParams {
    fn default() -> Self {
        Self::for_size(640, 480)
    }
}

/// The line found in one cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineFit {
    /// Image line angle, radians, in (-π/2, π/2], positive rising to the right.
    pub angle_rad: f64,
    /// Centre of the line's segment inside the cell, full-image u, pixels.
    pub u_px: f64,
    /// Centre of the line's segment inside the cell, full-image v, pixels.
    pub v_px: f64,
    /// Edge pixels supporting the line.
    pub inliers: usize,
    /// See the module doc, in [0, 1].
    pub confidence: f64,
}

/// An initial line in cell-local continuous coordinates: a point and a unit
/// direction, y down.
#[derive(Clone, Copy, Debug)]
struct Line {
    px: f64,
    py: f64,
    dx: f64,
    dy: f64,
}

/// A reusable per-cell line finder (keeps its scratch buffers between cells).
#[derive(Debug)]
pub struct LineFinder {
    params: HoughParams,
    acc: Vec<u16>,
    cos_fx: Vec<i32>,
    sin_fx: Vec<i32>,
    fht_bufs: FhtBuffers,
    quad: [Vec<(u32, u32)>; 4],
    local: Vec<Local>,
}

/// An edge pixel in cell-local indices with its gradient orientation.
#[derive(Clone, Copy, Debug)]
struct Local {
    x: i32,
    y: i32,
    gx: f64,
    gy: f64,
    /// Gradient direction modulo π, in [0, π).
    theta: f64,
}

const FX_SHIFT: u32 = 12;
/// Largest FHT size whatever the parameters (memory is N × (N + cell height)).
const FHT_HARD_MAX: usize = 1 << 13;

impl LineFinder {
    /// A finder with `params`.
    pub fn new(params: &HoughParams) -> Self {
        let n_theta = n_theta(params.theta_step_rad);
        let scale = (1u32 << FX_SHIFT) as f64;
        let cos_fx = (0..n_theta)
            .map(|k| ((k as f64 * PI / n_theta as f64).cos() * scale).round() as i32)
            .collect();
        let sin_fx = (0..n_theta)
            .map(|k| ((k as f64 * PI / n_theta as f64).sin() * scale).round() as i32)
            .collect();
        Self {
            params: params.clone(),
            acc: Vec::new(),
            cos_fx,
            sin_fx,
            fht_bufs: FhtBuffers::default(),
            quad: Default::default(),
            local: Vec::new(),
        }
    }

    /// The dominant line of the cell `rect` from its edge pixels `points`
    /// (full-image indices; points outside `rect` are ignored), or `None`.
    pub fn find(&mut self, points: &[EdgePoint], rect: &CellRect) -> Option<LineFit> {
        let (cw, ch) = (rect.width(), rect.height());
        if cw == 0 || ch == 0 || points.len() < self.params.min_edge_pixels.max(2) {
            return None;
        }
        self.local.clear();
        for p in points {
            let (x, y) = (p.x as usize, p.y as usize);
            if x < rect.x0 || x >= rect.x1 || y < rect.y0 || y >= rect.y1 {
                continue;
            }
            let (gx, gy) = (p.gx as f64, p.gy as f64);
            if (gx * gx + gy * gy).is_nan() || gx * gx + gy * gy <= 0.0 {
                continue;
            }
            // Gradient direction modulo π, in [0, π) (no fmod: it is slow).
            let mut theta = gy.atan2(gx);
            if theta < 0.0 {
                theta += PI;
            }
            if theta >= PI {
                theta -= PI;
            }
            self.local.push(Local {
                x: (x - rect.x0) as i32,
                y: (y - rect.y0) as i32,
                gx,
                gy,
                theta,
            });
        }
        if self.local.len() < self.params.min_edge_pixels.max(2) {
            return None;
        }
        let fht_n = cw
            .max(ch)
            .max(self.params.fht_min_size.max(2))
            .checked_next_power_of_two();
        let fht_n = fht_n.filter(|&n| n <= self.params.fht_max_size.min(FHT_HARD_MAX));
        let line = match (self.params.method, fht_n) {
            (HoughMethod::Fast, Some(n)) => self.fht_line(cw, ch, n),
            _ => self.accumulator_line(cw, ch),
        }?;
        self.refine(line, rect)
    }

    /// Conventional ρ-θ accumulator with gradient-restricted voting.
    fn accumulator_line(&mut self, cw: usize, ch: usize) -> Option<Line> {
        let n_t = self.cos_fx.len();
        let dtheta = PI / n_t as f64;
        let r_max = ((cw * cw + ch * ch) as f64).sqrt() * 0.5 + 2.0;
        let r_max = r_max.ceil() as i64;
        let n_rho = (2 * r_max + 1) as usize;
        self.acc.clear();
        self.acc.resize(n_t * n_rho, 0);
        let win = (self.params.vote_window_rad / dtheta).ceil().max(0.0) as i64;
        let win = win.min(n_t as i64 / 2);
        // ρ in half pixels, fixed point: (2x + 1 - cw) cos + (2y + 1 - ch) sin.
        let offset = (2 * r_max + 1) << FX_SHIFT;
        let shift = FX_SHIFT + 1;
        for p in &self.local {
            let x2 = (2 * p.x + 1 - cw as i32) as i64;
            let y2 = (2 * p.y + 1 - ch as i32) as i64;
            let k0 = (p.theta / dtheta).round() as i64;
            let (lo, hi) = (k0 - win, k0 + win);
            let mut vote = |ka: usize, kb: usize| {
                for k in ka..kb {
                    let rho = x2 * self.cos_fx[k] as i64 + y2 * self.sin_fx[k] as i64;
                    let bin = ((rho + offset) >> shift) as usize;
                    let cell = &mut self.acc[k * n_rho + bin.min(n_rho - 1)];
                    *cell = cell.saturating_add(1);
                }
            };
            // The window split into at most three contiguous index ranges.
            let n = n_t as i64;
            if lo < 0 {
                vote((lo + n) as usize, n_t);
            }
            vote(lo.max(0) as usize, (hi + 1).min(n) as usize);
            if hi >= n {
                vote(0, (hi + 1 - n) as usize);
            }
        }
        // Peak (first maximum).
        let best = self.acc.iter().copied().max().unwrap_or(0);
        if best == 0 {
            return None;
        }
        let best_i = self.acc.iter().position(|&v| v == best).unwrap_or(0);
        let (k, r) = (best_i / n_rho, best_i % n_rho);
        let at = |kk: i64, rr: i64| -> f64 {
            // θ wraps with ρ negated.
            let (kk, rr) = if kk < 0 {
                (kk + n_t as i64, n_rho as i64 - 1 - rr)
            } else if kk >= n_t as i64 {
                (kk - n_t as i64, n_rho as i64 - 1 - rr)
            } else {
                (kk, rr)
            };
            if rr < 0 || rr >= n_rho as i64 {
                return 0.0;
            }
            self.acc[kk as usize * n_rho + rr as usize] as f64
        };
        let (ki, ri) = (k as i64, r as i64);
        let b = best as f64;
        let dk = parabolic(at(ki - 1, ri), b, at(ki + 1, ri));
        let dr = parabolic(at(ki, ri - 1), b, at(ki, ri + 1));
        let theta = (k as f64 + dk) * dtheta;
        let rho = r as f64 + dr - r_max as f64;
        let (c, s) = (theta.cos(), theta.sin());
        Some(Line {
            px: cw as f64 * 0.5 + rho * c,
            py: ch as f64 * 0.5 + rho * s,
            dx: -s,
            dy: c,
        })
    }

    /// Dyadic Fast Hough Transform over the four direction quadrants.
    fn fht_line(&mut self, cw: usize, ch: usize, n: usize) -> Option<Line> {
        for q in &mut self.quad {
            q.clear();
        }
        // Line direction (perpendicular to the gradient) in degrees, y down,
        // in [0, 180). Quadrant ranges: 0: [0, 45], 2: [45, 90], 3: [90, 135],
        // 1: [135, 180], each widened by the vote window.
        let margin = self.params.vote_window_rad.to_degrees().clamp(0.0, 45.0);
        let ranges = [(0.0, 45.0), (135.0, 180.0), (45.0, 90.0), (90.0, 135.0)];
        for p in &self.local {
            let mut beta = p.theta.to_degrees() + 90.0;
            if beta >= 180.0 {
                beta -= 180.0;
            }
            for (qi, &(a, b)) in ranges.iter().enumerate() {
                let inside = circ_dist(beta, (a + b) * 0.5) <= (b - a) * 0.5 + margin;
                if inside {
                    let (x, y) = (p.x as u32, p.y as u32);
                    let qp = match qi {
                        0 => (x, y),
                        1 => (x, ch as u32 - 1 - y),
                        2 => (y, x),
                        _ => (y, cw as u32 - 1 - x),
                    };
                    self.quad[qi].push(qp);
                }
            }
        }
        let mut best: Option<(u32, usize, f64, f64)> = None; // votes, quadrant, y0, s
        for qi in 0..4 {
            if self.quad[qi].len() < 2 {
                continue;
            }
            let (qw, qh) = if qi < 2 { (cw, ch) } else { (ch, cw) };
            let pts = std::mem::take(&mut self.quad[qi]);
            let r = fht(&pts, qw, qh, n, &mut self.fht_bufs);
            self.quad[qi] = pts;
            if let Some((v, y0, s)) = r {
                if best.is_none_or(|b| v > b.0) {
                    best = Some((v, qi, y0, s));
                }
            }
        }
        let (_, qi, y0, s) = best?;
        // Line in quadrant coordinates through pixel centres (0.5, y0 + 0.5)
        // and (n - 0.5, y0 + s + 0.5).
        let (qx0, qy0) = (0.5, y0 + 0.5);
        let (qdx, qdy) = ((n - 1) as f64, s);
        let (cwf, chf) = (cw as f64, ch as f64);
        let (px, py, dx, dy) = match qi {
            0 => (qx0, qy0, qdx, qdy),
            1 => (qx0, chf - qy0, qdx, -qdy),
            2 => (qy0, qx0, qdy, qdx),
            _ => (cwf - qy0, qx0, -qdy, qdx),
        };
        let norm = (dx * dx + dy * dy).sqrt();
        Some(Line {
            px,
            py,
            dx: dx / norm,
            dy: dy / norm,
        })
    }

    /// Least-squares refit on the inliers, angle, centre and confidence.
    fn refine(&self, mut line: Line, rect: &CellRect) -> Option<LineFit> {
        let tol = self.params.inlier_dist_px.max(0.5);
        let sin_win = self.params.vote_window_rad.clamp(0.0, FRAC_PI_2).sin();
        let select = |l: &Line, out: &mut Vec<(f64, f64)>| {
            out.clear();
            let (nx, ny) = (-l.dy, l.dx);
            for p in &self.local {
                let (x, y) = (p.x as f64 + 0.5, p.y as f64 + 0.5);
                let dist = (x - l.px) * nx + (y - l.py) * ny;
                if dist.abs() > tol {
                    continue;
                }
                // Gradient nearly parallel to the normal: its component
                // along the line is small.
                let g = (p.gx * p.gx + p.gy * p.gy).sqrt();
                if (p.gx * l.dx + p.gy * l.dy).abs() <= sin_win * g {
                    out.push((x, y));
                }
            }
        };
        let mut inl = Vec::with_capacity(self.local.len());
        for _ in 0..self.params.refit_iterations.max(1) {
            select(&line, &mut inl);
            if inl.len() < 2 {
                return None;
            }
            line = tls_fit(&inl)?;
        }
        select(&line, &mut inl);
        if inl.len() < self.params.min_edge_pixels.max(2) {
            return None;
        }
        let (cw, ch) = (rect.width() as f64, rect.height() as f64);
        let mut angle = (-line.dy).atan2(line.dx);
        if angle > FRAC_PI_2 {
            angle -= PI;
        } else if angle <= -FRAC_PI_2 {
            angle += PI;
        }
        // Centre of the segment of the line inside the cell.
        let (cx, cy) = match clip(&line, cw, ch) {
            Some((t0, t1)) => {
                let t = 0.5 * (t0 + t1);
                (line.px + t * line.dx, line.py + t * line.dy)
            }
            None => (line.px, line.py),
        };
        let (adx, ady) = (line.dx.abs(), line.dy.abs());
        let chord_x = if adx > 1e-12 { cw / adx } else { f64::INFINITY };
        let chord_y = if ady > 1e-12 { ch / ady } else { f64::INFINITY };
        let expected = (chord_x.min(chord_y) * adx.max(ady)).max(1.0);
        let support = (inl.len() as f64 / expected).clamp(0.0, 1.0);
        let (family, coherence) = self.family_and_coherence(&line, tol, sin_win, expected, cw, ch);
        let confidence = (support * family * coherence).clamp(0.0, 1.0);
        Some(LineFit {
            angle_rad: angle,
            u_px: rect.x0 as f64 + cx,
            v_px: rect.y0 as f64 + cy,
            inliers: inl.len(),
            confidence,
        })
    }
}

impl LineFinder {
    /// The family and coherence factors of the confidence (module doc).
    fn family_and_coherence(
        &self,
        line: &Line,
        tol: f64,
        sin_win: f64,
        expected: f64,
        cw: f64,
        ch: f64,
    ) -> (f64, f64) {
        let (nx, ny) = (-line.dy, line.dx);
        let half = 0.5 * cw.hypot(ch) + 1.0;
        let bin_w = 2.0 * tol;
        let n_bins = ((2.0 * half / bin_w).ceil() as usize).clamp(1, 4096);
        let mut bins = vec![0u32; n_bins];
        let mut consistent = 0usize;
        // Offsets are measured from the cell centre along the normal.
        let (ccx, ccy) = (0.5 * cw, 0.5 * ch);
        let off0 = (ccx - line.px) * nx + (ccy - line.py) * ny;
        for p in &self.local {
            let g = (p.gx * p.gx + p.gy * p.gy).sqrt();
            if (p.gx * line.dx + p.gy * line.dy).abs() > sin_win * g {
                continue;
            }
            consistent += 1;
            let (x, y) = (p.x as f64 + 0.5, p.y as f64 + 0.5);
            let d = (x - line.px) * nx + (y - line.py) * ny - off0 + half;
            let b = ((d / bin_w) as usize).min(n_bins - 1);
            bins[b] += 1;
        }
        let coherence = if self.params.coherence_full > 0.0 && !self.local.is_empty() {
            (consistent as f64 / self.local.len() as f64 / self.params.coherence_full).min(1.0)
        } else {
            1.0
        };
        let family = if self.params.family_lines > 1 {
            let need = (self.params.family_min_support * expected).max(2.0);
            let mut lines = 0usize;
            for (i, &c) in bins.iter().enumerate() {
                let left = if i > 0 { bins[i - 1] } else { 0 };
                let right = bins.get(i + 1).copied().unwrap_or(0);
                // A local maximum (ties go to the left bin).
                if c as f64 >= need && c > left && c >= right {
                    lines += 1;
                }
            }
            (lines as f64 / self.params.family_lines as f64).min(1.0)
        } else {
            1.0
        };
        (family, coherence)
    }
}

fn n_theta(step_rad: f64) -> usize {
    let step = if step_rad.is_finite() && step_rad > 1e-4 {
        step_rad
    } else {
        0.5f64.to_radians()
    };
    ((PI / step).ceil() as usize).clamp(4, 36_000)
}

/// Distance between two angles in degrees modulo 180.
fn circ_dist(a: f64, b: f64) -> f64 {
    // Both in [0, 180]: |a - b| ≤ 180.
    let d = (a - b).abs();
    d.min(180.0 - d).max(0.0)
}

/// Offset of the vertex of the parabola through (-1, a), (0, b), (1, c), in
/// [-0.5, 0.5]; 0 if `b` is not a strict maximum.
fn parabolic(a: f64, b: f64, c: f64) -> f64 {
    let den = a - 2.0 * b + c;
    if den < 0.0 {
        (0.5 * (a - c) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

/// Total-least-squares line through points.
fn tls_fit(pts: &[(f64, f64)]) -> Option<Line> {
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x, b + y));
    let (mx, my) = (mx / n, my / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for &(x, y) in pts {
        let (dx, dy) = (x - mx, y - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if sxx + syy <= 0.0 {
        return None;
    }
    let phi = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some(Line {
        px: mx,
        py: my,
        dx: phi.cos(),
        dy: phi.sin(),
    })
}

/// Parameter range of the line inside [0, w] × [0, h] (Liang-Barsky).
fn clip(l: &Line, w: f64, h: f64) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for (p, d, lo, hi) in [(l.px, l.dx, 0.0, w), (l.py, l.dy, 0.0, h)] {
        if d.abs() < 1e-12 {
            if p < lo || p > hi {
                return None;
            }
        } else {
            let (a, b) = ((lo - p) / d, (hi - p) / d);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

/// Vote counter of the FHT: `u8` when no line can hold more than 255 pixels
/// (N ≤ 128; twice the SIMD lanes), else `u16`.
trait Count: Copy + Default + Ord {
    fn inc(self) -> Self;
    fn add(self, o: Self) -> Self;
    fn get(self) -> u32;
}
/// The same wrapping counter for each unsigned accumulator width.
macro_rules! impl_count {
    ($($t:ty),*) => {$(
        impl Count for $t {
            fn inc(self) -> Self {
                self.wrapping_add(1)
            }
            fn add(self, o: Self) -> Self {
                self.wrapping_add(o)
            }
            fn get(self) -> u32 {
                u32::from(self)
            }
        }
    )*};
}
impl_count!(u8, u16);

/// Scratch buffers of the FHT.
#[derive(Debug, Default)]
struct FhtBuffers {
    a8: Vec<u8>,
    b8: Vec<u8>,
    a16: Vec<u16>,
    b16: Vec<u16>,
}

/// Dyadic FHT of the binary image given by `pts` (x < qw, y < qh) padded to
/// `n` columns. Returns the best line as (votes, y0, s) with sub-bin offsets:
/// the digital line from pixel (0, y0) to pixel (n - 1, y0 + s).
fn fht(
    pts: &[(u32, u32)],
    qw: usize,
    qh: usize,
    n: usize,
    bufs: &mut FhtBuffers,
) -> Option<(u32, f64, f64)> {
    if n <= 128 {
        fht_typed::<u8>(pts, qw, qh, n, &mut bufs.a8, &mut bufs.b8)
    } else {
        fht_typed::<u16>(pts, qw, qh, n, &mut bufs.a16, &mut bufs.b16)
    }
}

fn fht_typed<T: Count>(
    pts: &[(u32, u32)],
    qw: usize,
    qh: usize,
    n: usize,
    a: &mut Vec<T>,
    b: &mut Vec<T>,
) -> Option<(u32, f64, f64)> {
    debug_assert!(n.is_power_of_two() && qw <= n);
    // Rows: line start y0 in [-qw, qh), stored at index y0 + qw. A line
    // starting higher rises less than qw over the qw content columns, so it
    // misses the content; the recursion only reads rows at or below a line's
    // start, so those rows are never needed.
    let top = qw;
    let hp = qh + top;
    // Only the first qw columns of level 0 are ever read, and every level
    // writes all of `dst`, so `b` needs no clearing.
    for v in [&mut *a, &mut *b] {
        if v.len() < n * hp {
            v.resize(n * hp, T::default());
        }
    }
    let (a, b) = (&mut a[..n * hp], &mut b[..n * hp]);
    a[..qw * hp].fill(T::default());
    // Level 0: strip width 1, column-major: a[x * hp + y + top].
    for &(x, y) in pts {
        let i = x as usize * hp + y as usize + top;
        a[i] = a[i].inc();
    }
    // Columns at or beyond `filled` are all zero at the current level.
    let mut filled = qw;
    let mut w = 2;
    let (mut src, mut dst) = (a, b);
    while w <= n {
        let half = w / 2;
        for j in 0..n / w {
            let base = j * w;
            if base >= filled {
                // Both halves zero.
                dst[base * hp..(base + w) * hp].fill(T::default());
                continue;
            }
            let right_zero = base + half >= filled;
            for s in 0..w {
                let (sa, sb) = (s / 2, s - s / 2);
                let out = &mut dst[(base + s) * hp..(base + s + 1) * hp];
                let left = &src[(base + sa) * hp..(base + sa + 1) * hp];
                out.copy_from_slice(left);
                if !right_zero {
                    let right = &src[(base + half + sa) * hp + sb..(base + half + sa + 1) * hp];
                    for (o, &r) in out.iter_mut().zip(right) {
                        *o = o.add(r);
                    }
                }
            }
        }
        filled = filled.div_ceil(w) * w;
        std::mem::swap(&mut src, &mut dst);
        w *= 2;
    }
    // After the swaps `src` holds the final level: src[s * hp + y].
    // Maximum first (vectorises), then its first position.
    let best = src.iter().copied().max().unwrap_or_default();
    if best.get() == 0 {
        return None;
    }
    let bi = src.iter().position(|&v| v == best).unwrap_or(0);
    let (s, y) = (bi / hp, bi % hp);
    let at = |ss: i64, yy: i64| -> f64 {
        if ss < 0 || ss >= n as i64 || yy < 0 || yy >= hp as i64 {
            0.0
        } else {
            src[ss as usize * hp + yy as usize].get() as f64
        }
    };
    let bv = best.get() as f64;
    let ds = parabolic(at(s as i64 - 1, y as i64), bv, at(s as i64 + 1, y as i64));
    let dy = parabolic(at(s as i64, y as i64 - 1), bv, at(s as i64, y as i64 + 1));
    Some((best.get(), y as f64 + dy - top as f64, s as f64 + ds))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Edge pixels of a digital line at `angle_deg` through the cell centre
    /// plus scattered noise pixels.
    fn cell_points(angle_deg: f64, w: usize, h: usize, noise: usize) -> Vec<EdgePoint> {
        let a = angle_deg.to_radians();
        let (dx, dy) = (a.cos(), -a.sin());
        let (gx, gy) = (-dy as f32, dx as f32); // normal
        let mut pts = Vec::new();
        let (cx, cy) = (w as f64 / 2.0 + 0.3, h as f64 / 2.0 - 0.2);
        let steps = 4 * (w + h);
        let mut seen = std::collections::BTreeSet::new();
        for i in 0..=steps {
            let t = (i as f64 / steps as f64 - 0.5) * 2.0 * (w + h) as f64;
            let (x, y) = (cx + t * dx, cy + t * dy);
            if x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h {
                seen.insert((y as u32, x as u32));
            }
        }
        for (y, x) in seen {
            pts.push(EdgePoint { x, y, gx, gy });
        }
        let mut st = 99u64;
        for _ in 0..noise {
            st = st
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = ((st >> 33) % w as u64) as u32;
            let y = ((st >> 13) % h as u64) as u32;
            pts.push(EdgePoint { x, y, gx, gy });
        }
        pts
    }

    #[test]
    fn both_methods_recover_angles_across_the_circle() {
        let (w, h) = (80, 60);
        let rect = CellRect {
            x0: 0,
            y0: 0,
            x1: w,
            y1: h,
        };
        for method in [HoughMethod::Fast, HoughMethod::Accumulator] {
            // One line: the support alone (a single edge is no family).
            let mut f = LineFinder::new(&HoughParams {
                method,
                family_lines: 0,
                coherence_full: 0.0,
                ..Default::default()
            });
            let mut a = -89.0;
            while a <= 90.0 {
                let pts = cell_points(a, w, h, 30);
                let fit = f
                    .find(&pts, &rect)
                    .unwrap_or_else(|| panic!("{method:?} {a}: no line"));
                let mut err = (fit.angle_rad.to_degrees() - a).abs();
                err = err.min(180.0 - err);
                assert!(
                    err < 0.3,
                    "{method:?} angle {a}: got {}",
                    fit.angle_rad.to_degrees()
                );
                assert!(
                    fit.confidence > 0.8,
                    "{method:?} {a}: conf {}",
                    fit.confidence
                );
                // The centre lies on the true line near the cell centre.
                let (nx, ny) = (a.to_radians().sin(), a.to_radians().cos());
                let d = (fit.u_px - (w as f64 / 2.0 + 0.3)) * nx
                    + (fit.v_px - (h as f64 / 2.0 - 0.2)) * ny;
                assert!(d.abs() < 1.0, "{method:?} {a}: centre off line by {d}");
                a += 7.3;
            }
        }
    }

    /// Edge pixels of `n` parallel digital lines at `angle_deg`, `gap_px`
    /// apart, centred on the cell centre.
    fn family_points(angle_deg: f64, w: usize, h: usize, n: usize, gap_px: f64) -> Vec<EdgePoint> {
        let a = angle_deg.to_radians();
        let (dx, dy) = (a.cos(), -a.sin());
        let (nx, ny) = (-dy, dx);
        let mut seen = std::collections::BTreeSet::new();
        for k in 0..n {
            let off = (k as f64 - (n as f64 - 1.0) / 2.0) * gap_px;
            let (cx, cy) = (w as f64 / 2.0 + off * nx, h as f64 / 2.0 + off * ny);
            let steps = 4 * (w + h);
            for i in 0..=steps {
                let t = (i as f64 / steps as f64 - 0.5) * 2.0 * (w + h) as f64;
                let (x, y) = (cx + t * dx, cy + t * dy);
                if x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h {
                    seen.insert((y as u32, x as u32));
                }
            }
        }
        seen.into_iter()
            .map(|(y, x)| EdgePoint {
                x,
                y,
                gx: nx as f32,
                gy: ny as f32,
            })
            .collect()
    }

    #[test]
    fn a_family_of_parallel_edges_outscores_a_single_edge() {
        let (w, h) = (80, 60);
        let rect = CellRect {
            x0: 0,
            y0: 0,
            x1: w,
            y1: h,
        };
        let mut f = LineFinder::new(&HoughParams::default());
        for a in [-30.0, 0.0, 12.0, 45.0] {
            let single = f
                .find(&family_points(a, w, h, 1, 0.0), &rect)
                .expect("line");
            let pair = f
                .find(&family_points(a, w, h, 2, 9.0), &rect)
                .expect("line");
            let family = f
                .find(&family_points(a, w, h, 4, 9.0), &rect)
                .expect("line");
            assert!(
                single.confidence < 0.4 && pair.confidence < 0.7 && family.confidence > 0.9,
                "{a}: single {:.2}, pair {:.2}, family {:.2}",
                single.confidence,
                pair.confidence,
                family.confidence
            );
            // Clutter in every direction lowers the confidence too.
            let mut cluttered = family_points(a, w, h, 4, 9.0);
            let n = cluttered.len();
            let mut st = 7u64;
            for _ in 0..2 * n {
                st = st
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let ang = (st >> 40) as f32 / (1u64 << 24) as f32 * std::f32::consts::PI;
                cluttered.push(EdgePoint {
                    x: ((st >> 8) % w as u64) as u32,
                    y: ((st >> 24) % h as u64) as u32,
                    gx: ang.cos(),
                    gy: ang.sin(),
                });
            }
            let c = f.find(&cluttered, &rect).expect("line");
            assert!(
                c.confidence < 0.75 * family.confidence,
                "{a}: cluttered {:.2}",
                c.confidence
            );
        }
    }

    #[test]
    fn noise_alone_has_low_confidence_and_few_points_none() {
        let rect = CellRect {
            x0: 0,
            y0: 0,
            x1: 80,
            y1: 60,
        };
        let mut st = 7u64;
        let pts: Vec<EdgePoint> = (0..150)
            .map(|_| {
                st = st
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let a = ((st >> 40) % 360) as f32 * 0.01745;
                EdgePoint {
                    x: ((st >> 33) % 80) as u32,
                    y: ((st >> 13) % 60) as u32,
                    gx: a.cos(),
                    gy: a.sin(),
                }
            })
            .collect();
        for method in [HoughMethod::Fast, HoughMethod::Accumulator] {
            let mut f = LineFinder::new(&HoughParams {
                method,
                ..Default::default()
            });
            if let Some(fit) = f.find(&pts, &rect) {
                assert!(fit.confidence < 0.3, "{method:?}: {fit:?}");
            }
            assert!(f.find(&pts[..5], &rect).is_none());
        }
    }

    #[test]
    fn angle_convention_rising_right_is_positive() {
        // Pixels with v decreasing as u increases: rising to the right.
        let rect = CellRect {
            x0: 100,
            y0: 200,
            x1: 180,
            y1: 260,
        };
        let pts: Vec<EdgePoint> = (0..50)
            .map(|i| EdgePoint {
                x: 110 + i,
                y: 250 - i / 2,
                gx: 0.45,
                gy: 0.9,
            })
            .collect();
        let fit = LineFinder::new(&HoughParams::default())
            .find(&pts, &rect)
            .expect("line");
        assert!(
            (fit.angle_rad - 0.5f64.atan()).abs() < 0.02,
            "{}",
            fit.angle_rad
        );
        assert!(fit.u_px > 100.0 && fit.u_px < 180.0 && fit.v_px > 200.0 && fit.v_px < 260.0);
    }
}
