//! Exact ray cast against the triangulated heightfield with hierarchical
//! empty-space skipping (a min/max-height pyramid).
//!
//! Input: a ray `origin + t·dir` in the world frame (ENU metres, `dir` need
//! not be unit), `max_t` in units of `dir`. Output: the first hit `t`, point
//! and geometric (facet) normal, or `None` if the ray misses or leaves the
//! world rectangle `[0, size_x] × [0, size_y]` first.
//!
//! Algorithm: the stackless "maximum mipmap" traversal of Tevs, Ihrke and
//! Seidel, "Maximum Mipmaps for Fast, Accurate, and Scalable Dynamic Height
//! Field Rendering" (I3D 2008), with a branching factor of 2 per level (a quadtree) and a
//! min-height as well as a max-height per block. At level `k` a block covers
//! `2^k × 2^k` cells. For the block under the current ray position the ray's
//! lowest `z` over the block's extent (`min(z(t_enter), z(t_exit))`, the ray
//! is a line) is compared with the block's max height: above → skip the
//! whole block; flat block (`min == max`, e.g. level snow between hills) →
//! intersect the plane `z = h` directly, which is exact there; otherwise
//! descend. Within a level a 2D DDA steps from block to block; it climbs a
//! level after skipping a few blocks in a row when it leaves the parent
//! block (or, for a rising ray, anywhere). Traversal starts at level 6
//! (64 × 64 cells). Any start level and climbing rule give the same, exact
//! result; these only change the number of steps. A fast path first handles
//! the commonest camera ray exactly: one that starts above a flat start-level
//! block and meets its plane inside that block. At level 0 the cell's two triangles are
//! intersected exactly (ray/plane, then a barycentric test in the cell).
//! The cell triangulation is parry3d's default `HeightField` one under the
//! axis mapping of `sim::render`: each cell is split along its south-west →
//! north-east diagonal.
//!
//! Rays from one point (a camera centre) can share the origin's set-up:
//! [`World::ray_origin`](crate::World::ray_origin) computes the grid
//! coordinates and the fast path's start block once, and
//! [`World::raycast_from`](crate::World::raycast_from) casts from it with
//! exactly the same arithmetic as [`World::raycast`](crate::World::raycast).
//!
//! Coherent rays ([`World::raycast_coherent`], [`World::coherent_start`]):
//! a ray may start its traversal at a `t_min` below which it is known to be
//! above the terrain. For two rays from one origin above the terrain, `d`
//! and a lower neighbour `b` with `e = d − b`, take `w = μ d + e` with
//! `μ = −(d_h·e_h)/|d_h|²` (the horizontal part `w_h` as small as it gets;
//! `w_h = 0` when both rays lie in one vertical plane). If `w_z ≥ G |w_h|`,
//! `G` the steepest facet gradient of the world, then a point on or below
//! the surface stays on or below it when moved by `−λ w` (`λ ≥ 0`): the
//! height drops by `λ w_z`, the terrain by at most `G λ |w_h|`. Moving
//! `o + t d` by `−s w` with `s = t / (1 + μ)` lands on `o + s b`; so if `b`
//! stays above the terrain over the world for `s < s_b`, then `d` does for
//! `t < s_b (1 + μ)` (the voxel-space renderers' column coherence,
//! generalised to tilted columns). The hit is still found by the exact
//! traversal from there, so frames are unchanged.
//!
//! Deliberately not done: no SIMD or ray packets, no hits from below the
//! surface are filtered (a ray starting underground hits the underside).
//! The block walk's branches are kept (a branch-free x/y step measured 10 %
//! slower: it puts the step decision on the loop's dependency chain).

use crate::World;
use glam::DVec3;

/// Blocks per level step (each block has `BRANCH × BRANCH` children).
pub(crate) const BRANCH: usize = 2;

/// Pyramid level at which a traversal starts (blocks of 64 × 64 cells;
/// tuned on camera frames of the course by instruction counts).
const START_LEVEL: usize = 6;

/// Start level of a ray with a coherent bound ([`World::coherent_start`]):
/// it starts close to the surface, where big blocks only make it descend
/// (tuned on the course frame by instruction counts: levels 0-6 give 305,
/// 296, 299, 302, 306, 317 M instructions per frame with the world's
/// construction).
const COHERENT_START_LEVEL: usize = 1;

/// Consecutive skipped blocks needed before a ray may climb a level.
const CLIMB_AFTER: u32 = 4;

/// Block geometry of one level (level 0 = cells), in grid units.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LevelMeta {
    pub(crate) size: f64,
    pub(crate) inv_size: f64,
    pub(crate) nbx: isize,
    pub(crate) nby: isize,
}

/// Geometry of levels `0..=levels.len()` for `ncx × ncy` cells.
pub(crate) fn level_meta(levels: &[Level], ncx: usize, ncy: usize) -> Vec<LevelMeta> {
    let mut meta = vec![LevelMeta {
        size: 1.0,
        inv_size: 1.0,
        nbx: ncx as isize,
        nby: ncy as isize,
    }];
    for l in levels {
        meta.push(LevelMeta {
            size: l.block_cells,
            inv_size: 1.0 / l.block_cells,
            nbx: l.nbx as isize,
            nby: l.nby as isize,
        });
    }
    meta
}

/// One pyramid level: `min`/`max` vertex height over each block.
#[derive(Clone, Debug)]
pub(crate) struct Level {
    /// Block edge in cells (`BRANCH^k`).
    pub(crate) block_cells: f64,
    pub(crate) nbx: usize,
    pub(crate) nby: usize,
    /// `[min, max]` per block, row-major (`by * nbx + bx`).
    pub(crate) min_max: Vec<[f32; 2]>,
}

/// Builds levels 1.. from vertex heights (`nx × ny` vertices).
pub(crate) fn build_pyramid(heights: &[f32], nx: usize, ny: usize) -> Vec<Level> {
    let ncx = nx - 1;
    let ncy = ny - 1;
    let mut levels = Vec::new();
    // Level 1 from the vertices.
    let nbx = ncx.div_ceil(BRANCH);
    let nby = ncy.div_ceil(BRANCH);
    let mut mm = Vec::with_capacity(nbx * nby);
    for by in 0..nby {
        let y0 = by * BRANCH;
        let y1 = (y0 + BRANCH).min(ny - 1);
        for bx in 0..nbx {
            let x0 = bx * BRANCH;
            let x1 = (x0 + BRANCH).min(nx - 1);
            let mut lo = f32::INFINITY;
            let mut hi = f32::NEG_INFINITY;
            for iy in y0..=y1 {
                for &h in &heights[iy * nx + x0..=iy * nx + x1] {
                    lo = lo.min(h);
                    hi = hi.max(h);
                }
            }
            mm.push([lo, hi]);
        }
    }
    levels.push(Level {
        block_cells: BRANCH as f64,
        nbx,
        nby,
        min_max: mm,
    });
    while {
        let last = &levels[levels.len() - 1];
        last.nbx > 1 || last.nby > 1
    } {
        let prev = &levels[levels.len() - 1];
        let nbx = prev.nbx.div_ceil(BRANCH);
        let nby = prev.nby.div_ceil(BRANCH);
        let mut mm = Vec::with_capacity(nbx * nby);
        for by in 0..nby {
            for bx in 0..nbx {
                let mut lo = f32::INFINITY;
                let mut hi = f32::NEG_INFINITY;
                for cy in by * BRANCH..((by + 1) * BRANCH).min(prev.nby) {
                    for cx in bx * BRANCH..((bx + 1) * BRANCH).min(prev.nbx) {
                        let [l, h] = prev.min_max[cy * prev.nbx + cx];
                        lo = lo.min(l);
                        hi = hi.max(h);
                    }
                }
                mm.push([lo, hi]);
            }
        }
        let block_cells = prev.block_cells * BRANCH as f64;
        levels.push(Level {
            block_cells,
            nbx,
            nby,
            min_max: mm,
        });
    }
    levels
}

/// The steepest facet gradient of the triangulated surface, metres per
/// metre (cells split south-west → north-east, as `cell_hit`).
pub(crate) fn max_facet_gradient(heights: &[f32], nx: usize, ny: usize, cell_m: f64) -> f64 {
    let mut g2 = 0.0f64;
    for cy in 0..ny.saturating_sub(1) {
        let (south, north) = (
            &heights[cy * nx..(cy + 1) * nx],
            &heights[(cy + 1) * nx..(cy + 2) * nx],
        );
        for cx in 0..nx - 1 {
            let (h00, h10) = (f64::from(south[cx]), f64::from(south[cx + 1]));
            let (h01, h11) = (f64::from(north[cx]), f64::from(north[cx + 1]));
            for (a, b) in [(h11 - h01, h01 - h00), (h10 - h00, h11 - h10)] {
                g2 = g2.max(a * a + b * b);
            }
        }
    }
    g2.sqrt() / cell_m
}

/// Clips `[t0, t1]` to the slab `lo ≤ o + t·d ≤ hi` of one axis (`inv` =
/// `1/d`); `false` if the ray misses the slab. Plain comparisons (inputs
/// are finite) keep this cheap: it runs once per ray.
#[inline]
fn slab(o: f64, d: f64, inv: f64, lo: f64, hi: f64, t0: &mut f64, t1: &mut f64) -> bool {
    if d == 0.0 {
        return lo <= o && o <= hi;
    }
    let (mut ta, mut tb) = ((lo - o) * inv, (hi - o) * inv);
    if ta > tb {
        std::mem::swap(&mut ta, &mut tb);
    }
    if ta > *t0 {
        *t0 = ta;
    }
    if tb < *t1 {
        *t1 = tb;
    }
    true
}

/// A ray origin prepared for casting many rays (see [`World::ray_origin`]):
/// the origin in grid units and, when it lies above a flat start-level
/// block, that block for the fast path.
#[derive(Clone, Copy, Debug)]
pub struct RayOrigin {
    o: DVec3,
    finite: bool,
    flat_start: Option<FlatStart>,
    /// Over the world rectangle and strictly above the surface there (the
    /// condition for [`World::coherent_start`]).
    above_surface: bool,
}

/// The flat start-level block under a ray origin: plane height minus the
/// origin's height (metres) and the block's extent in grid units, cut to
/// the world.
#[derive(Clone, Copy, Debug)]
struct FlatStart {
    h_minus_oz: f64,
    x: [f64; 2],
    y: [f64; 2],
}

/// Result of the traversal in grid units.
pub(crate) struct GridHit {
    pub(crate) t: f64,
    /// Height gradient of the hit facet, metres per metre.
    pub(crate) grad: [f64; 2],
}

impl World {
    /// Intersects the two triangles of cell `(cx, cy)`; ray in grid units
    /// (`o`, `d` with x, y divided by the cell size). Returns the smallest
    /// `t` in `[0, max_t]` and the facet gradient in grid units.
    #[inline]
    pub(crate) fn cell_hit(
        &self,
        cx: usize,
        cy: usize,
        o: DVec3,
        d: DVec3,
        max_t: f64,
    ) -> Option<(f64, f64, f64)> {
        let nx = self.nx;
        let i00 = cy * nx + cx;
        // Two bounds checks (one per vertex row) instead of four.
        let (south, north) = (
            &self.heights[i00..i00 + 2],
            &self.heights[i00 + nx..i00 + nx + 2],
        );
        let (h00, h10) = (f64::from(south[0]), f64::from(south[1]));
        let (h01, h11) = (f64::from(north[0]), f64::from(north[1]));
        let lx = o.x - cx as f64;
        let ly = o.y - cy as f64;
        const EPS: f64 = 1e-9;
        let mut best: Option<(f64, f64, f64)> = None;
        // Triangle A (north-west of the diagonal, fy >= fx) and B (fx >= fy).
        for (a, b, upper) in [(h11 - h01, h01 - h00, true), (h10 - h00, h11 - h10, false)] {
            let den = d.z - a * d.x - b * d.y;
            if den == 0.0 {
                continue;
            }
            let t = (h00 + a * lx + b * ly - o.z) / den;
            if !(t >= 0.0 && t <= max_t) {
                continue;
            }
            if let Some((bt, _, _)) = best {
                if t >= bt {
                    continue;
                }
            }
            let fx = lx + d.x * t;
            let fy = ly + d.y * t;
            if !(-EPS..=1.0 + EPS).contains(&fx) || !(-EPS..=1.0 + EPS).contains(&fy) {
                continue;
            }
            let inside = if upper {
                fy - fx >= -EPS
            } else {
                fx - fy >= -EPS
            };
            if inside {
                best = Some((t, a, b));
            }
        }
        best
    }

    /// The origin-dependent part of [`World::traverse_from`], shared by every ray
    /// from one point (a camera centre casts a whole frame from one).
    pub(crate) fn ray_origin_impl(&self, origin: DVec3) -> RayOrigin {
        let inv_cell = self.inv_cell_m;
        let o = DVec3::new(origin.x * inv_cell, origin.y * inv_cell, origin.z);
        let mut flat_start = None;
        if origin.is_finite() && START_LEVEL >= 1 && START_LEVEL <= self.levels.len() {
            let m = self.meta[START_LEVEL];
            let (px, py) = (o.x * m.inv_size, o.y * m.inv_size);
            let [ncx, ncy] = self.grid_extent;
            if px >= 0.0 && py >= 0.0 && o.x <= ncx && o.y <= ncy {
                let (bx, by) = ((px as isize).min(m.nbx - 1), (py as isize).min(m.nby - 1));
                let [lo, hi] = self.levels[START_LEVEL - 1].min_max
                    [by as usize * m.nbx as usize + bx as usize];
                let h = f64::from(hi);
                if lo == hi && o.z >= h {
                    // The block, cut to the world (edge blocks may be partial).
                    let (x0, y0) = (bx as f64 * m.size, by as f64 * m.size);
                    let (x1, y1) = ((x0 + m.size).min(ncx), (y0 + m.size).min(ncy));
                    flat_start = Some(FlatStart {
                        h_minus_oz: h - o.z,
                        x: [x0, x1],
                        y: [y0, y1],
                    });
                }
            }
        }
        let above_surface = origin.is_finite()
            && self
                .height_m(origin.x, origin.y)
                .is_some_and(|h| origin.z > h);
        RayOrigin {
            o,
            finite: origin.is_finite(),
            flat_start,
            above_surface,
        }
    }

    /// See [`World::coherent_start`].
    #[inline]
    pub(crate) fn coherent_start_impl(
        &self,
        origin: &RayOrigin,
        dir: DVec3,
        below: DVec3,
        below_clear_t: f64,
    ) -> f64 {
        if !(origin.above_surface && below_clear_t > 0.0) {
            return 0.0;
        }
        let e = dir - below;
        let (dx, dy) = (dir.x, dir.y);
        let dh2 = dx * dx + dy * dy;
        // A vertical ray (or NaN): no bound.
        if dh2.is_nan() || dh2 <= 0.0 {
            return 0.0;
        }
        let mu = -(dx * e.x + dy * e.y) / dh2;
        if !(mu > -1.0 && mu < 1.0) {
            return 0.0;
        }
        let (wx, wy, wz) = (e.x + mu * dx, e.y + mu * dy, e.z + mu * dir.z);
        let g = self.coherence_gradient;
        if !(wz > 0.0 && wz * wz >= g * g * (wx * wx + wy * wy)) {
            return 0.0;
        }
        // A relative margin far above the rounding of the lines above.
        below_clear_t * (1.0 + mu) * (1.0 - 1e-9)
    }

    /// The hierarchical traversal from a prepared origin; returns `t` along
    /// the caller's `dir`.
    #[inline]
    pub(crate) fn traverse_from(
        &self,
        origin: &RayOrigin,
        dir: DVec3,
        max_t: f64,
    ) -> Option<GridHit> {
        self.traverse_after(origin, dir, || None, max_t).ok()
    }

    /// [`World::traverse_from`] with, for a coherent ray, the ray of the
    /// pixel below and its hit or clear `t` (`below`, see
    /// [`World::coherent_start`]; computed only past the fast path); on a
    /// miss, `Err(t)` with the ray over the world and above the surface for
    /// `[0, t]` (the exit from the world rectangle, at most `max_t`; 0 when
    /// that is not known).
    #[inline]
    pub(crate) fn traverse_after(
        &self,
        origin: &RayOrigin,
        dir: DVec3,
        below: impl FnOnce() -> Option<(DVec3, f64)>,
        max_t: f64,
    ) -> Result<GridHit, f64> {
        // `v - v` is 0 for finite `v` and NaN otherwise: one comparison
        // tests all three components (same verdict as `dir.is_finite()`).
        #[allow(clippy::eq_op)] // `v - v` is the point, see above.
        let dir_finite = (dir.x - dir.x) + (dir.y - dir.y) + (dir.z - dir.z) == 0.0;
        if !(origin.finite && dir_finite && max_t >= 0.0) || dir == DVec3::ZERO {
            return Err(0.0);
        }
        let inv_cell = self.inv_cell_m;
        let o = origin.o;
        let d = DVec3::new(dir.x * inv_cell, dir.y * inv_cell, dir.z);
        let inv_dz = if d.z != 0.0 { 1.0 / d.z } else { f64::INFINITY };
        // Fast path, exact: the ray starts above a flat block (level
        // START_LEVEL) and meets its plane inside that block. The block is
        // convex and its surface is the plane, so nothing can be hit earlier.
        // This is most rays that see the snow in front of the rover.
        if d.z < 0.0 {
            if let Some(f) = &origin.flat_start {
                let tp = f.h_minus_oz * inv_dz;
                let (qx, qy) = (o.x + d.x * tp, o.y + d.y * tp);
                if tp <= max_t && qx >= f.x[0] && qx <= f.x[1] && qy >= f.y[0] && qy <= f.y[1] {
                    return Ok(GridHit {
                        t: tp,
                        grad: [0.0, 0.0],
                    });
                }
            }
        }
        let t_min = match below() {
            Some((b, clear_t)) => self.coherent_start_impl(origin, dir, b, clear_t),
            None => 0.0,
        };
        // Only now, as the fast path needs neither (a division each).
        let inv_dx = if d.x != 0.0 { 1.0 / d.x } else { f64::INFINITY };
        let inv_dy = if d.y != 0.0 { 1.0 / d.y } else { f64::INFINITY };
        // Clip to the world box (z range with a small margin, see `z_clip_m`).
        let [zmin, zmax] = self.z_clip_m;
        let mut t0: f64 = t_min.max(0.0);
        let mut t1: f64 = max_t;
        let [ncx, ncy] = self.grid_extent;
        let in_xy = slab(o.x, d.x, inv_dx, 0.0, ncx, &mut t0, &mut t1)
            && slab(o.y, d.y, inv_dy, 0.0, ncy, &mut t0, &mut t1);
        // From an origin over the world, `t1` is now where the ray leaves
        // the rectangle (or `max_t`): a miss is clear up to there.
        let clear_t = if origin.above_surface && in_xy {
            t1
        } else {
            0.0
        };
        if !(in_xy && slab(o.z, d.z, inv_dz, zmin, zmax, &mut t0, &mut t1)) || t0 > t1 {
            return Err(clear_t);
        }
        // Level k: 0 = cells, k >= 1 = levels[k - 1]. Any start level gives
        // the same (exact) result; see START_LEVEL.
        let top_level = self.levels.len();
        let mut level = if t_min > 0.0 {
            COHERENT_START_LEVEL
        } else {
            START_LEVEL
        }
        .min(top_level);
        let mut t = t0;
        let (pos_x, pos_y) = (d.x > 0.0, d.y > 0.0);
        let (zero_x, zero_y) = (d.x == 0.0, d.y == 0.0);
        let (step_x, step_y): (isize, isize) =
            (if pos_x { 1 } else { -1 }, if pos_y { 1 } else { -1 });
        let rising = d.z > 0.0;
        let b = BRANCH as isize;
        'locate: loop {
            let m = self.meta[level];
            // Exit parameter of block column `bx` / row `by` at this level.
            let exit_x = |bx: isize| -> f64 {
                if zero_x {
                    f64::INFINITY
                } else {
                    ((bx + isize::from(pos_x)) as f64 * m.size - o.x) * inv_dx
                }
            };
            let exit_y = |by: isize| -> f64 {
                if zero_y {
                    f64::INFINITY
                } else {
                    ((by + isize::from(pos_y)) as f64 * m.size - o.y) * inv_dy
                }
            };
            let px = o.x + d.x * t;
            let py = o.y + d.y * t;
            // `as` truncates toward zero (and saturates); negatives clamp to 0 anyway.
            let mut bx = ((px * m.inv_size) as isize).min(m.nbx - 1).max(0);
            let mut by = ((py * m.inv_size) as isize).min(m.nby - 1).max(0);
            // Step over a boundary we are sitting on.
            let mut tx = exit_x(bx);
            if tx <= t {
                bx += step_x;
                if bx < 0 || bx >= m.nbx {
                    return Err(clear_t);
                }
                tx = exit_x(bx);
            }
            let mut ty = exit_y(by);
            if ty <= t {
                by += step_y;
                if by < 0 || by >= m.nby {
                    return Err(clear_t);
                }
                ty = exit_y(by);
            }
            let min_max: &[[f32; 2]] = if level == 0 {
                &[]
            } else {
                &self.levels[level - 1].min_max
            };
            // Blocks skipped in a row at this level: climbing right after a
            // descent mostly ping-pongs straight back down near the surface.
            let mut skipped = 0u32;
            // Ray height at `t`; after a skip it is the previous block's
            // exit height (same expression, same `t`), so it is carried over.
            let mut z_a = o.z + d.z * t;
            // Walk along this level (a 2D DDA) until we must descend or climb.
            loop {
                let mut t_exit = if tx < ty { tx } else { ty };
                if t_exit > t1 {
                    t_exit = t1;
                }
                if level == 0 {
                    if let Some((th, a, bb)) = self.cell_hit(bx as usize, by as usize, o, d, max_t)
                    {
                        return Ok(GridHit {
                            t: th,
                            grad: [a * inv_cell, bb * inv_cell],
                        });
                    }
                } else {
                    let [lo, hi] = min_max[by as usize * m.nbx as usize + bx as usize];
                    let (lo, hi) = (f64::from(lo), f64::from(hi));
                    let z_b = o.z + d.z * t_exit;
                    let z_lo = if z_a < z_b { z_a } else { z_b };
                    z_a = z_b;
                    if z_lo <= hi {
                        if lo == hi {
                            // Flat block: the surface is the plane z = hi here.
                            if d.z != 0.0 {
                                let tp = (hi - o.z) / d.z;
                                let tol = 1e-9 * (1.0 + t_exit.abs());
                                if tp >= t - tol && tp <= t_exit + tol && tp >= 0.0 && tp <= max_t {
                                    return Ok(GridHit {
                                        t: tp,
                                        grad: [0.0, 0.0],
                                    });
                                }
                            }
                        } else {
                            level -= 1;
                            continue 'locate;
                        }
                    }
                }
                if t_exit >= t1 {
                    return Err(clear_t);
                }
                t = t_exit;
                let (obx, oby) = (bx, by);
                if tx <= t_exit {
                    bx += step_x;
                    if bx < 0 || bx >= m.nbx {
                        return Err(clear_t);
                    }
                    tx = exit_x(bx);
                }
                if ty <= t_exit {
                    by += step_y;
                    if by < 0 || by >= m.nby {
                        return Err(clear_t);
                    }
                    ty = exit_y(by);
                }
                // Climb after a run of skips, when leaving the parent block
                // (a descending ray that was not above the parent's max over
                // the parent's remaining extent still is not) or, for a
                // rising ray, anywhere.
                skipped += 1;
                if level < top_level
                    && skipped >= CLIMB_AFTER
                    && (rising
                        || bx.div_euclid(b) != obx.div_euclid(b)
                        || by.div_euclid(b) != oby.div_euclid(b))
                {
                    level += 1;
                    continue 'locate;
                }
            }
        }
    }

    /// [`World::raycast_t_normal_from_impl`] with a coherent bound (see
    /// [`World::traverse_after`]).
    #[inline]
    pub(crate) fn raycast_coherent_impl(
        &self,
        origin: &RayOrigin,
        dir: DVec3,
        below: impl FnOnce() -> Option<(DVec3, f64)>,
        max_t: f64,
    ) -> Result<(f64, DVec3), f64> {
        let hit = self.traverse_after(origin, dir, below, max_t)?;
        let normal = if hit.grad == [0.0, 0.0] {
            DVec3::Z
        } else {
            DVec3::new(-hit.grad[0], -hit.grad[1], 1.0).normalize()
        };
        Ok((hit.t, normal))
    }

    /// The hit's `t` and unit up-facing facet normal, world frame, from a
    /// precomputed origin.
    #[inline]
    pub(crate) fn raycast_t_normal_from_impl(
        &self,
        origin: &RayOrigin,
        dir: DVec3,
        max_t: f64,
    ) -> Option<(f64, DVec3)> {
        let hit = self.traverse_from(origin, dir, max_t)?;
        let normal = if hit.grad == [0.0, 0.0] {
            DVec3::Z
        } else {
            DVec3::new(-hit.grad[0], -hit.grad[1], 1.0).normalize()
        };
        Some((hit.t, normal))
    }

    /// Public wrapper producing world-frame results.
    pub(crate) fn raycast_impl(
        &self,
        origin: DVec3,
        dir: DVec3,
        max_t: f64,
    ) -> Option<crate::RayHit> {
        let (t, normal) =
            self.raycast_t_normal_from_impl(&self.ray_origin_impl(origin), dir, max_t)?;
        Some(crate::RayHit {
            t,
            point: origin + dir * t,
            normal,
        })
    }
}
