//! Stage 2 (default, `auto`): a terrain mask from the cues a camera and a
//! rover have, instead of the paper's histogram peak ([`crate::mask`]).
//!
//! Inputs: the 8-bit gray frame, its band-passed image ([`crate::bandpass`],
//! gray levels), and per frame the optional [`FrameCues`]: the colour image
//! (same size) and the [`Horizon`] line computed from the intrinsics and the
//! MEASURED roll and pitch ([`Horizon::from_camera`]). Output: a binary mask
//! (one byte per pixel, row-major, 1 inside) of the pixels that may be snow
//! ground, and the per-cue block images for display ([`CueMaps`]).
//!
//! The cues are evaluated on square blocks of `block_px` pixels (4 px at
//! 640 wide), so the mask costs well under a millisecond; a block is kept when
//! every cue holds:
//!
//! * **Brightness** (gray or colour): snow is the brightest broad surface of
//!   a snow scene; trees, rock and shadowed objects are dark (snow is bright
//!   in the visible band, the basis of snow-cover mapping: D. K. Hall,
//!   G. A. Riggs, V. V. Salomonson, "Development of methods for mapping global
//!   snow cover using MODIS data", Remote Sens. Environ. 54, 1995). The gray
//!   level is averaged over the texture window (so the dark bands of
//!   striations average with the light ones) and compared with two
//!   references: the mean brightness of the textured blocks within
//!   `reference_radius_blocks` (local, so a lighting gradient over the snow
//!   does not count as dark; smooth sky is left out of the reference), below
//!   `local_dark_fraction` of which a block is dark (a rock on snow), and the
//!   frame's 99th-percentile gray level, below `dark_fraction` of which a
//!   block is dark whatever its neighbours (a forest).
//! * **Colour** (only when the RGB image is given): snow is unsaturated (it
//!   reflects all visible wavelengths almost equally), blue sky, vegetation
//!   and coloured objects are not. A block whose HSV saturation
//!   (max − min)/max of its mean colour exceeds `max_saturation` is not snow
//!   (A. R. Smith, "Color gamut transform pairs", SIGGRAPH 1978, for HSV;
//!   the "white = low saturation, high value" rule as in e.g.
//!   R. Salvatori et al., "Snow cover monitoring with images from digital
//!   camera systems", Ital. J. Remote Sens. 43, 2011).
//! * **Texture energy**: the mean absolute band-pass response over a window of
//!   `texture_window_blocks` blocks. Sky, fog and clouds are smooth at the
//!   striation scale, striated snow is not (the local-energy texture measure
//!   of K. I. Laws, "Textured image segmentation", USC report 940, 1980).
//!   A block is textured when its energy is at least `min_texture` gray levels
//!   and at least `relative_texture` × the 90th percentile of the frame's
//!   block energies (so the rule follows the frame's contrast). A textured
//!   block within `smooth_margin_px` of a broad smooth region (a block whose
//!   surroundings within that margin are mostly smooth) is dropped too: the
//!   band-pass response of a skyline or a cloud's outline is texture; a
//!   smooth block amid texture is kept (a speckle below the striation
//!   scale).
//! * **Connectivity to the bottom of the frame**: the ground the rover stands
//!   on touches the bottom of a forward-looking camera's image; of the blocks
//!   that pass the brightness, colour and horizon cues only the 4-connected
//!   regions that reach the bottom block row are kept (texture is not
//!   required for the connection: the snow just in front of the camera can be
//!   smooth at the striation scale) (the ground-plane assumption of appearance-based
//!   obstacle detection, I. Ulrich, I. Nourbakhsh, "Appearance-based obstacle
//!   detection with monocular color vision", AAAI 2000). Without a horizon
//!   (a photograph) each block column is also scanned upwards, as Ulrich
//!   and Nourbakhsh scan pixel columns: from the column's lowest connected
//!   block, blocks are kept up to the first block of a barrier: a region of
//!   blocks that are not ground-like and that spans at least
//!   `barrier_min_width` of the frame's width (a dark ridge or a treeline
//!   across the view; a rock on the snow is too narrow to be one). A region
//!   that is connected to the ground only round the side, such as a cloud
//!   deck above a dark ridge that a near hill hides at one edge of the
//!   frame, is then kept only in the columns where no barrier lies between
//!   it and the column's lowest connected block. A barrier below that block
//!   does not end the column: where a wide dark object reaches the bottom
//!   of the frame (a tree at the edge that joins the ridge), the column
//!   starts above it, and a cloud there stays. The cost is ground seen
//!   beyond a barrier, so with the horizon known the scan is not applied.
//! * **Horizon** (closed loop only): a ray at or above the horizon cannot hit
//!   level ground near the rover, so every pixel above the horizon line, and
//!   within `horizon_margin_px` below it, is excluded (the horizon of a
//!   pinhole camera from its attitude: R. Hartley, A. Zisserman, "Multiple
//!   View Geometry", 2nd ed., Sec. 8.6, the vanishing line of the ground
//!   plane). The line comes from what the rover knows, never from the world.
//!
//! The kept blocks are expanded to pixels and eroded by the histogram mask's
//! square structuring element (so band-pass side lobes of excluded objects
//! stay out), like the paper's mask.
//!
//! Does not: recognise snow tracks, separate grey clouds that are textured and
//! connected to the ground below the horizon, or use more than one frame.

use crate::perspective::CameraModel;
use image::{GrayImage, RgbImage};

/// Which region mask the estimator uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MaskMode {
    /// The paper's histogram-peak mask ([`crate::mask`]).
    Paper,
    /// The cue-based terrain mask of this module (default).
    #[default]
    Auto,
}

impl MaskMode {
    /// `"paper"` or `"auto"`.
    pub fn name(self) -> &'static str {
        match self {
            MaskMode::Paper => "paper",
            MaskMode::Auto => "auto",
        }
    }

    /// Parses `"paper"` or `"auto"`.
    pub fn from_name(s: &str) -> Option<MaskMode> {
        match s {
            "paper" => Some(MaskMode::Paper),
            "auto" => Some(MaskMode::Auto),
            _ => None,
        }
    }
}

/// The horizon line in the image: `a·u + b·v + c`, with (a, b) a unit
/// vector, is the signed distance in pixels from the line, positive on the
/// ground side (below the horizon for an upright camera). Pixel coordinates
/// are continuous, u right, v down, pixel (i, j) centred at (i + 0.5, j + 0.5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Horizon {
    /// Coefficient of u.
    pub a: f64,
    /// Coefficient of v.
    pub b: f64,
    /// Constant, pixels.
    pub c: f64,
}

impl Horizon {
    /// The horizon of a camera with known intrinsics and attitude: the image
    /// of the rays with zero world-vertical component. A ray through pixel
    /// (u, v) has camera direction `((u − c_x)/f_x, (v − c_y)/f_y, 1)`; its
    /// world z is linear in (u, v), and the ground side is where it is
    /// negative. `None` for a camera looking straight up or down (no horizon
    /// in the image plane at finite distance) or non-finite input.
    pub fn from_camera(model: &CameraModel) -> Option<Horizon> {
        let r = model.world_from_camera;
        // World z of the camera axes: the third components of R's columns.
        let (zx, zy, zz) = (r.x_axis.z, r.y_axis.z, r.z_axis.z);
        // z(u, v) = zx (u − cx)/fx + zy (v − cy)/fy + zz; ground side is −z.
        let a = -zx / model.fx_px;
        let b = -zy / model.fy_px;
        let c = -(zz - zx * model.cx_px / model.fx_px - zy * model.cy_px / model.fy_px);
        let n = a.hypot(b);
        if !(n.is_finite() && c.is_finite()) || n < 1e-12 {
            return None;
        }
        Some(Horizon {
            a: a / n,
            b: b / n,
            c: c / n,
        })
    }

    /// Signed distance of (u, v) from the line, pixels, positive on the ground
    /// side.
    pub fn ground_side_px(&self, u_px: f64, v_px: f64) -> f64 {
        self.a * u_px + self.b * v_px + self.c
    }
}

/// What a frame comes with besides its gray pixels. Both are optional:
/// `sim vision` on a photograph has the colour but no attitude, the closed
/// loop has the attitude (hence the horizon) and a gray frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameCues<'a> {
    /// The colour image, same size as the gray frame (ignored otherwise).
    pub rgb: Option<&'a RgbImage>,
    /// The horizon line from the measured attitude.
    pub horizon: Option<Horizon>,
}

/// Parameters of the cue-based terrain mask.
#[derive(Clone, Debug, PartialEq)]
pub struct TerrainMaskParams {
    /// Block size for the cues, pixels (at least 1).
    pub block_px: usize,
    /// Blocks darker than this fraction of the frame's 99th-percentile gray
    /// level are not snow.
    pub dark_fraction: f64,
    /// Blocks darker than this fraction of the mean brightness of the
    /// textured blocks within `reference_radius_blocks` are not snow.
    pub local_dark_fraction: f64,
    /// Radius of the local brightness reference, blocks.
    pub reference_radius_blocks: usize,
    /// Blocks whose mean colour has an HSV saturation above this are not snow
    /// (colour input only).
    pub max_saturation: f64,
    /// Side of the square window of the texture energy, blocks.
    pub texture_window_blocks: usize,
    /// Absolute floor of the texture energy, mean |band-pass| in gray levels.
    pub min_texture: f64,
    /// Relative floor of the texture energy, fraction of the frame's 90th
    /// percentile of block energies.
    pub relative_texture: f64,
    /// Blocks closer than this to a smooth block are not kept either,
    /// pixels: the band-pass response of a smooth region's outline reaches
    /// about 2 σ_high into its neighbours.
    pub smooth_margin_px: f64,
    /// Keep only regions 4-connected to the bottom block row.
    pub require_bottom_connected: bool,
    /// Without a horizon, also keep in each block column only the run of
    /// ground blocks that starts at the column's lowest bottom-connected
    /// block and ends at the first barrier block (the column scan of the
    /// module doc). Ignored when the horizon is given: the horizon cue then
    /// bounds the ground.
    pub column_scan_without_horizon: bool,
    /// A non-ground region is a barrier to the column scan when it spans at
    /// least this fraction of the frame's width (a ridge or a treeline; a
    /// rock on the snow is not), in [0, 1].
    pub barrier_min_width: f64,
    /// Pixels closer than this below the horizon are excluded too, pixels.
    pub horizon_margin_px: f64,
}

impl TerrainMaskParams {
    /// Defaults for a `width`-pixel-wide image: blocks of width/160 (4 px at
    /// 640), a texture window of 4 blocks (16 px at 640, about the period of
    /// mid-range striations).
    pub fn for_size(width: u32, _height: u32) -> Self {
        Self {
            block_px: ((width as f64 / 160.0).round() as usize).max(1),
            dark_fraction: 0.25,
            local_dark_fraction: 0.7,
            reference_radius_blocks: 16,
            max_saturation: 0.25,
            texture_window_blocks: 4,
            min_texture: 0.6,
            relative_texture: 0.1,
            smooth_margin_px: width as f64 * 0.02,
            require_bottom_connected: true,
            column_scan_without_horizon: true,
            barrier_min_width: 0.125,
            horizon_margin_px: 0.0,
        }
    }
}

impl Default for TerrainMaskParams {
    fn default() -> Self {
        Self::for_size(640, 480)
    }
}

/// Per-block cue images for display: 255 where the cue holds, 0 where it
/// rejects, at full image size.
#[derive(Clone, Debug)]
pub struct CueMaps {
    /// Brightness (and colour, when given).
    pub colour: GrayImage,
    /// Texture energy above the floor.
    pub texture: GrayImage,
    /// Below the horizon (all 255 without a horizon).
    pub horizon: GrayImage,
    /// Connected to the bottom of the frame through blocks that pass the
    /// brightness, colour and horizon cues.
    pub connected: GrayImage,
}

/// The terrain mask of one frame: see the module doc. `bp` is the band-passed
/// image (`w·h` values). Returns the mask (before erosion), the gray level
/// below which blocks count as dark, and the cue maps if `want_maps`.
pub fn terrain_mask(
    gray: &GrayImage,
    bp: &[f32],
    cues: &FrameCues,
    params: &TerrainMaskParams,
    want_maps: bool,
) -> (Vec<u8>, u8, Option<CueMaps>) {
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    if w == 0 || h == 0 || bp.len() != w * h {
        let maps = want_maps.then(|| blank_maps(gray.width(), gray.height()));
        return (vec![0; w * h], 0, maps);
    }
    let b = params.block_px.clamp(1, w.max(h));
    let (bw, bh) = (w.div_ceil(b), h.div_ceil(b));
    let nb = bw * bh;
    // Block sums: gray, |band-pass|, colour channels; and pixel counts.
    let mut s_gray = vec![0u32; nb];
    let mut s_energy = vec![0f32; nb];
    let mut count = vec![0u32; nb];
    let g = gray.as_raw();
    for (y, (row, brow)) in g.chunks_exact(w).zip(bp.chunks_exact(w)).enumerate() {
        let blocks = (y / b) * bw..(y / b + 1) * bw;
        let cells = s_gray[blocks.clone()]
            .iter_mut()
            .zip(&mut s_energy[blocks.clone()])
            .zip(&mut count[blocks]);
        for (((sg, se), n), (gc, ec)) in cells.zip(row.chunks(b).zip(brow.chunks(b))) {
            *sg += gc.iter().map(|&v| v as u32).sum::<u32>();
            *se += ec.iter().map(|v| v.abs()).sum::<f32>();
            *n += gc.len() as u32;
        }
    }
    let rgb = cues
        .rgb
        .filter(|im| im.width() as usize == w && im.height() as usize == h);
    // Colour sums, three per block (empty without colour).
    let mut s_rgb = Vec::new();
    if let Some(im) = rgb {
        s_rgb = crate::scratch::filled(3 * nb, 0u32);
        for (y, row) in im.as_raw().chunks_exact(3 * w).enumerate() {
            let blocks = &mut s_rgb[3 * (y / b) * bw..3 * (y / b + 1) * bw];
            for (acc, c) in blocks.chunks_exact_mut(3).zip(row.chunks(3 * b)) {
                let (mut r, mut gg, mut bb) = (0u32, 0u32, 0u32);
                for px in c.chunks_exact(3) {
                    r += px[0] as u32;
                    gg += px[1] as u32;
                    bb += px[2] as u32;
                }
                acc[0] += r;
                acc[1] += gg;
                acc[2] += bb;
            }
        }
    }

    // Brightness reference: the 99th percentile of the gray levels.
    let mut hist = [0u64; 256];
    for &v in g {
        hist[v as usize] += 1;
    }
    let p99 = percentile_u8(&hist, 0.99);
    let dark = (params.dark_fraction.clamp(0.0, 1.0) * p99 as f64).round() as u8;

    // Texture energy: box mean of the per-block mean |band-pass|.
    let e_block: Vec<f32> = s_energy
        .iter()
        .zip(&count)
        .map(|(&s, &n)| s / n.max(1) as f32)
        .collect();
    let win = params.texture_window_blocks.max(1);
    let energy = box_mean(&e_block, bw, bh, win);
    let mut sorted: Vec<f32> = energy.clone();
    sorted.sort_by(f32::total_cmp);
    let p90 = sorted[((sorted.len() - 1) as f64 * 0.9).round() as usize] as f64;
    let e_floor = params.min_texture.max(params.relative_texture * p90);
    let textured: Vec<bool> = energy.iter().map(|&e| e as f64 >= e_floor).collect();
    // The band-pass response of a smooth region's outline (a skyline) is
    // texture too: keep a margin from every smooth block.
    let smooth: Vec<f32> = textured.iter().map(|&t| f32::from(u8::from(!t))).collect();
    let margin = (params.smooth_margin_px / b as f64).ceil().max(0.0) as usize;
    // Only broad smooth regions count (most of the blocks around are
    // smooth), not the odd smooth block inside the snow.
    let broad: Vec<f32> = box_mean(&smooth, bw, bh, 2 * margin + 1)
        .iter()
        .map(|&f| f32::from(u8::from(f >= 0.5)))
        .collect();
    let near_smooth = box_mean(&broad, bw, bh, 2 * margin + 1);
    // A smooth block amid texture (a speckle) is kept.
    let ok_texture: Vec<bool> = near_smooth.iter().map(|&n| n <= 0.0).collect();

    // Brightness over the texture window, against the local reference (the
    // brightest textured block nearby) and the global one.
    let g_block: Vec<f32> = s_gray
        .iter()
        .zip(&count)
        .map(|(&s, &n)| s as f32 / n.max(1) as f32)
        .collect();
    let bright = box_mean(&g_block, bw, bh, win);
    let textured_bright: Vec<f32> = bright
        .iter()
        .zip(&textured)
        .map(|(&v, &t)| if t { v } else { 0.0 })
        .collect();
    let is_textured: Vec<f32> = textured.iter().map(|&t| f32::from(u8::from(t))).collect();
    let span = 2 * params.reference_radius_blocks + 1;
    let sum_bright = box_mean(&textured_bright, bw, bh, span);
    let share = box_mean(&is_textured, bw, bh, span);
    // Mean brightness of the textured blocks in the window (0 if none).
    let reference: Vec<f32> = sum_bright
        .iter()
        .zip(&share)
        .map(|(&b, &t)| if t > 0.0 { b / t } else { 0.0 })
        .collect();
    let mut ok_colour = vec![false; nb];
    for (k, ok) in ok_colour.iter_mut().enumerate() {
        let v = bright[k] as f64;
        let mut keep =
            p99 > 0 && v >= dark as f64 && v >= params.local_dark_fraction * reference[k] as f64;
        if let Some(c) = s_rgb.get(3 * k..3 * k + 3) {
            let n = count[k].max(1) as f64;
            let (r, gg, bb) = (c[0] as f64 / n, c[1] as f64 / n, c[2] as f64 / n);
            let mx = r.max(gg).max(bb);
            let mn = r.min(gg).min(bb);
            let sat = if mx > 0.0 { (mx - mn) / mx } else { 0.0 };
            keep &= sat <= params.max_saturation;
        }
        *ok = keep;
    }

    // Horizon: a block is on the ground side if its centre is at least the
    // margin below the line (the pixel-level test follows below).
    let ok_horizon: Vec<bool> = (0..nb)
        .map(|k| match cues.horizon {
            None => true,
            Some(hz) => {
                let (bx, by) = (k % bw, k / bw);
                let u = ((bx * b) as f64 + ((bx + 1) * b).min(w) as f64) * 0.5;
                let v = ((by * b) as f64 + ((by + 1) * b).min(h) as f64) * 0.5;
                hz.ground_side_px(u, v) >= params.horizon_margin_px
            }
        })
        .collect();

    // Connectivity is judged on the ground-like blocks (brightness, colour,
    // horizon): the snow just in front of the rover may be smooth at the
    // striation scale; texture is required afterwards.
    let ground: Vec<bool> = (0..nb).map(|k| ok_colour[k] && ok_horizon[k]).collect();
    let mut connected = if params.require_bottom_connected {
        bottom_connected(&ground, bw, bh)
    } else {
        ground.clone()
    };
    if params.column_scan_without_horizon && cues.horizon.is_none() {
        let barrier = wide_regions(&ground, bw, bh, params.barrier_min_width);
        column_scan(&barrier, &mut connected, bw, bh);
    }
    let kept: Vec<bool> = (0..nb).map(|k| connected[k] && ok_texture[k]).collect();

    // Blocks to pixels: the first row of each block row, copied down.
    let mut mask = crate::scratch::filled(w * h, 0u8);
    for (by, rows) in mask.chunks_mut(b * w).enumerate() {
        let (first, rest) = rows.split_at_mut(w);
        for (bx, run) in first.chunks_mut(b).enumerate() {
            run.fill(u8::from(kept[by * bw + bx]));
        }
        for row in rest.chunks_mut(w) {
            row.copy_from_slice(first);
        }
    }
    if let Some(hz) = cues.horizon {
        // Exact line at pixel level (blocks are coarse).
        cut_off_ground(&mut mask, w, &hz, params.horizon_margin_px);
    }
    let maps = want_maps.then(|| CueMaps {
        colour: block_image(&ok_colour, bw, b, w, h),
        texture: block_image(&ok_texture, bw, b, w, h),
        horizon: block_image(&ok_horizon, bw, b, w, h),
        connected: block_image(&connected, bw, b, w, h),
    });
    crate::scratch::give(s_rgb);
    (mask, dark, maps)
}

/// Clears the pixels of the row-major `w`-wide `mask` that lie less than
/// `margin_px` on the ground side of `hz`. Along a row the signed distance is
/// a rounded linear function of u, hence monotone in x: the cleared pixels
/// form one run at the start or the end of the row, found by bisection on
/// the same expression, so the result is that of testing every pixel.
fn cut_off_ground(mask: &mut [u8], w: usize, hz: &Horizon, margin_px: f64) {
    if w == 0 {
        return;
    }
    let off = |x: usize, y: usize| hz.ground_side_px(x as f64 + 0.5, y as f64 + 0.5) < margin_px;
    for (y, row) in mask.chunks_mut(w).enumerate() {
        let first = off(0, y);
        match (first, off(w - 1, y)) {
            (false, false) => {}
            (true, true) => row.fill(0),
            _ => {
                // The first x whose predicate differs from x = 0's.
                let (mut lo, mut hi) = (0, w - 1);
                while hi - lo > 1 {
                    let mid = lo + (hi - lo) / 2;
                    if off(mid, y) == first {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                if first {
                    row[..hi].fill(0);
                } else {
                    row[hi..].fill(0);
                }
            }
        }
    }
}

fn blank_maps(w: u32, h: u32) -> CueMaps {
    CueMaps {
        colour: GrayImage::new(w, h),
        texture: GrayImage::new(w, h),
        horizon: GrayImage::new(w, h),
        connected: GrayImage::new(w, h),
    }
}

fn block_image(v: &[bool], bw: usize, b: usize, w: usize, h: usize) -> GrayImage {
    GrayImage::from_fn(w as u32, h as u32, |x, y| {
        image::Luma([if v[(y as usize / b) * bw + x as usize / b] {
            255
        } else {
            0
        }])
    })
}

/// The gray level at quantile `q` of a 256-bin histogram.
fn percentile_u8(hist: &[u64; 256], q: f64) -> u8 {
    let total: u64 = hist.iter().sum();
    if total == 0 {
        return 0;
    }
    let target = ((q.clamp(0.0, 1.0) * total as f64).ceil() as u64).max(1);
    let mut acc = 0;
    for (i, &c) in hist.iter().enumerate() {
        acc += c;
        if acc >= target {
            return i as u8;
        }
    }
    255
}

/// Mean over a `win`×`win` window (clipped at the borders) of a `bw`×`bh`
/// grid, by a summed-area table.
fn box_mean(v: &[f32], bw: usize, bh: usize, win: usize) -> Vec<f32> {
    if bw == 0 || bh == 0 {
        return Vec::new();
    }
    let sw = bw + 1;
    let mut sat = vec![0f64; sw * (bh + 1)];
    for (y, vrow) in v.chunks_exact(bw).take(bh).enumerate() {
        let (done, next) = sat.split_at_mut((y + 1) * sw);
        let (prev, cur) = (&done[y * sw..], &mut next[..sw]);
        for x in 0..bw {
            cur[x + 1] = vrow[x] as f64 + prev[x + 1] + cur[x] - prev[x];
        }
    }
    let (lo, hi) = (win / 2, win - win / 2);
    let cols: Vec<(usize, usize)> = (0..bw)
        .map(|x| (x.saturating_sub(lo), (x + hi).min(bw)))
        .collect();
    let mut out = vec![0f32; bw * bh];
    for (y, orow) in out.chunks_exact_mut(bw).enumerate() {
        let (y0, y1) = (y.saturating_sub(lo), (y + hi).min(bh));
        let (r0, r1) = (&sat[y0 * sw..(y0 + 1) * sw], &sat[y1 * sw..(y1 + 1) * sw]);
        for (o, &(x0, x1)) in orow.iter_mut().zip(&cols) {
            let s = r1[x1] - r0[x1] - r1[x0] + r0[x0];
            *o = (s / ((y1 - y0) * (x1 - x0)) as f64) as f32;
        }
    }
    out
}

/// The blocks that are not `ground` and belong to a 4-connected region of
/// such blocks spanning at least `min_width` of the `bw` block columns.
fn wide_regions(ground: &[bool], bw: usize, bh: usize, min_width: f64) -> Vec<bool> {
    let mut seen = vec![false; ground.len()];
    let mut wide = vec![false; ground.len()];
    // Less a rounding slack, so that e.g. 0.07 of 100 columns asks for 7.
    let need = (min_width.clamp(0.0, 1.0) * bw as f64 - 1e-9).ceil() as usize;
    let mut stack = Vec::new();
    let mut members = Vec::new();
    for start in 0..ground.len() {
        if ground[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        members.clear();
        let (mut x0, mut x1) = (usize::MAX, 0);
        while let Some(k) = stack.pop() {
            members.push(k);
            let x = k % bw;
            (x0, x1) = (x0.min(x), x1.max(x));
            neighbours4(k, bw, bh, |j| {
                if !ground[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            });
        }
        if x1 + 1 - x0 >= need.max(1) {
            for &k in &members {
                wide[k] = true;
            }
        }
    }
    wide
}

/// Keeps, in each column of `kept`, only the blocks from the column's
/// lowest kept block up to its first `barrier` block above that: everything
/// from the barrier up is dropped.
fn column_scan(barrier: &[bool], kept: &mut [bool], bw: usize, bh: usize) {
    for x in 0..bw {
        let mut started = false;
        let mut ended = false;
        for y in (0..bh).rev() {
            let k = y * bw + x;
            if ended {
                kept[k] = false;
            } else if started {
                if barrier[k] {
                    ended = true;
                    kept[k] = false;
                }
            } else if kept[k] {
                started = true;
            }
        }
    }
}

/// The cells of `cand` 4-connected (through candidate cells) to the bottom row.
fn bottom_connected(cand: &[bool], bw: usize, bh: usize) -> Vec<bool> {
    let mut kept = vec![false; cand.len()];
    if bh == 0 {
        return kept;
    }
    let mut stack: Vec<usize> = ((bh - 1) * bw..bh * bw).filter(|&k| cand[k]).collect();
    for &k in &stack {
        kept[k] = true;
    }
    while let Some(k) = stack.pop() {
        neighbours4(k, bw, bh, |j| {
            if cand[j] && !kept[j] {
                kept[j] = true;
                stack.push(j);
            }
        });
    }
    kept
}

/// Calls `visit` with each 4-neighbour of cell `k` of a `bw`×`bh` grid.
fn neighbours4(k: usize, bw: usize, bh: usize, mut visit: impl FnMut(usize)) {
    let (x, y) = (k % bw, k / bw);
    if x > 0 {
        visit(k - 1);
    }
    if x + 1 < bw {
        visit(k + 1);
    }
    if y > 0 {
        visit(k - bw);
    }
    if y + 1 < bh {
        visit(k + bw);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w`×`h` gray frame with gray level `level(x, y)` and its band-pass.
    fn frame_and_bandpass(
        w: usize,
        h: usize,
        level: impl Fn(usize, usize) -> f64,
    ) -> (GrayImage, Vec<f32>) {
        let gray = GrayImage::from_fn(w as u32, h as u32, |x, y| {
            image::Luma([level(x as usize, y as usize) as u8])
        });
        let bp = crate::bandpass::dog(
            gray.as_raw(),
            w,
            h,
            &crate::BandPassParams::for_size(w as u32, h as u32),
        );
        (gray, bp)
    }

    #[test]
    fn horizon_of_a_level_camera_is_the_principal_row() {
        let m = CameraModel::from_attitude(500.0, 500.0, 320.0, 240.0, 0.0, 0.0, 0.0);
        let hz = Horizon::from_camera(&m).expect("horizon");
        assert!(hz.ground_side_px(100.0, 240.0).abs() < 1e-9);
        assert!(hz.ground_side_px(100.0, 300.0) > 59.0);
        assert!(hz.ground_side_px(100.0, 100.0) < 0.0);
        // Pitched down by p: the horizon rises by f·tan p.
        let p = 0.2f64;
        let m = CameraModel::from_attitude(500.0, 500.0, 320.0, 240.0, p, 0.0, 0.0);
        let hz = Horizon::from_camera(&m).expect("horizon");
        let v_h = 240.0 - 500.0 * p.tan();
        assert!(hz.ground_side_px(320.0, v_h).abs() < 1e-6, "{hz:?}");
        // Rolled: the horizon is no longer an image row.
        let m = CameraModel::from_attitude(500.0, 500.0, 320.0, 240.0, 0.0, 0.2, 0.0);
        let hz = Horizon::from_camera(&m).expect("horizon");
        assert!(hz.a.abs() > 0.1, "{hz:?}");
        // Straight down: no horizon.
        let m = CameraModel::from_attitude(
            500.0,
            500.0,
            320.0,
            240.0,
            std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
        );
        assert!(Horizon::from_camera(&m).is_none_or(|h| h.ground_side_px(320.0, 0.0) > 1e3));
    }

    #[test]
    fn mask_keeps_textured_bright_ground_and_drops_smooth_sky_and_dark_blocks() {
        let (w, h) = (160usize, 120usize);
        // Top third smooth bright sky, bottom striated snow, a dark rock.
        let (gray, bp) = frame_and_bandpass(w, h, |x, y| {
            if y < 40 {
                230.0
            } else if (60..80).contains(&x) && (70..90).contains(&y) {
                40.0
            } else {
                170.0 + 30.0 * ((y as f64) * 0.6).sin()
            }
        });
        let p = TerrainMaskParams::for_size(w as u32, h as u32);
        let (m, _, maps) = terrain_mask(&gray, &bp, &FrameCues::default(), &p, true);
        let at = |x: usize, y: usize| m[y * w + x];
        assert_eq!(at(80, 10), 0, "sky kept");
        assert_eq!(at(70, 80), 0, "rock kept");
        assert_eq!(at(20, 110), 1, "snow dropped");
        assert_eq!(at(140, 60), 1, "snow dropped");
        let maps = maps.expect("maps");
        assert_eq!(maps.connected.dimensions(), (w as u32, h as u32));
        // A horizon at v = 60 removes everything above it.
        let hz = Horizon {
            a: 0.0,
            b: 1.0,
            c: -60.0,
        };
        let cues = FrameCues {
            rgb: None,
            horizon: Some(hz),
        };
        let (m, _, _) = terrain_mask(&gray, &bp, &cues, &p, false);
        assert!(m[..60 * w].iter().all(|&v| v == 0));
        assert_eq!(m[110 * w + 20], 1);
        // Blue colour is rejected.
        let rgb = RgbImage::from_fn(w as u32, h as u32, |x, y| {
            let g = gray.get_pixel(x, y).0[0];
            if x < 80 {
                image::Rgb([g / 2, g / 2, g])
            } else {
                image::Rgb([g, g, g])
            }
        });
        let cues = FrameCues {
            rgb: Some(&rgb),
            horizon: None,
        };
        let (m, _, _) = terrain_mask(&gray, &bp, &cues, &p, false);
        assert_eq!(m[110 * w + 20], 0);
        assert_eq!(m[110 * w + 140], 1);
    }

    #[test]
    fn horizon_cut_matches_the_per_pixel_test() {
        let (w, h) = (97usize, 61usize);
        // A mask with holes, so a wrong run also shows on zeros.
        let start: Vec<u8> = (0..w * h).map(|i| u8::from((i * 7919) % 13 != 0)).collect();
        let (mut cut_rows, mut cleared) = (0, 0);
        for k in 0..80 {
            // Lines of every tilt and both ground sides; with k % 7 == 3 the
            // line passes through the frame's centre pixel.
            let t = k as f64 * std::f64::consts::PI / 40.0;
            let hz = Horizon {
                a: t.sin(),
                b: t.cos(),
                c: -(t.sin() * 48.5 + t.cos() * 30.5) + (k % 7) as f64 - 3.0,
            };
            let margin = 0.5 * (k % 3) as f64;
            let mut m = start.clone();
            cut_off_ground(&mut m, w, &hz, margin);
            for y in 0..h {
                let mut seen = (false, false);
                for x in 0..w {
                    let i = y * w + x;
                    let off = hz.ground_side_px(x as f64 + 0.5, y as f64 + 0.5) < margin;
                    let want = if off { 0 } else { start[i] };
                    assert_eq!(m[i], want, "line {k}: pixel ({x}, {y})");
                    cleared += usize::from(off && start[i] != 0);
                    if off {
                        seen.0 = true;
                    } else {
                        seen.1 = true;
                    }
                }
                cut_rows += usize::from(seen.0 && seen.1);
            }
        }
        assert!(
            cut_rows > 1000 && cleared > 50_000,
            "{cut_rows} rows cross a line, {cleared} pixels cleared"
        );
    }

    #[test]
    fn column_scan_stops_at_a_wide_dark_band_but_not_at_a_rock() {
        let (w, h) = (160usize, 120usize);
        // Striated bright texture everywhere (clouds above, snow below), a
        // dark ridge across columns 40..160 at rows 40..50 (a near hill
        // hides its left end), and a small dark rock at 60..76 x 80..92.
        let (gray, bp) = frame_and_bandpass(w, h, |x, y| {
            if (40..50).contains(&y) && x >= 40 || (60..76).contains(&x) && (80..92).contains(&y) {
                40.0
            } else {
                170.0 + 30.0 * ((y as f64) * 0.6).sin()
            }
        });
        let p = TerrainMaskParams::for_size(w as u32, h as u32);
        let (m, _, _) = terrain_mask(&gray, &bp, &FrameCues::default(), &p, false);
        let at = |x: usize, y: usize| m[y * w + x];
        // Connected round the ridge's left end, but cut off above it.
        assert_eq!(at(120, 20), 0, "cloud above the ridge kept");
        assert_eq!(at(10, 20), 1, "texture above the hidden end dropped");
        // The rock is no barrier: the snow beyond it stays.
        assert_eq!(at(68, 70), 1, "snow beyond the rock dropped");
        assert_eq!(at(68, 86), 0, "rock kept");
        // Without the scan the cloud is kept (connected round the side).
        let off = TerrainMaskParams {
            column_scan_without_horizon: false,
            ..p.clone()
        };
        let (m, _, _) = terrain_mask(&gray, &bp, &FrameCues::default(), &off, false);
        assert_eq!(m[20 * w + 120], 1, "cloud not connected round the side");
        // A barrier must span `barrier_min_width` of the frame: the ridge
        // spans 3/4 of it, so at 0.8 it no longer counts.
        let narrow = TerrainMaskParams {
            barrier_min_width: 0.8,
            ..p
        };
        let (m, _, _) = terrain_mask(&gray, &bp, &FrameCues::default(), &narrow, false);
        assert_eq!(
            m[20 * w + 120],
            1,
            "a ridge of 3/4 the width is a barrier at 0.8"
        );
    }

    #[test]
    fn degenerate_inputs_give_empty_masks() {
        for (w, h) in [(0u32, 0u32), (1, 1), (3, 2)] {
            let g = GrayImage::new(w, h);
            let bp = vec![0f32; (w * h) as usize];
            let (m, _, maps) = terrain_mask(
                &g,
                &bp,
                &FrameCues::default(),
                &TerrainMaskParams::default(),
                true,
            );
            assert_eq!(m.len(), (w * h) as usize);
            assert!(m.iter().all(|&v| v == 0));
            assert!(maps.is_some());
        }
    }
}
