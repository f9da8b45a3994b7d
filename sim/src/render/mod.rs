//! Ray-cast software renderer: rover camera frame of a [`worlds::World`].
//!
//! Inputs: a world, a posed [`Camera`], [`RenderParams`], a noise seed.
//! Outputs: a [`Frame`] with an 8-bit gray image (for vision) and the hit
//! distance per pixel (metres along the unit pixel ray; `f32::INFINITY` for
//! sky, far ground beyond the world edge, and the hood); or an RGB picture.
//!
//! One ray per pixel through the pixel centre, cast exactly against the
//! triangulated heightfield with [`worlds::World::raycast`] (hierarchical
//! min/max pyramid, Tevs et al., I3D 2008). Shading is Lambert:
//! `albedo · (ambient + (1 − ambient) · max(0, n·sun))` with the world's
//! smooth shading normal; the albedo is pre-filtered for the pixel footprint
//! obtained from ray differentials (Igehy, "Tracing Ray Differentials",
//! SIGGRAPH 1999). Snow tracks ([`worlds::Tracks`]: the world's own, or a
//! run's set that also holds the rover's tracks) multiply the albedo by
//! their rut factor, filtered for the larger of the two per-pixel ground
//! displacements. Misses show [`worlds::World::backdrop`]. Gray level =
//! `round(255 · gain · radiance + noise)`, clamped to `[0, 255]`. Bands of
//! rows run in parallel (rayon, one task per band of 32 rows,
//! cast bottom-up so that each ray starts where the pixel below proves it
//! clear, [`worlds::World::coherent_start`]); each row's noise comes from its own
//! ChaCha8 stream (seed `rng_seed`, stream = row index), so the output is
//! bit-identical whatever the thread count.
//!
//! Speed (BENCHMARKS.md): the camera centre is prepared once per frame
//! ([`worlds::World::ray_origin`]); a ray past the fast path starts from
//! the coherent bound of the pixel below (exact: the traversal from there
//! finds the same hit); a row is cast first and its hits are shaded
//! afterwards, stage by stage over batches of 32 (short loops of
//! independent iterations, so that many pixels' long dependency chains
//! overlap, and no track look-up when there are no tracks); gray
//! frames skip the sky/ridge classification that only RGB pictures need.
//! Every such change keeps each pixel's arithmetic, so frames stay
//! bit-identical to the straightforward version.
//!
//! [`render_parry`] is the benchmark and test peer: the same rays, threads
//! and shading, but each ray cast against a parry3d `HeightField` built by
//! [`parry_heightfield`] (in [`crate::model::terrain`]). Axis mapping world ↔ parry (parry is Y-up and its
//! heightfield is centred on its origin): `parry = (x − size_x/2, z,
//! size_y/2 − y)`, a proper rotation plus a shift; see [`parry_point`].
//!
//! Deliberately not done: no anti-aliasing by supersampling, no shadows,
//! no inter-reflection, no lens effects.

pub mod fixtures;

use crate::model::camera::Camera;
pub use crate::model::terrain::{
    parry_dir, parry_heightfield, parry_point, world_dir_from_parry, world_point_from_parry,
};
use glam::{DVec2, DVec3};
use image::{GrayImage, RgbImage};
use parry3d::query::{Ray, RayCast};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

/// Renderer settings.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderParams {
    /// Radiance-to-gray gain: gray = 255 · gain · radiance (default 1).
    pub gain: f64,
    /// Standard deviation of additive Gaussian pixel noise, gray levels (default 0).
    pub pixel_noise_std: f64,
    /// Draw the rover hood over the bottom of the frame (default false).
    pub hood: bool,
    /// Hood height as a fraction of the image height (default 0.06).
    pub hood_height_frac: f64,
    /// Width of the hood's top edge as a fraction of the image width; the
    /// bottom edge spans the full width (default 0.7).
    pub hood_top_width_frac: f64,
    /// Hood radiance, `[0, 1]` (default 0.08: dark paint).
    pub hood_brightness: f64,
    /// Longest ray, metres (default 10 km).
    pub max_distance_m: f64,
}

impl Default for RenderParams {
    fn default() -> Self {
        RenderParams {
            gain: 1.0,
            pixel_noise_std: 0.0,
            hood: false,
            hood_height_frac: 0.06,
            hood_top_width_frac: 0.7,
            hood_brightness: 0.08,
            max_distance_m: 1e4,
        }
    }
}

impl RenderParams {
    /// Defaults with the camera's noise and hood settings.
    pub fn from_camera(camera: &crate::model::camera::CameraParams) -> RenderParams {
        RenderParams {
            pixel_noise_std: camera.pixel_noise_std,
            hood: camera.hood,
            ..RenderParams::default()
        }
    }
}

/// A rendered frame.
#[derive(Clone, Debug)]
pub struct Frame {
    /// 8-bit gray image.
    pub gray: GrayImage,
    /// Ray length per pixel (row-major), metres; `f32::INFINITY` = miss or hood.
    pub depth_m: Vec<f32>,
}

/// What a pixel shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Terrain,
    Sky,
    Ridge,
    FarGround,
    Hood,
}

#[derive(Clone, Copy, Debug)]
struct Sample {
    radiance: f64,
    depth_m: f32,
    kind: Kind,
}

/// Half-width of the hood trapezoid on the row through pixel centres at
/// height `v`, or `None` if the row misses the hood: pixel centre `(u, v)`
/// is hood iff `|u − w/2| ≤ half`. Once per row, since it depends on `v` only.
#[inline]
fn hood_half_width(params: &RenderParams, w: f64, h: f64, v: f64) -> Option<f64> {
    if !params.hood {
        return None;
    }
    let hood_h = params.hood_height_frac.clamp(0.0, 1.0) * h;
    let v_top = h - hood_h;
    if v < v_top || hood_h <= 0.0 {
        return None;
    }
    let f = (v - v_top) / hood_h; // 0 at the top edge, 1 at the bottom
    let top = params.hood_top_width_frac.clamp(0.0, 1.0);
    Some(0.5 * w * (top + (1.0 - top) * f))
}

/// Shades a pixel whose ray missed the terrain; classifies it only if
/// `classify` (the kind only tints RGB pictures, and the gray path should
/// not pay for its `asin`, `atan2` and ridge noise).
fn miss(world: &worlds::World, dir: DVec3, classify: bool) -> Sample {
    let kind = if !classify || dir.z < 0.0 {
        Kind::FarGround
    } else {
        let el_deg = (dir.z / dir.length()).asin().to_degrees();
        if el_deg < world.ridge_top_deg(dir.y.atan2(dir.x)) {
            Kind::Ridge
        } else {
            Kind::Sky
        }
    };
    Sample {
        radiance: world.backdrop(dir),
        depth_m: f32::INFINITY,
        kind,
    }
}

/// A terrain hit: `d` is the un-normalised pixel ray
/// (camera z = 1), `d_len` its length, `s` its parameter at the hit, `n`
/// the hit triangle's normal, `level` whether `n` is exactly +z.
#[derive(Clone, Copy, Debug)]
struct Hit {
    d: DVec3,
    d_len: f64,
    s: f64,
    n: DVec3,
    level: bool,
}

impl Hit {
    #[inline]
    fn new(d: DVec3, d_len: f64, s: f64, n: DVec3) -> Hit {
        Hit {
            d,
            d_len,
            s,
            n,
            level: n == DVec3::Z,
        }
    }
}

/// `a · n` for a facet normal `n`, `a.z` when the facet is level: the
/// general dot product `a.x·0 + a.y·0 + a.z·1` equals `a.z` exactly but
/// for the sign of a zero result, and every use below either takes its
/// absolute value, squares it, or divides a vector that only feeds such
/// sums (a zero's sign cannot reach a pixel).
#[inline(always)]
fn dot_facet(a: DVec3, n: DVec3, level: bool) -> f64 {
    if level {
        a.z
    } else {
        a.dot(n)
    }
}

/// Hit point and its ground-plane derivatives per pixel step in u and v,
/// from the ray direction's derivatives `(dd_du, dd_dv)`.
#[inline]
fn hit_footprint(o: DVec3, hit: &Hit, (dd_du, dd_dv): (DVec3, DVec3)) -> (DVec3, DVec2, DVec2) {
    let Hit {
        d,
        s,
        n: facet_n,
        level,
        ..
    } = *hit;
    let p = o + d * s;
    let dn = dot_facet(d, facet_n, level);
    // Ray differentials: dp/du = s (dD/du − (dD/du·n)/(D·n) D).
    let (dp_du, dp_dv) = if dn.abs() > 1e-12 {
        let a = (dd_du - d * (dot_facet(dd_du, facet_n, level) / dn)) * s;
        let b = (dd_dv - d * (dot_facet(dd_dv, facet_n, level) / dn)) * s;
        (DVec2::new(a.x, a.y), DVec2::new(b.x, b.y))
    } else {
        let big = DVec2::splat(1e3);
        (big, big)
    };
    (p, dp_du, dp_dv)
}

/// Lambert shading of a hit at `p` with the given albedo.
#[inline]
fn lit_sample(world: &worlds::World, hit: &Hit, p: DVec3, albedo: f64) -> Sample {
    // Level facets (most of the snow between hills) shade with +z directly;
    // at a hill's rim the raised cosine is C1, so the error there is tiny.
    let sun = world.sun_dir();
    let cos_sun = if hit.level {
        // `Z · sun`, see `dot_facet` (clamped at 0 below, so a zero's sign
        // cannot matter).
        sun.z
    } else {
        world.smooth_normal(p.x, p.y).unwrap_or(hit.n).dot(sun)
    };
    let amb = world.ambient();
    let radiance = albedo * (amb + (1.0 - amb) * cos_sun.max(0.0));
    Sample {
        radiance,
        depth_m: (hit.s * hit.d_len) as f32,
        kind: Kind::Terrain,
    }
}

/// The rut factor of `tracks` at `p` (1 without tracks).
#[inline]
fn track_factor(tracks: &worlds::Tracks, p: DVec3, dp_du: DVec2, dp_dv: DVec2) -> f64 {
    if tracks.is_empty() {
        return 1.0;
    }
    let footprint = dp_du.length_squared().max(dp_dv.length_squared()).sqrt();
    tracks.albedo_factor(DVec2::new(p.x, p.y), footprint)
}

/// Shades a terrain hit: pre-filtered albedo, tracks, smooth normal, Lambert.
#[inline]
#[cfg(test)]
fn shade_hit(
    world: &worlds::World,
    tracks: &worlds::Tracks,
    o: DVec3,
    hit: &Hit,
    dd: (DVec3, DVec3),
) -> Sample {
    let (p, dp_du, dp_dv) = hit_footprint(o, hit, dd);
    let albedo = world.albedo_aniso(p.x, p.y, dp_du, dp_dv) * track_factor(tracks, p, dp_du, dp_dv);
    lit_sample(world, hit, p, albedo)
}

/// Hits shaded per batch: [`shade_hits`]'s stage buffers live on the stack.
const SHADE_BATCH: usize = 32;

/// [`shade_hit`] of a row's hits (`hits[k] = (column, hit)`, written to
/// `samples[column]`), stage by stage over batches: each pixel's shading is
/// one long chain of dependent divisions, roots and table look-ups, and
/// short loops of independent iterations keep the CPU busy. Each sample is
/// bit-identical to `shade_hit`'s.
fn shade_hits(
    world: &worlds::World,
    tracks: &worlds::Tracks,
    o: DVec3,
    hits: &[(usize, Hit)],
    dd: (DVec3, DVec3),
    samples: &mut [Sample],
) {
    for batch in hits.chunks(SHADE_BATCH) {
        let n = batch.len();
        let mut p = [DVec3::ZERO; SHADE_BATCH];
        let mut p2 = [DVec2::ZERO; SHADE_BATCH];
        let mut du = [DVec2::ZERO; SHADE_BATCH];
        let mut dv = [DVec2::ZERO; SHADE_BATCH];
        for (k, (_, hit)) in batch.iter().enumerate() {
            (p[k], du[k], dv[k]) = hit_footprint(o, hit, dd);
            p2[k] = DVec2::new(p[k].x, p[k].y);
        }
        let mut albedo = [0.0f64; SHADE_BATCH];
        world.albedo_aniso_batch(&p2[..n], &du[..n], &dv[..n], &mut albedo[..n]);
        // Without tracks the factor is exactly 1.
        if !tracks.is_empty() {
            for k in 0..n {
                albedo[k] *= track_factor(tracks, p[k], du[k], dv[k]);
            }
        }
        for (k, (col, hit)) in batch.iter().enumerate() {
            samples[*col] = lit_sample(world, hit, p[k], albedo[k]);
        }
    }
}

/// A per-pixel ray caster for [`render_rows`]; every ray starts at the
/// camera centre.
trait Caster: Sync {
    /// Whether the caster bounds a ray by the one below it (then each band
    /// of rows also casts the row below it, to seed its bottom row).
    const COHERENT: bool;
    /// First hit `(s, facet normal)` of the un-normalised ray `d` for
    /// `s ∈ [0, max_s]`, given the ray of the pixel below and its hit or
    /// clear `s` if known (`below`, called only if needed); a miss is
    /// `Err(clear_s)`, see [`worlds::World::raycast_coherent`].
    fn cast(
        &self,
        d: DVec3,
        below: impl FnOnce() -> Option<(DVec3, f64)>,
        max_s: f64,
    ) -> Result<(f64, DVec3), f64>;
}

/// Our cast: the world's hierarchical ray cast from the camera centre. The
/// origin-dependent set-up (grid scaling, the fast path's start block) is
/// done once per frame.
struct WorldCaster<'w> {
    world: &'w worlds::World,
    origin: worlds::RayOrigin,
}

impl<'w> WorldCaster<'w> {
    fn new(world: &'w worlds::World, camera: &Camera) -> Self {
        WorldCaster {
            world,
            origin: world.ray_origin(camera.world_from_camera.translation),
        }
    }
}

impl Caster for WorldCaster<'_> {
    const COHERENT: bool = true;
    #[inline]
    fn cast(
        &self,
        d: DVec3,
        below: impl FnOnce() -> Option<(DVec3, f64)>,
        max_s: f64,
    ) -> Result<(f64, DVec3), f64> {
        self.world.raycast_coherent(&self.origin, d, below, max_s)
    }
}

/// Rows per parallel task. Within a band rows are cast bottom-up, each ray
/// starting where the pixel below proves it clear
/// ([`worlds::World::coherent_start`]); the band's bottom row is seeded by
/// casting the row below the band (unshaded). Bands are fixed, so frames do
/// not depend on the thread count.
const BAND_ROWS: usize = 32;

/// Renders every pixel with `caster`, bands of rows in parallel; `rows`
/// yields one output slot per image row (top first), which `store(row,
/// slot, samples)` fills; `classify` fills [`Sample::kind`] of misses (only
/// RGB needs it).
#[allow(clippy::too_many_arguments)]
fn render_rows<C, R, S>(
    world: &worlds::World,
    tracks: &worlds::Tracks,
    camera: &Camera,
    params: &RenderParams,
    caster: &C,
    classify: bool,
    rows: R,
    store: S,
) where
    C: Caster,
    R: IndexedParallelIterator,
    R::Item: Send,
    S: Fn(usize, R::Item, &[Sample]) + Sync,
{
    let k = camera.intrinsics;
    let (w, h) = (k.width_px as usize, k.height_px as usize);
    if w == 0 || h == 0 {
        return;
    }
    let rot = camera.world_from_camera.matrix3;
    let o = camera.world_from_camera.translation;
    let dd_du = rot.x_axis / k.fx_px;
    let dd_dv = rot.y_axis / k.fy_px;
    let row_dir = |row: usize| rot * camera.dir_in_camera(0.0, row as f64 + 0.5);
    // One task per band: row costs differ twentyfold (horizon vs. snow in
    // front of the rover); 15 bands of a 480-row frame still balance two
    // cores, and fewer bands cast fewer seed rows (16-row bands: +1.7 %
    // instructions per frame, 64-row bands: -0.9 %, measured).
    rows.enumerate()
        .chunks(BAND_ROWS)
        .with_max_len(1)
        .for_each(|band| {
            let Some(&(last_row, _)) = band.last() else {
                return;
            };
            // Per column: the ray of the pixel below and its clear `s`.
            let mut clear = vec![0.0f64; w];
            let mut below_row: Option<DVec3> = None;
            if C::COHERENT && last_row + 1 < h {
                let d_row = row_dir(last_row + 1);
                let mut u = -0.5;
                for c in clear.iter_mut() {
                    u += 1.0;
                    let d = d_row + dd_du * u;
                    let max_s = params.max_distance_m / d.length();
                    *c = match caster.cast(d, || None, max_s) {
                        Ok((s, _)) => s,
                        Err(c) => c,
                    };
                }
                below_row = Some(d_row);
            }
            let mut samples = Vec::with_capacity(w);
            // The row's terrain hits: cast first, shaded together afterwards.
            let mut hits: Vec<(usize, Hit)> = Vec::with_capacity(w);
            let placeholder = Sample {
                radiance: 0.0,
                depth_m: f32::INFINITY,
                kind: Kind::Terrain,
            };
            for (row, chunk) in band.into_iter().rev() {
                let v = row as f64 + 0.5;
                let d_row = row_dir(row);
                let hood_half = hood_half_width(params, w as f64, h as f64, v);
                samples.clear();
                hits.clear();
                // Pixel centre u = col + 0.5, counted in f64 (exact: small
                // half-integers), which saves an integer conversion per pixel.
                let mut u = -0.5;
                for (col, clear_col) in clear.iter_mut().enumerate() {
                    u += 1.0;
                    if hood_half.is_some_and(|half| (u - 0.5 * w as f64).abs() <= half) {
                        *clear_col = 0.0;
                        samples.push(Sample {
                            radiance: params.hood_brightness,
                            depth_m: f32::INFINITY,
                            kind: Kind::Hood,
                        });
                        continue;
                    }
                    // Linear in u: the row's ray at u = 0 plus u steps of dD/du.
                    let d = d_row + dd_du * u;
                    let d_len = d.length();
                    let max_s = params.max_distance_m / d_len;
                    let clear_s = *clear_col;
                    let below = || below_row.map(|b| (b + dd_du * u, clear_s));
                    match caster.cast(d, below, max_s) {
                        Ok((s, n)) => {
                            *clear_col = s;
                            hits.push((col, Hit::new(d, d_len, s, n)));
                            samples.push(placeholder);
                        }
                        Err(c) => {
                            *clear_col = c;
                            samples.push(miss(world, d, classify));
                        }
                    }
                }
                shade_hits(world, tracks, o, &hits, (dd_du, dd_dv), &mut samples);
                below_row = Some(d_row);
                store(row, chunk, &samples);
            }
        });
}

fn to_gray(
    world_frame: (&mut [u8], &mut [f32]),
    samples: &[Sample],
    gain: f64,
    noise: Option<(f64, &mut ChaCha8Rng)>,
) {
    let (gray, depth) = world_frame;
    match noise {
        Some((std, rng)) => {
            for ((g, dep), s) in gray.iter_mut().zip(depth.iter_mut()).zip(samples) {
                let n: f64 = StandardNormal.sample(rng);
                *g = gray_level(255.0 * gain * s.radiance + std * n);
                *dep = s.depth_m;
            }
        }
        None => {
            for ((g, dep), s) in gray.iter_mut().zip(depth.iter_mut()).zip(samples) {
                *g = gray_level(255.0 * gain * s.radiance);
                *dep = s.depth_m;
            }
        }
    }
}

/// Rounds (half up) and clamps to a gray level; `floor(x + ½)` equals
/// `round` for the non-negative values that survive the clamp and avoids
/// a libm call.
#[inline]
fn gray_level(x: f64) -> u8 {
    (x.clamp(0.0, 255.0) + 0.5) as u8
}

/// Row `row`'s pixel-noise stream.
fn row_rng(rng_seed: u64, row: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(rng_seed);
    rng.set_stream(row as u64);
    rng
}

fn render_with<C>(
    world: &worlds::World,
    tracks: &worlds::Tracks,
    camera: &Camera,
    params: &RenderParams,
    caster: &C,
    rng_seed: Option<u64>,
) -> Frame
where
    C: Caster,
{
    let k = camera.intrinsics;
    let (w, h) = (k.width_px as usize, k.height_px as usize);
    let mut gray = vec![0u8; w * h];
    let mut depth_m = vec![f32::INFINITY; w * h];
    let std = params.pixel_noise_std;
    if w > 0 && h > 0 {
        // Rows of the two planes side by side: each task writes its own
        // row of both directly, nothing to gather afterwards.
        let rows = gray.par_chunks_mut(w).zip(depth_m.par_chunks_mut(w));
        render_rows(
            world,
            tracks,
            camera,
            params,
            caster,
            false,
            rows,
            |row, (gray_row, depth_row), samples| {
                let mut rng;
                let noise = match rng_seed {
                    Some(seed) if std > 0.0 => {
                        rng = row_rng(seed, row);
                        Some((std, &mut rng))
                    }
                    _ => None,
                };
                to_gray((gray_row, depth_row), samples, params.gain, noise);
            },
        );
    }
    let gray = GrayImage::from_raw(k.width_px, k.height_px, gray)
        .unwrap_or_else(|| GrayImage::new(k.width_px, k.height_px));
    Frame { gray, depth_m }
}

/// Renders the camera frame of `world` (gray + depth). Pixel noise (if
/// `params.pixel_noise_std > 0`) comes from ChaCha8 seeded with `rng_seed`,
/// stream = row index.
pub fn render(
    world: &worlds::World,
    camera: &Camera,
    params: &RenderParams,
    rng_seed: u64,
) -> Frame {
    render_with_tracks(world, world.tracks(), camera, params, rng_seed)
}

/// [`render`] with the snow tracks of `tracks` instead of the world's own
/// (a run's set: the world's tracks plus those the rover left).
pub fn render_with_tracks(
    world: &worlds::World,
    tracks: &worlds::Tracks,
    camera: &Camera,
    params: &RenderParams,
    rng_seed: u64,
) -> Frame {
    render_with(
        world,
        tracks,
        camera,
        params,
        &WorldCaster::new(world, camera),
        Some(rng_seed),
    )
}

/// Renders a colour picture (no noise): bluish sky, white snow, grey-brown
/// ridge, dark hood.
pub fn render_rgb(world: &worlds::World, camera: &Camera, params: &RenderParams) -> RgbImage {
    let k = camera.intrinsics;
    let (w, h) = (k.width_px as usize, k.height_px as usize);
    let mut buf = vec![[0u8; 3]; w * h];
    let gain = params.gain;
    if w == 0 || h == 0 {
        return RgbImage::new(k.width_px, k.height_px);
    }
    render_rows(
        world,
        world.tracks(),
        camera,
        params,
        &WorldCaster::new(world, camera),
        true,
        buf.par_chunks_mut(w),
        |_, chunk, samples| {
            for (c, s) in chunk.iter_mut().zip(samples) {
                let r = 255.0 * gain * s.radiance;
                let tint = match s.kind {
                    Kind::Terrain | Kind::FarGround => [0.97, 0.99, 1.04],
                    Kind::Sky => [0.72, 0.84, 1.08],
                    Kind::Ridge => [1.1, 1.0, 0.9],
                    Kind::Hood => [1.3, 0.9, 0.6],
                };
                *c = tint.map(|t| gray_level(r * t));
            }
        },
    );
    let raw: Vec<u8> = buf.into_iter().flatten().collect();
    RgbImage::from_raw(k.width_px, k.height_px, raw)
        .unwrap_or_else(|| RgbImage::new(k.width_px, k.height_px))
}

/// The benchmark peer: one parry `HeightField` ray per pixel, same rays,
/// threads and shading as [`render`] (no pixel noise).
pub fn render_parry(
    world: &worlds::World,
    heightfield: &parry3d::shape::HeightField,
    camera: &Camera,
    params: &RenderParams,
) -> Frame {
    let caster = ParryCaster {
        heightfield,
        origin: parry_point(world, camera.world_from_camera.translation),
    };
    render_with(world, world.tracks(), camera, params, &caster, None)
}

/// The peer's cast: one parry ray per pixel, no bounds between rays.
struct ParryCaster<'a> {
    heightfield: &'a parry3d::shape::HeightField,
    origin: parry3d::math::Vector,
}

impl Caster for ParryCaster<'_> {
    const COHERENT: bool = false;
    fn cast(
        &self,
        d: DVec3,
        _below: impl FnOnce() -> Option<(DVec3, f64)>,
        max_s: f64,
    ) -> Result<(f64, DVec3), f64> {
        let ray = Ray::new(self.origin, parry_dir(d));
        self.heightfield
            .cast_local_ray_and_get_normal(&ray, max_s as f32, true)
            .map(|hit| {
                let n = world_dir_from_parry(hit.normal);
                let n = if n.z < 0.0 { -n } else { n };
                (f64::from(hit.time_of_impact), n)
            })
            .ok_or(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::camera::CameraParams;

    fn posed(
        world: &worlds::World,
        params: &CameraParams,
        x: f64,
        y: f64,
        heading_deg: f64,
    ) -> Camera {
        let z = world.height_m(x, y).expect("inside");
        let n = world.normal(x, y).expect("inside");
        // Attitude from the facet normal, for a realistic tilted camera.
        let h = heading_deg.to_radians();
        let fwd = DVec2::new(h.cos(), h.sin());
        let left = DVec2::new(-fwd.y, fwd.x);
        let g = DVec2::new(-n.x / n.z, -n.y / n.z);
        let pitch = -(g.dot(fwd)).atan();
        let roll = (g.dot(left)).atan();
        Camera::from_rover_pose(params, DVec3::new(x, y, z), h, roll, pitch)
    }

    #[test]
    fn depth_agrees_with_parry_on_the_course() {
        let world = fixtures::course_world().expect("course loads");
        let hf = parry_heightfield(&world);
        let cam_params = CameraParams {
            width_px: 160,
            height_px: 120,
            ..CameraParams::default()
        };
        let params = RenderParams::default();
        let mut total = 0usize;
        let mut agree = 0usize;
        let mut hits = 0usize;
        // Poses avoid cell boundaries: parry 0.31's heightfield walk loses rays
        // whose origin lies exactly on a grid line (f32 rounding in its DDA).
        for (x, y, hd) in [
            (6.1, 30.05, 0.0),
            (62.03, 46.02, 0.0),
            (68.07, 13.02, -90.0),
            (40.06, 30.03, 30.0),
            (90.04, 20.09, 160.0),
        ] {
            let cam = posed(&world, &cam_params, x, y, hd);
            let ours = render(&world, &cam, &params, 0);
            let theirs = render_parry(&world, &hf, &cam, &params);
            for (a, b) in ours.depth_m.iter().zip(&theirs.depth_m) {
                total += 1;
                if a.is_finite() {
                    hits += 1;
                }
                let ok = if a.is_finite() && b.is_finite() {
                    (a - b).abs() <= 1e-3 * b.max(1.0)
                } else {
                    a.is_finite() == b.is_finite()
                };
                agree += usize::from(ok);
            }
        }
        assert!(hits > total / 2, "{hits} hits of {total}");
        assert!(agree as f64 >= 0.999 * total as f64, "{agree} / {total}");
    }

    /// The batched shading of a row gives every pixel exactly the sample of
    /// the one-pixel reference `shade_hit`, with and without tracks in view,
    /// over more than one batch.
    #[test]
    fn batched_shading_is_the_reference_bit_for_bit() {
        let world = fixtures::course_world().expect("course loads");
        let cam = posed(&world, &CameraParams::default(), 40.0, 30.0, 10.0);
        let caster = WorldCaster::new(&world, &cam);
        let rot = cam.world_from_camera.matrix3;
        let o = cam.world_from_camera.translation;
        let k = cam.intrinsics;
        let dd = (rot.x_axis / k.fx_px, rot.y_axis / k.fy_px);
        let mut tracks = world.empty_tracks();
        let id = tracks.begin(0.25, 1.2, 0.5).expect("valid track");
        // Along the view, from 1 m to 12 m ahead of the camera.
        for x in [41.0, 46.0, 52.0] {
            tracks.push_point(
                id,
                DVec2::new(x, 30.0 + 10f64.to_radians().tan() * (x - 40.0)),
            );
        }
        let (mut checked, mut darkened) = (0usize, 0usize);
        for row in [300.5, 380.5, 470.5] {
            let hits: Vec<(usize, Hit)> = (0..k.width_px as usize)
                .filter_map(|col| {
                    let d = rot * cam.dir_in_camera(col as f64 + 0.5, row);
                    let (s, n) = caster.cast(d, || None, 1e4).ok()?;
                    Some((col, Hit::new(d, d.length(), s, n)))
                })
                .collect();
            assert!(hits.len() > SHADE_BATCH, "only {} hits", hits.len());
            for set in [&world.empty_tracks(), &tracks] {
                let blank = Sample {
                    radiance: f64::NAN,
                    depth_m: 0.0,
                    kind: Kind::Sky,
                };
                let mut samples = vec![blank; k.width_px as usize];
                shade_hits(&world, set, o, &hits, dd, &mut samples);
                for (col, hit) in &hits {
                    let want = shade_hit(&world, set, o, hit, dd);
                    let got = samples[*col];
                    assert_eq!(got.radiance.to_bits(), want.radiance.to_bits(), "col {col}");
                    assert_eq!(got.depth_m.to_bits(), want.depth_m.to_bits(), "col {col}");
                    assert_eq!(got.kind, want.kind);
                    checked += 1;
                    if !set.is_empty()
                        && got.radiance
                            < shade_hit(&world, &world.empty_tracks(), o, hit, dd).radiance
                    {
                        darkened += 1;
                    }
                }
            }
        }
        assert!(
            checked > 1000 && darkened > 10,
            "{checked} samples checked, {darkened} on ruts"
        );
    }

    #[test]
    fn bit_identical_whatever_the_thread_count() {
        let world = fixtures::course_world().expect("course loads");
        let cam = posed(&world, &CameraParams::default(), 40.0, 30.0, 10.0);
        let params = RenderParams {
            pixel_noise_std: 3.0,
            hood: true,
            ..RenderParams::default()
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            pool.install(|| render(&world, &cam, &params, 1234))
        };
        let (a, b) = (run(1), run(2));
        assert_eq!(a.gray.as_raw(), b.gray.as_raw());
        let bits = |f: &Frame| f.depth_m.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
        // A different seed changes the noise, not the depth.
        let c = render(&world, &cam, &params, 1235);
        assert_ne!(a.gray.as_raw(), c.gray.as_raw());
        assert_eq!(bits(&a), bits(&c));
    }

    #[test]
    fn flat_world_horizon_where_the_pinhole_model_says() {
        let world = worlds::World::new(worlds::WorldSpec {
            size_m: [4000.0, 4000.0],
            cell_m: 2.0,
            backdrop: worlds::BackdropParams {
                ridge_height_deg: 0.0,
                ..worlds::BackdropParams::default()
            },
            ..worlds::WorldSpec::default()
        })
        .expect("world");
        let cp = CameraParams::default();
        let cam = Camera::from_rover_pose(&cp, DVec3::new(2000.0, 2000.0, 0.0), 0.3, 0.0, 0.0);
        let frame = render(&world, &cam, &RenderParams::default(), 0);
        let k = cam.intrinsics;
        let pitch = cp.pitch_down_deg.to_radians();
        let v_horizon = k.cy_px - k.fy_px * pitch.tan();
        let w = k.width_px as usize;
        for col in [0usize, 320, 639] {
            let first_hit = (0..k.height_px as usize)
                .find(|&r| frame.depth_m[r * w + col].is_finite())
                .expect("ground visible");
            // Rays just below the horizon reach beyond the 2 km world edge:
            // allow the rows whose ground point is further than 2 km.
            let slack = k.fy_px * (1.2f64 / 2000.0).atan() * 1.5 + 1.0;
            assert!(
                (first_hit as f64 + 0.5 - v_horizon).abs() <= slack,
                "col {col}: {first_hit} vs {v_horizon}"
            );
            // Depth follows h / sin(depression) below the horizon.
            for row in [300usize, 400, 479] {
                let (_, d) = cam.ray_through_px(col as f64 + 0.5, row as f64 + 0.5);
                let expect = 1.2 / (-d.z);
                let got = f64::from(frame.depth_m[row * w + col]);
                assert!((got - expect).abs() < 1e-4 * expect, "{got} vs {expect}");
            }
        }
        // Sky above the horizon is brighter than the snow below.
        let sky = frame.gray.get_pixel(320, 5).0[0];
        let snow = frame.gray.get_pixel(320, 470).0[0];
        assert!(sky > snow, "{sky} {snow}");
    }

    #[test]
    fn hood_noise_and_rgb() {
        let world = fixtures::course_world().expect("course loads");
        let cp = CameraParams {
            hood: true,
            ..CameraParams::default()
        };
        let cam = posed(&world, &cp, 6.0, 30.0, 0.0);
        let params = RenderParams::from_camera(&cp);
        let f = render(&world, &cam, &params, 0);
        let w = 640usize;
        // Bottom centre is hood (dark, no depth); bottom corners are terrain.
        assert!(f.depth_m[479 * w + 320].is_infinite());
        assert!(f.gray.get_pixel(320, 479).0[0] < 40);
        assert!(f.depth_m[455 * w + 320].is_infinite());
        assert!(f.depth_m[440 * w + 320].is_finite());
        assert!(f.depth_m[455 * w + 2].is_finite());
        // Noise: zero mean, requested spread.
        let noisy = render(
            &world,
            &cam,
            &RenderParams {
                pixel_noise_std: 4.0,
                ..params.clone()
            },
            7,
        );
        let diffs: Vec<f64> = noisy
            .gray
            .as_raw()
            .iter()
            .zip(f.gray.as_raw())
            .map(|(&a, &b)| f64::from(a) - f64::from(b))
            .collect();
        let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
        let sd =
            (diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / diffs.len() as f64).sqrt();
        assert!(mean.abs() < 0.1 && (sd - 4.0).abs() < 0.3, "{mean} {sd}");
        // RGB: sky bluish, snow near-neutral.
        let rgb = render_rgb(&world, &cam, &params);
        let sky = rgb.get_pixel(320, 2).0;
        assert!(sky[2] > sky[0], "{sky:?}");
        let snow = rgb.get_pixel(100, 400).0;
        assert!(
            (i32::from(snow[2]) - i32::from(snow[0])).abs() < 30,
            "{snow:?}"
        );
    }

    #[test]
    fn parry_axis_mapping_round_trips() {
        let world = fixtures::course_world().expect("course loads");
        let p = DVec3::new(12.5, 40.25, 1.5);
        let back = world_point_from_parry(&world, parry_point(&world, p));
        assert!((back - p).length() < 1e-4);
        let d = DVec3::new(0.3, -0.4, -0.2);
        assert!((world_dir_from_parry(parry_dir(d)) - d).length() < 1e-6);
        // A vertical ray hits parry's heightfield at the world's height.
        let hf = parry_heightfield(&world);
        let (x, y) = (27.3, 24.1);
        let ray = Ray::new(
            parry_point(&world, DVec3::new(x, y, 10.0)),
            parry_dir(-DVec3::Z),
        );
        let t = hf.cast_local_ray(&ray, 100.0, true).expect("hit");
        let h = world.height_m(x, y).expect("inside");
        assert!((10.0 - f64::from(t) - h).abs() < 1e-4, "{t} {h}");
        assert!(h > 1.0);
    }
}
