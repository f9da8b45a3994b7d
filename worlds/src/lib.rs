//! The world model: a heightfield terrain with elliptical hills, a procedural
//! snow texture and a backdrop, with exact geometric queries.
//!
//! Inputs: a [`WorldSpec`] (sizes in metres, angles in radians, heights in
//! metres; an optional decoded base [`HeightGrid`]). Outputs: [`World`]
//! queries in the world frame (ENU: x east, y north, z up, metres):
//! height, facet normal, slope along a direction, an exact hierarchical ray
//! cast, snow albedo and backdrop radiance.
//!
//! The terrain is the rectangle `[0, size_x] × [0, size_y]` sampled at
//! vertices `(ix·cell_m, iy·cell_m)`; vertex heights are `base + Σ hills`
//! (see [`Hill`] for the profile). The surface between vertices is the
//! triangulated heightfield: every cell is split along its south-west →
//! north-east diagonal, which is parry3d 0.31's default `HeightField`
//! triangulation under the axis mapping `parry = (x − size_x/2, z,
//! size_y/2 − y)` (parry rows run north → south, columns west → east).
//! Renderer, rover and ground truth therefore all see the same surface.
//!
//! Deliberately not done here: no file IO and no parsing (the `sim` glue
//! reads TOML and PNG and fills a [`WorldSpec`]), no cameras, no shading.

mod backdrop;
mod noise;
mod raycast;
mod texture;
mod tracks;

pub use raycast::RayOrigin;
pub use tracks::{TrackError, TrackId, TrackSpec, Tracks};

use glam::{DVec2, DVec3};

/// Largest vertex count accepted (guards against absurd allocations).
pub const MAX_VERTICES: usize = 1 << 27;

/// Largest size of a height, metres (hills, heightmap samples): far above
/// any terrain, and small enough that the `f32` vertex heights keep
/// millimetres.
pub const MAX_HEIGHT_M: f64 = 1e4;

/// An elliptical hill with a raised-cosine profile.
///
/// In the hill frame (origin `center_m`, axes rotated by `rotation_rad`
/// counter-clockwise from world +x), `x' = c·Δx + s·Δy`, `y' = −s·Δx + c·Δy`,
/// `r² = (x'/a)² + (y'/b)²` and the height is
/// `h = H · ½ (1 + cos(π r))` for `r < 1`, else `0`.
/// The profile is C1-smooth with compact support, so ground between hills is
/// exactly level. The steepest slope is `atan(π H / (2 min(a, b)))`, reached at
/// `r = ½` along the shorter semi-axis. A negative `height_m` makes a
/// depression.
#[derive(Clone, Debug, PartialEq)]
pub struct Hill {
    /// Centre (x, y), metres, world frame.
    pub center_m: [f64; 2],
    /// Semi-axes (a along the rotated x', b along y'), metres, > 0.
    pub semi_axes_m: [f64; 2],
    /// Peak height above the base, metres.
    pub height_m: f64,
    /// Rotation of the hill's x' axis, radians, counter-clockwise from +x.
    pub rotation_rad: f64,
}

impl Hill {
    /// Height contribution of this hill at `(x_m, y_m)`, metres.
    pub fn height_at(&self, x_m: f64, y_m: f64) -> f64 {
        let (s, c) = self.rotation_rad.sin_cos();
        let dx = x_m - self.center_m[0];
        let dy = y_m - self.center_m[1];
        let xp = (c * dx + s * dy) / self.semi_axes_m[0];
        let yp = (-s * dx + c * dy) / self.semi_axes_m[1];
        let r2 = xp * xp + yp * yp;
        if r2 >= 1.0 {
            0.0
        } else {
            self.height_m * 0.5 * (1.0 + (std::f64::consts::PI * r2.sqrt()).cos())
        }
    }

    /// Steepest slope of the hill, radians: `atan(π |H| / (2 min(a, b)))`.
    pub fn max_slope_rad(&self) -> f64 {
        let a = self.semi_axes_m[0].min(self.semi_axes_m[1]);
        (std::f64::consts::PI * self.height_m.abs() / (2.0 * a)).atan()
    }

    /// Axis-aligned bounding box `[x0, y0, x1, y1]` of the hill's support.
    fn bounds(&self) -> [f64; 4] {
        let (s, c) = self.rotation_rad.sin_cos();
        let [a, b] = self.semi_axes_m;
        let ex = ((a * c).powi(2) + (b * s).powi(2)).sqrt();
        let ey = ((a * s).powi(2) + (b * c).powi(2)).sqrt();
        [
            self.center_m[0] - ex,
            self.center_m[1] - ey,
            self.center_m[0] + ex,
            self.center_m[1] + ey,
        ]
    }
}

/// Decoded heightmap samples already in world orientation:
/// `heights_m[iy * nx + ix]`, `iy = 0` at `y = 0` (south), `ix = 0` at `x = 0`
/// (west), spacing `cell_m`, metres.
#[derive(Clone, Debug, PartialEq)]
pub struct HeightGrid {
    /// Samples along x (must equal the world's vertex count along x).
    pub nx: usize,
    /// Samples along y (must equal the world's vertex count along y).
    pub ny: usize,
    /// Heights, metres, row-major from the south-west corner.
    pub heights_m: Vec<f64>,
}

/// Snow texture parameters (TOML table `[texture]`; field names = keys;
/// missing keys take the defaults, unknown keys are rejected).
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct TextureParams {
    /// Direction the bands run along, degrees counter-clockwise from world +x.
    /// Default 90: bands run north-south, so a rover heading east sees them as
    /// roughly horizontal lines.
    pub stripe_direction_deg: f64,
    /// Shortest light+dark cycle of the bands, metres (default 0.4).
    pub stripe_period_min_m: f64,
    /// Longest light+dark cycle of the bands, metres (default 1.2).
    pub stripe_period_max_m: f64,
    /// Albedo difference between a fully light and a fully dark band
    /// (default 0.3).
    pub stripe_contrast: f64,
    /// Fraction by which each band's contrast is randomly reduced, `[0, 1]`
    /// (default 0.5: contrasts vary between 50% and 100% of `stripe_contrast`).
    pub stripe_contrast_variation: f64,
    /// Edge sharpness, ≥ 1: 1 = fully smooth (cosine-like) bands, larger =
    /// sharper edges with flat band interiors (default 3).
    pub stripe_sharpness: f64,
    /// Amplitude of the gentle lateral meander of the bands, metres (default 0.2).
    pub meander_amplitude_m: f64,
    /// Wavelength of the meander along the bands, metres (default 30).
    pub meander_wavelength_m: f64,
    /// Amplitude of the fine grain (± albedo, default 0.05).
    pub grain_amplitude: f64,
    /// Feature size of the fine grain, metres (default 0.03).
    pub grain_scale_m: f64,
    /// Mean snow albedo, `[0, 1]` (default 0.75).
    pub base_albedo: f64,
    /// Direction of a second band family laid over the first (old and new
    /// sastrugi of different winds), degrees counter-clockwise from +x;
    /// `None` (the default): one family only. The second family has the
    /// first's periods, sharpness and meander, its own random bands, and no
    /// grain of its own.
    pub second_stripe_direction_deg: Option<f64>,
    /// Albedo difference of the second family's full light and dark bands,
    /// `[0, 1]` (default 0.3; used only with `second_stripe_direction_deg`).
    pub second_stripe_contrast: f64,
}

impl Default for TextureParams {
    fn default() -> Self {
        TextureParams {
            stripe_direction_deg: 90.0,
            stripe_period_min_m: 0.4,
            stripe_period_max_m: 1.2,
            stripe_contrast: 0.3,
            stripe_contrast_variation: 0.5,
            stripe_sharpness: 3.0,
            meander_amplitude_m: 0.2,
            meander_wavelength_m: 30.0,
            grain_amplitude: 0.05,
            grain_scale_m: 0.03,
            base_albedo: 0.75,
            second_stripe_direction_deg: None,
            second_stripe_contrast: 0.3,
        }
    }
}

/// Sky, clouds, horizon ridge and lighting (TOML table `[backdrop]`; field
/// names = keys; missing keys take the defaults, unknown keys are rejected).
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct BackdropParams {
    /// Sky radiance at the horizon, `[0, 1]` (default 0.92).
    pub sky_horizon_brightness: f64,
    /// Sky radiance at the zenith, `[0, 1]` (default 0.7).
    pub sky_zenith_brightness: f64,
    /// Cloud cover fraction, `[0, 1]`; 0 = clear sky (default 0).
    pub cloud_amount: f64,
    /// Cloud radiance, `[0, 1]` (default 0.97).
    pub cloud_brightness: f64,
    /// Cloud feature size on the plane `z = 1` (tangent units, default 0.3).
    pub cloud_scale: f64,
    /// Brightness variation inside clouds (billows), ± radiance, `[0, 1]`
    /// (default 0: flat clouds).
    pub cloud_contrast: f64,
    /// Clouds fade out below this elevation, degrees, `[0, 90]`; 0 = clouds
    /// reach the horizon (default 8.6).
    pub cloud_fade_deg: f64,
    /// Peak height of the distant ridge silhouette above the horizon, degrees
    /// (0 = no ridge; default 2.5).
    pub ridge_height_deg: f64,
    /// Ridge radiance, `[0, 1]` (default 0.2: dark rock).
    pub ridge_brightness: f64,
    /// Sun azimuth, degrees counter-clockwise from world +x (default 225: south-west).
    pub sun_azimuth_deg: f64,
    /// Sun elevation above the horizon, degrees, `[0, 90]` (default 30).
    pub sun_elevation_deg: f64,
    /// Ambient fraction of the irradiance, `[0, 1]` (default 0.5).
    pub ambient: f64,
}

impl Default for BackdropParams {
    fn default() -> Self {
        BackdropParams {
            sky_horizon_brightness: 0.92,
            sky_zenith_brightness: 0.7,
            cloud_amount: 0.0,
            cloud_brightness: 0.97,
            cloud_scale: 0.3,
            cloud_contrast: 0.0,
            cloud_fade_deg: 8.6,
            ridge_height_deg: 2.5,
            ridge_brightness: 0.2,
            sun_azimuth_deg: 225.0,
            sun_elevation_deg: 30.0,
            ambient: 0.5,
        }
    }
}

/// Everything that defines a world.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldSpec {
    /// Extent `[x, y]`, metres; within 1 % of a cell of a whole number of
    /// cells, and rounded to it (see [`World::new`]).
    pub size_m: [f64; 2],
    /// Vertex spacing, metres.
    pub cell_m: f64,
    /// Hills added on top of the base.
    pub hills: Vec<Hill>,
    /// Optional base heights (e.g. a decoded heightmap PNG).
    pub base: Option<HeightGrid>,
    /// Snow texture.
    pub texture: TextureParams,
    /// Sky, ridge, sun.
    pub backdrop: BackdropParams,
    /// Vehicle tracks in the snow (dark rut pairs in the albedo).
    pub tracks: Vec<TrackSpec>,
    /// Seed of the texture and backdrop noise.
    pub seed: u64,
}

impl Default for WorldSpec {
    /// A flat 40 m × 40 m world with 0.25 m cells.
    fn default() -> Self {
        WorldSpec {
            size_m: [40.0, 40.0],
            cell_m: 0.25,
            hills: Vec::new(),
            base: None,
            texture: TextureParams::default(),
            backdrop: BackdropParams::default(),
            tracks: Vec::new(),
            seed: 0,
        }
    }
}

/// A ray hit on the terrain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Ray parameter: `point = origin + t · dir` (units of the caller's `dir`).
    pub t: f64,
    /// Hit point, world frame, metres.
    pub point: DVec3,
    /// Unit facet normal of the hit triangle, up-facing.
    pub normal: DVec3,
}

/// Invalid world specification.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// A number is NaN or infinite; `field` names the key, e.g. `hills[2].height_m`.
    #[error("{field} must be a finite number, got {value}")]
    NonFinite {
        /// The key.
        field: String,
        /// The value found.
        value: f64,
    },
    /// A number is out of its allowed range.
    #[error("{field} = {value} is invalid: {reason}")]
    OutOfRange {
        /// The key.
        field: String,
        /// The value found.
        value: f64,
        /// The range it must be in.
        reason: &'static str,
    },
    /// `size_m` is not (within 1% of a cell) a whole number of cells.
    #[error("size_m[{axis}] = {size_m} m is not a whole number of cells of cell_m = {cell_m} m")]
    NotMultipleOfCell {
        /// 0 for x, 1 for y.
        axis: usize,
        /// The size along that axis, metres.
        size_m: f64,
        /// The cell size, metres.
        cell_m: f64,
    },
    /// Too many vertices.
    #[error("world has {vertices} vertices, more than the limit {limit}")]
    TooLarge {
        /// Vertices asked for.
        vertices: usize,
        /// Most allowed.
        limit: usize,
    },
    /// The base heightmap does not match `size_m` / `cell_m`.
    #[error("heightmap is {got_nx} x {got_ny} samples but size_m / cell_m imply {expected_nx} x {expected_ny}")]
    BaseGridSize {
        /// Columns `size_m / cell_m` implies.
        expected_nx: usize,
        /// Rows `size_m / cell_m` implies.
        expected_ny: usize,
        /// Columns given.
        got_nx: usize,
        /// Rows given.
        got_ny: usize,
    },
    /// A track is invalid.
    #[error(transparent)]
    Track(#[from] TrackError),
    /// The base heightmap's sample vector has the wrong length.
    #[error("heightmap has {got} samples, expected nx * ny = {expected}")]
    BaseGridLen {
        /// `nx * ny`.
        expected: usize,
        /// Samples given.
        got: usize,
    },
}

/// A validated, sampled world.
#[derive(Clone, Debug)]
pub struct World {
    spec: WorldSpec,
    size_m: [f64; 2],
    cell_m: f64,
    /// `1 / cell_m` (per-ray division otherwise).
    inv_cell_m: f64,
    /// Cell counts `[ncx, ncy]` as `f64` (the world box in grid units).
    grid_extent: [f64; 2],
    nx: usize,
    ny: usize,
    ncx: usize,
    ncy: usize,
    heights: Vec<f32>,
    levels: Vec<raycast::Level>,
    meta: Vec<raycast::LevelMeta>,
    /// Height range used to clip rays, metres: the vertex range widened by a
    /// small margin so rays ending exactly on the lowest or highest surface
    /// point stay inside the clipped interval despite rounding.
    z_clip_m: [f64; 2],
    /// The steepest facet gradient (metres per metre), widened a little
    /// for rounding: the `G` of [`World::coherent_start`].
    coherence_gradient: f64,
    texture: texture::Texture,
    /// The second band family, if any (its albedo is a deviation only).
    texture2: Option<texture::Texture>,
    tracks: Tracks,
    backdrop: backdrop::Backdrop,
    sun_dir: DVec3,
    ambient: f64,
}

fn finite(field: impl Into<String>, value: f64) -> Result<f64, WorldError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(WorldError::NonFinite {
            field: field.into(),
            value,
        })
    }
}

fn range(field: &str, value: f64, ok: bool, reason: &'static str) -> Result<(), WorldError> {
    finite(field, value)?;
    if ok {
        Ok(())
    } else {
        Err(WorldError::OutOfRange {
            field: field.to_string(),
            value,
            reason,
        })
    }
}

fn validate_texture(t: &TextureParams) -> Result<(), WorldError> {
    range(
        "texture.stripe_direction_deg",
        t.stripe_direction_deg,
        true,
        "",
    )?;
    range(
        "texture.stripe_period_min_m",
        t.stripe_period_min_m,
        t.stripe_period_min_m >= 1e-3,
        "must be >= 0.001 m",
    )?;
    range(
        "texture.stripe_period_max_m",
        t.stripe_period_max_m,
        t.stripe_period_max_m >= t.stripe_period_min_m && t.stripe_period_max_m <= 1e4,
        "must be >= stripe_period_min_m and <= 10 km",
    )?;
    range(
        "texture.stripe_contrast",
        t.stripe_contrast,
        (0.0..=1.0).contains(&t.stripe_contrast),
        "must be in [0, 1]",
    )?;
    range(
        "texture.stripe_contrast_variation",
        t.stripe_contrast_variation,
        (0.0..=1.0).contains(&t.stripe_contrast_variation),
        "must be in [0, 1]",
    )?;
    range(
        "texture.stripe_sharpness",
        t.stripe_sharpness,
        (1.0..=1e3).contains(&t.stripe_sharpness),
        "must be in [1, 1000]",
    )?;
    range(
        "texture.meander_amplitude_m",
        t.meander_amplitude_m,
        t.meander_amplitude_m >= 0.0,
        "must be >= 0",
    )?;
    range(
        "texture.meander_wavelength_m",
        t.meander_wavelength_m,
        t.meander_wavelength_m > 0.0,
        "must be > 0",
    )?;
    range(
        "texture.grain_amplitude",
        t.grain_amplitude,
        (0.0..=1.0).contains(&t.grain_amplitude),
        "must be in [0, 1]",
    )?;
    range(
        "texture.grain_scale_m",
        t.grain_scale_m,
        t.grain_scale_m > 0.0,
        "must be > 0",
    )?;
    if let Some(d) = t.second_stripe_direction_deg {
        range("texture.second_stripe_direction_deg", d, true, "")?;
    }
    range(
        "texture.second_stripe_contrast",
        t.second_stripe_contrast,
        (0.0..=1.0).contains(&t.second_stripe_contrast),
        "must be in [0, 1]",
    )?;
    range(
        "texture.base_albedo",
        t.base_albedo,
        (0.0..=1.0).contains(&t.base_albedo),
        "must be in [0, 1]",
    )?;
    Ok(())
}

fn validate_backdrop(b: &BackdropParams) -> Result<(), WorldError> {
    let unit = |f: &str, v: f64| range(f, v, (0.0..=1.0).contains(&v), "must be in [0, 1]");
    unit("backdrop.sky_horizon_brightness", b.sky_horizon_brightness)?;
    unit("backdrop.sky_zenith_brightness", b.sky_zenith_brightness)?;
    unit("backdrop.cloud_amount", b.cloud_amount)?;
    unit("backdrop.cloud_brightness", b.cloud_brightness)?;
    range(
        "backdrop.cloud_scale",
        b.cloud_scale,
        b.cloud_scale > 0.0,
        "must be > 0",
    )?;
    unit("backdrop.cloud_contrast", b.cloud_contrast)?;
    range(
        "backdrop.cloud_fade_deg",
        b.cloud_fade_deg,
        (0.0..=90.0).contains(&b.cloud_fade_deg),
        "must be in [0, 90]",
    )?;
    range(
        "backdrop.ridge_height_deg",
        b.ridge_height_deg,
        (0.0..=45.0).contains(&b.ridge_height_deg),
        "must be in [0, 45]",
    )?;
    unit("backdrop.ridge_brightness", b.ridge_brightness)?;
    range("backdrop.sun_azimuth_deg", b.sun_azimuth_deg, true, "")?;
    range(
        "backdrop.sun_elevation_deg",
        b.sun_elevation_deg,
        (0.0..=90.0).contains(&b.sun_elevation_deg),
        "must be in [0, 90]",
    )?;
    unit("backdrop.ambient", b.ambient)?;
    Ok(())
}

/// Number of cells for `size` / `cell`, rounded; error unless within 1% of a cell.
/// Cells along axis `axis` (0 = x) of a world `size_m` long in cells of
/// `cell_m`: `round(size_m / cell_m)`, which must reproduce `size_m` within
/// 1 % of a cell (the rule of [`World::new`]).
pub fn cell_count(axis: usize, size_m: f64, cell_m: f64) -> Result<usize, WorldError> {
    let n = (size_m / cell_m).round();
    if n < 1.0 || (n * cell_m - size_m).abs() > 0.01 * cell_m {
        return Err(WorldError::NotMultipleOfCell {
            axis,
            size_m,
            cell_m,
        });
    }
    if n > MAX_VERTICES as f64 {
        return Err(WorldError::TooLarge {
            vertices: usize::MAX,
            limit: MAX_VERTICES,
        });
    }
    Ok(n as usize)
}

impl World {
    /// Validates `spec` and samples the heightfield.
    ///
    /// Rounding: the number of cells along each axis is `round(size_m / cell_m)`;
    /// this must be ≥ 1 and reproduce `size_m` within 1% of a cell, and the
    /// effective size ([`World::size_m`]) is then `cells · cell_m`. The vertex
    /// counts are `cells + 1`. A base grid must have exactly that many samples.
    pub fn new(spec: WorldSpec) -> Result<World, WorldError> {
        for (i, &s) in spec.size_m.iter().enumerate() {
            range(&format!("size_m[{i}]"), s, s > 0.0, "must be > 0")?;
        }
        range("cell_m", spec.cell_m, spec.cell_m > 0.0, "must be > 0")?;
        for (i, h) in spec.hills.iter().enumerate() {
            for (k, &c) in h.center_m.iter().enumerate() {
                finite(format!("hills[{i}].center_m[{k}]"), c)?;
            }
            for (k, &a) in h.semi_axes_m.iter().enumerate() {
                range(
                    &format!("hills[{i}].semi_axes_m[{k}]"),
                    a,
                    a > 0.0,
                    "must be > 0",
                )?;
            }
            range(
                &format!("hills[{i}].height_m"),
                h.height_m,
                h.height_m.abs() <= MAX_HEIGHT_M,
                "must be at most 1e4 m in size",
            )?;
            finite(format!("hills[{i}].rotation_rad"), h.rotation_rad)?;
        }
        validate_texture(&spec.texture)?;
        validate_backdrop(&spec.backdrop)?;
        let ncx = cell_count(0, spec.size_m[0], spec.cell_m)?;
        let ncy = cell_count(1, spec.size_m[1], spec.cell_m)?;
        let (nx, ny) = (ncx + 1, ncy + 1);
        let vertices = nx.saturating_mul(ny);
        if vertices > MAX_VERTICES {
            return Err(WorldError::TooLarge {
                vertices,
                limit: MAX_VERTICES,
            });
        }
        let mut heights = vec![0.0f64; vertices];
        if let Some(base) = &spec.base {
            if base.nx != nx || base.ny != ny {
                return Err(WorldError::BaseGridSize {
                    expected_nx: nx,
                    expected_ny: ny,
                    got_nx: base.nx,
                    got_ny: base.ny,
                });
            }
            if base.heights_m.len() != vertices {
                return Err(WorldError::BaseGridLen {
                    expected: vertices,
                    got: base.heights_m.len(),
                });
            }
            for (i, &h) in base.heights_m.iter().enumerate() {
                range(
                    &format!("heightmap sample (ix {}, iy {})", i % nx, i / nx),
                    h,
                    h.abs() <= MAX_HEIGHT_M,
                    "must be at most 1e4 m in size",
                )?;
            }
            heights.copy_from_slice(&base.heights_m);
        }
        let cell = spec.cell_m;
        for h in &spec.hills {
            let [x0, y0, x1, y1] = h.bounds();
            let ix0 = ((x0 / cell).floor().max(0.0) as usize).min(nx - 1);
            let ix1 = ((x1 / cell).ceil().max(0.0) as usize).min(nx - 1);
            let iy0 = ((y0 / cell).floor().max(0.0) as usize).min(ny - 1);
            let iy1 = ((y1 / cell).ceil().max(0.0) as usize).min(ny - 1);
            if x1 < 0.0 || y1 < 0.0 {
                continue;
            }
            for iy in iy0..=iy1 {
                for ix in ix0..=ix1 {
                    heights[iy * nx + ix] += h.height_at(ix as f64 * cell, iy as f64 * cell);
                }
            }
        }
        let heights: Vec<f32> = heights.iter().map(|&h| h as f32).collect();
        if let Some(i) = heights.iter().position(|h| !h.is_finite()) {
            return Err(WorldError::NonFinite {
                field: format!("height at vertex (ix {}, iy {})", i % nx, i / nx),
                value: f64::from(heights[i]),
            });
        }
        let levels = raycast::build_pyramid(&heights, nx, ny);
        let meta = raycast::level_meta(&levels, ncx, ncy);
        let [zlo, zhi] = levels[levels.len() - 1].min_max[0];
        let (zlo, zhi) = (f64::from(zlo), f64::from(zhi));
        let margin = 1e-6 * (1.0 + zlo.abs().max(zhi.abs()));
        let z_clip_m = [zlo - margin, zhi + margin];
        let coherence_gradient =
            raycast::max_facet_gradient(&heights, nx, ny, cell) * (1.0 + 1e-6) + 1e-12;
        let b = &spec.backdrop;
        let (az, el) = (
            b.sun_azimuth_deg.to_radians(),
            b.sun_elevation_deg.to_radians(),
        );
        let sun_dir = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        let ambient = b.ambient;
        let far_ground =
            spec.texture.base_albedo * (ambient + (1.0 - ambient) * sun_dir.z.max(0.0));
        let texture = texture::Texture::new(
            &spec.texture,
            spec.seed,
            [ncx as f64 * cell, ncy as f64 * cell],
        );
        let texture2 = spec.texture.second_stripe_direction_deg.map(|d| {
            let second = TextureParams {
                stripe_direction_deg: d,
                stripe_contrast: spec.texture.second_stripe_contrast,
                grain_amplitude: 0.0,
                base_albedo: 0.0,
                second_stripe_direction_deg: None,
                ..spec.texture.clone()
            };
            texture::Texture::new(
                &second,
                spec.seed ^ 0x5EC0_17D0_FA41_1E50,
                [ncx as f64 * cell, ncy as f64 * cell],
            )
        });
        let backdrop = backdrop::Backdrop::new(&spec.backdrop, far_ground, spec.seed);
        let tracks = Tracks::from_specs([ncx as f64 * cell, ncy as f64 * cell], &spec.tracks)?;
        Ok(World {
            size_m: [ncx as f64 * cell, ncy as f64 * cell],
            cell_m: cell,
            inv_cell_m: 1.0 / cell,
            grid_extent: [ncx as f64, ncy as f64],
            nx,
            ny,
            ncx,
            ncy,
            heights,
            levels,
            meta,
            z_clip_m,
            coherence_gradient,
            texture,
            texture2,
            backdrop,
            tracks,
            sun_dir,
            ambient,
            spec,
        })
    }

    /// The specification this world was built from.
    pub fn spec(&self) -> &WorldSpec {
        &self.spec
    }

    /// Effective extent `[x, y]`, metres (whole cells).
    pub fn size_m(&self) -> [f64; 2] {
        self.size_m
    }

    /// Vertex spacing, metres.
    pub fn cell_m(&self) -> f64 {
        self.cell_m
    }

    /// Vertex counts `(nx, ny)`.
    pub fn vertex_counts(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// Height of vertex `(ix, iy)` (at `(ix·cell_m, iy·cell_m)`), metres;
    /// indices are clamped to the grid.
    pub fn vertex_height_m(&self, ix: usize, iy: usize) -> f64 {
        let ix = ix.min(self.nx - 1);
        let iy = iy.min(self.ny - 1);
        f64::from(self.heights[iy * self.nx + ix])
    }

    /// Vertex heights as stored (`f32`, row-major from the south-west corner).
    pub fn vertex_heights_f32(&self) -> &[f32] {
        &self.heights
    }

    /// Lowest and highest vertex height, metres.
    pub fn height_range_m(&self) -> [f64; 2] {
        let [lo, hi] = self.levels[self.levels.len() - 1].min_max[0];
        [f64::from(lo), f64::from(hi)]
    }

    /// Whether `(x_m, y_m)` lies in the world rectangle (edges included).
    pub fn contains(&self, x_m: f64, y_m: f64) -> bool {
        (0.0..=self.size_m[0]).contains(&x_m) && (0.0..=self.size_m[1]).contains(&y_m)
    }

    /// The cell `(cx, cy)` under a point and the point's position inside it
    /// `(fx, fy)` in `[0, 1]` (the last cell holds the far edges); `None`
    /// outside the world.
    fn cell_at(&self, x_m: f64, y_m: f64) -> Option<(usize, usize, f64, f64)> {
        if !self.contains(x_m, y_m) {
            return None;
        }
        let gx = x_m / self.cell_m;
        let gy = y_m / self.cell_m;
        let cx = (gx as usize).min(self.ncx - 1);
        let cy = (gy as usize).min(self.ncy - 1);
        let fx = gx - cx as f64;
        let fy = gy - cy as f64;
        Some((cx, cy, fx, fy))
    }

    /// Cell, local coordinates and facet plane `(h00, a, b)` in grid units,
    /// with `z = h00 + a·fx + b·fy`.
    fn facet(&self, x_m: f64, y_m: f64) -> Option<(f64, f64, f64, f64, f64)> {
        let (cx, cy, fx, fy) = self.cell_at(x_m, y_m)?;
        let i = cy * self.nx + cx;
        let h00 = f64::from(self.heights[i]);
        let h10 = f64::from(self.heights[i + 1]);
        let h01 = f64::from(self.heights[i + self.nx]);
        let h11 = f64::from(self.heights[i + self.nx + 1]);
        let (a, b) = if fy >= fx {
            (h11 - h01, h01 - h00)
        } else {
            (h10 - h00, h11 - h10)
        };
        Some((fx, fy, h00, a, b))
    }

    /// Terrain height on the triangulated surface, metres; `None` outside.
    pub fn height_m(&self, x_m: f64, y_m: f64) -> Option<f64> {
        let (fx, fy, h00, a, b) = self.facet(x_m, y_m)?;
        Some(h00 + a * fx + b * fy)
    }

    /// Height gradient `(∂z/∂x, ∂z/∂y)` of the facet under `(x_m, y_m)`.
    pub fn gradient(&self, x_m: f64, y_m: f64) -> Option<DVec2> {
        let (_, _, _, a, b) = self.facet(x_m, y_m)?;
        Some(DVec2::new(a, b) / self.cell_m)
    }

    /// Unit, up-facing facet normal; `None` outside.
    pub fn normal(&self, x_m: f64, y_m: f64) -> Option<DVec3> {
        let g = self.gradient(x_m, y_m)?;
        Some(DVec3::new(-g.x, -g.y, 1.0).normalize())
    }

    /// Smooth shading normal: bilinear blend of central-difference vertex
    /// normals of the cell under the point (for rendering; geometry queries
    /// use the facet [`World::normal`]). `None` outside.
    pub fn smooth_normal(&self, x_m: f64, y_m: f64) -> Option<DVec3> {
        let (cx, cy, fx, fy) = self.cell_at(x_m, y_m)?;
        let nx = self.nx;
        if cx >= 1 && cy >= 1 && cx + 3 <= nx && cy + 3 <= self.ny {
            // Interior cell: the 4 × 4 vertex window around it needs no
            // clamping; one slice per window row instead of 16 clamped,
            // bounds-checked loads. Same arithmetic as the general path.
            let row = |iy: usize| -> [f64; 4] {
                let i = iy * nx + cx - 1;
                let r = &self.heights[i..i + 4];
                [r[0], r[1], r[2], r[3]].map(f64::from)
            };
            let (r0, r1, r2, r3) = (row(cy - 1), row(cy), row(cy + 1), row(cy + 2));
            let k = 0.5 / self.cell_m;
            let g00 = DVec2::new(r1[2] - r1[0], r2[1] - r0[1]) * k;
            let g10 = DVec2::new(r1[3] - r1[1], r2[2] - r0[2]) * k;
            let g01 = DVec2::new(r2[2] - r2[0], r3[1] - r1[1]) * k;
            let g11 = DVec2::new(r2[3] - r2[1], r3[2] - r1[2]) * k;
            let g = g00 * ((1.0 - fx) * (1.0 - fy))
                + g10 * (fx * (1.0 - fy))
                + g01 * ((1.0 - fx) * fy)
                + g11 * (fx * fy);
            return Some(DVec3::new(-g.x, -g.y, 1.0).normalize());
        }
        let h = |ix: isize, iy: isize| -> f64 {
            let ix = ix.clamp(0, self.nx as isize - 1) as usize;
            let iy = iy.clamp(0, self.ny as isize - 1) as usize;
            f64::from(self.heights[iy * self.nx + ix])
        };
        let grad = |ix: isize, iy: isize| -> DVec2 {
            DVec2::new(h(ix + 1, iy) - h(ix - 1, iy), h(ix, iy + 1) - h(ix, iy - 1))
                * (0.5 / self.cell_m)
        };
        let (x0, y0) = (cx as isize, cy as isize);
        let g = grad(x0, y0) * ((1.0 - fx) * (1.0 - fy))
            + grad(x0 + 1, y0) * (fx * (1.0 - fy))
            + grad(x0, y0 + 1) * ((1.0 - fx) * fy)
            + grad(x0 + 1, y0 + 1) * (fx * fy);
        Some(DVec3::new(-g.x, -g.y, 1.0).normalize())
    }

    /// Signed slope rising along the horizontal direction `dir_xy` (any
    /// length > 0), radians: `atan(∇h · dir/|dir|)` on the facet under the
    /// point. `None` outside or for a zero/non-finite direction.
    pub fn slope_along_rad(&self, x_m: f64, y_m: f64, dir_xy: DVec2) -> Option<f64> {
        let len = dir_xy.length();
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        let g = self.gradient(x_m, y_m)?;
        Some((g.dot(dir_xy / len)).atan())
    }

    /// First hit of the ray `origin + t·dir`, `t ∈ [0, max_t]`, with the
    /// triangulated surface, exact (see the `raycast` module docs for the
    /// hierarchical traversal). Rays leaving the world rectangle miss.
    pub fn raycast(&self, origin: DVec3, dir: DVec3, max_t: f64) -> Option<RayHit> {
        self.raycast_impl(origin, dir, max_t)
    }

    /// Prepares `origin` for [`World::raycast_from`]: the work every ray
    /// from one point shares (a camera casts a frame from its centre).
    pub fn ray_origin(&self, origin: DVec3) -> RayOrigin {
        self.ray_origin_impl(origin)
    }

    /// [`World::raycast`] from a prepared origin, without the hit point:
    /// `(t, normal)` as in [`RayHit`], identical to `raycast` (the renderer's
    /// per-pixel call; it needs no point).
    #[inline]
    pub fn raycast_from(&self, origin: &RayOrigin, dir: DVec3, max_t: f64) -> Option<(f64, DVec3)> {
        self.raycast_t_normal_from_impl(origin, dir, max_t)
    }

    /// [`World::raycast_from`] given the ray of the pixel below and its
    /// hit or clear `t` (`below`, from an earlier call): the same hit,
    /// found from the bound [`World::coherent_start`] gives. `below` is
    /// called only when the fast path does not apply (most rays that see
    /// the snow in front of the rover never need it). A miss is
    /// `Err(clear_t)`: the ray stays over the world and above its surface
    /// for `t ∈ [0, clear_t]` (0 when that is not known), the `below` of
    /// the next ray up.
    #[inline]
    pub fn raycast_coherent(
        &self,
        origin: &RayOrigin,
        dir: DVec3,
        below: impl FnOnce() -> Option<(DVec3, f64)>,
        max_t: f64,
    ) -> Result<(f64, DVec3), f64> {
        self.raycast_coherent_impl(origin, dir, below, max_t)
    }

    /// A `t` below which the ray `dir` from `origin` is certainly above the
    /// surface, given a neighbouring ray `below` from the same origin that
    /// is (its hit `t`, or a miss's `clear_t`, as `below_clear_t`); 0 when
    /// nothing is known. `below` must point lower than `dir` (the next
    /// pixel down); the bound holds when both rays lie in one vertical
    /// plane and, for tilted pairs, as far as the world's steepest facet
    /// allows (see the `raycast` module docs). The origin must be over the
    /// world and above its surface, else 0.
    #[inline]
    pub fn coherent_start(
        &self,
        origin: &RayOrigin,
        dir: DVec3,
        below: DVec3,
        below_clear_t: f64,
    ) -> f64 {
        self.coherent_start_impl(origin, dir, below, below_clear_t)
    }

    /// Snow albedo in `[0, 1]` at `(x_m, y_m)`, pre-filtered for an isotropic
    /// pixel footprint `footprint_m` (metres on the ground): detail finer than
    /// the footprint fades to the mean.
    pub fn albedo(&self, x_m: f64, y_m: f64, footprint_m: f64) -> f64 {
        let p = DVec2::new(x_m, y_m);
        let a = self.texture.albedo(p, footprint_m, footprint_m);
        match &self.texture2 {
            None => a,
            Some(t2) => (a + t2.band_deviation(p, footprint_m)).clamp(0.0, 1.0),
        }
    }

    /// Adds the second band family's deviation at `p` (footprint from the
    /// per-pixel displacements) to `albedo`; `albedo` unchanged without one.
    #[inline]
    fn with_second_family(&self, albedo: f64, p: DVec2, dp_du: DVec2, dp_dv: DVec2) -> f64 {
        match &self.texture2 {
            None => albedo,
            Some(t2) => {
                let c = t2.across();
                let across = c.dot(dp_du).abs().max(c.dot(dp_dv).abs());
                (albedo + t2.band_deviation(p, across)).clamp(0.0, 1.0)
            }
        }
    }

    /// Snow albedo pre-filtered for an anisotropic footprint given by the
    /// ground-plane displacement of the hit point per pixel step in u and in
    /// v (`dp_du`, `dp_dv`, metres): the bands are filtered by the footprint
    /// across them, the grain by the larger displacement.
    #[inline]
    pub fn albedo_aniso(&self, x_m: f64, y_m: f64, dp_du: DVec2, dp_dv: DVec2) -> f64 {
        let (across, grain) = self.footprints(dp_du, dp_dv);
        let p = DVec2::new(x_m, y_m);
        let a = self.texture.albedo(p, across, grain);
        self.with_second_family(a, p, dp_du, dp_dv)
    }

    /// [`World::albedo_aniso`] of many points (`out[k]` for `p[k]`,
    /// `dp_du[k]`, `dp_dv[k]`, metres): the same results, bit for bit,
    /// computed stage by stage over batches so that the points' long
    /// dependency chains overlap (a renderer shades a row's hits at once).
    ///
    /// # Panics
    ///
    /// When the four slices differ in length.
    pub fn albedo_aniso_batch(
        &self,
        p: &[DVec2],
        dp_du: &[DVec2],
        dp_dv: &[DVec2],
        out: &mut [f64],
    ) {
        let n = p.len();
        assert!(
            dp_du.len() == n && dp_dv.len() == n && out.len() == n,
            "albedo_aniso_batch: slices of different lengths"
        );
        let mut start = 0;
        while start < n {
            let end = (start + texture::BATCH).min(n);
            let m = end - start;
            let mut across_m = [0.0f64; texture::BATCH];
            let mut grain_m = [0.0f64; texture::BATCH];
            for k in 0..m {
                (across_m[k], grain_m[k]) = self.footprints(dp_du[start + k], dp_dv[start + k]);
            }
            self.texture.albedo_batch(
                &p[start..end],
                &across_m[..m],
                &grain_m[..m],
                &mut out[start..end],
            );
            if self.texture2.is_some() {
                for k in start..end {
                    out[k] = self.with_second_family(out[k], p[k], dp_du[k], dp_dv[k]);
                }
            }
            start = end;
        }
    }

    /// Footprints across the bands and for the grain of [`World::albedo_aniso`].
    #[inline]
    fn footprints(&self, dp_du: DVec2, dp_dv: DVec2) -> (f64, f64) {
        let c = self.texture.across();
        let across = c.dot(dp_du).abs().max(c.dot(dp_dv).abs());
        // `sqrt` is monotone and correctly rounded, so the larger length is
        // the root of the larger squared length: one `sqrt` instead of two.
        let grain = dp_du.length_squared().max(dp_dv.length_squared()).sqrt();
        (across, grain)
    }

    /// The world's own tracks ([`WorldSpec::tracks`]); a run that adds the
    /// rover's tracks clones this set and grows the clone.
    pub fn tracks(&self) -> &Tracks {
        &self.tracks
    }

    /// An empty track set indexing this world's rectangle.
    pub fn empty_tracks(&self) -> Tracks {
        Tracks::new(self.size_m)
    }

    /// Radiance in `[0, 1]` for a ray direction that misses the terrain:
    /// sky and clouds above the horizon, the dark ridge just above it, the
    /// far snow plain below it.
    pub fn backdrop(&self, dir: DVec3) -> f64 {
        self.backdrop.radiance(dir)
    }

    /// Elevation of the distant ridge's top above the horizon, degrees, at
    /// azimuth `azimuth_rad` (counter-clockwise from +x); 0 without a ridge.
    /// Directions with elevation in `[0, ridge_top_deg)` see the ridge.
    pub fn ridge_top_deg(&self, azimuth_rad: f64) -> f64 {
        self.backdrop.ridge_top_deg(azimuth_rad)
    }

    /// Unit vector towards the sun, world frame.
    pub fn sun_dir(&self) -> DVec3 {
        self.sun_dir
    }

    /// Ambient fraction of the irradiance, `[0, 1]`.
    pub fn ambient(&self) -> f64 {
        self.ambient
    }
}

#[cfg(test)]
mod tests;
