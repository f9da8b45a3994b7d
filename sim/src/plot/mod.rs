//! PNG plots for the simulator's outputs, drawn with tiny-skia and an 8x8 bitmap font.
//!
//! Purpose: reproduce the paper's figures as real scientific plots (white background,
//! black framed axes, inward ticks, tick labels, axis labels, title, legend):
//! - [`map_png`]: Fig. 4a, a top-down elevation map (shaded relief plus contour
//!   lines from marching squares) with rover paths, start (circle) and end (cross)
//!   of every path, extra labelled markers, a colour bar and a legend, equal aspect.
//! - [`scatter_png`]: Fig. 5, slope estimate (y) against ground truth (x) in degrees
//!   with the identity line (dashed), a best-fit line and a text legend.
//! - [`xy_png`]: generic x-y line / point plot with "nice" 1-2-5 ticks.
//! - [`draw_text_rgb`], [`draw_line_rgb`]: annotate an existing RGB8 image (Fig. 4c).
//!
//! Inputs and frames: map coordinates are world metres, x east to the right, y north
//! up. A [`HeightMap`] is node based: sample `heights_m[iy * nx + ix]` sits at
//! `(ix * cell_m, iy * cell_m)`, so the map covers `[0, (nx-1) cell_m] x [0, (ny-1) cell_m]`
//! and `iy = 0` is the southern (bottom) row. Scatter inputs are degrees. Pixel
//! coordinates (text, lines on RGB images) are image pixels, x right, y down,
//! pixel (i, j) covering `[i, i+1) x [j, j+1)`.
//! Outputs are encoded PNG bytes (RGBA8, opaque) or in-place edits of RGB8 buffers.
//!
//! Bad input policy: nothing here panics on input. Non-finite points are skipped
//! (a non-finite point breaks a polyline into pieces); non-finite heights are drawn
//! as "no data" grey and contours pass around them. A plot with no finite data at
//! all is an error ([`PlotError::NoData`]), except [`xy_png`] when both ranges are
//! given, which then draws empty axes. Zero or huge image sizes are
//! [`PlotError::BadSize`].
//!
//! Deliberately not done: file IO (callers write the bytes), vector fonts,
//! anti-aliased text (glyphs are crisp pixel blocks, scaled 1-3x), log axes,
//! automatic contour labels along the lines (a colour bar carries the levels).
//! Output is deterministic: no hash-map iteration order reaches the drawing.
//!
//! References: marching squares (W. E. Lorensen and H. E. Cline, "Marching cubes",
//! SIGGRAPH 1987, in its 2-D form, saddles resolved by the cell-centre mean);
//! "nice" tick steps (P. S. Heckbert, "Nice numbers for graph labels",
//! Graphics Gems, 1990); hill shading (B. K. P. Horn, "Hill shading and the
//! reflectance map", Proc. IEEE 69(1), 1981, Lambertian form); colours from the
//! Tableau 10 palette.

use std::collections::HashMap;

use font8x8::UnicodeFonts;
use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Mask, Paint, Path, PathBuilder, Pixmap,
    PremultipliedColorU8, Rect, Stroke, StrokeDash, Transform,
};

// ---------------------------------------------------------------------------
// Public types
// ---------------------------------------------------------------------------

/// An opaque 8-bit sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// Black.
    pub const BLACK: Rgb = Rgb(0, 0, 0);
    /// White.
    pub const WHITE: Rgb = Rgb(255, 255, 255);
    /// Red, for highlights.
    pub const RED: Rgb = Rgb(214, 39, 40);
    /// Yellow, readable on dark camera frames.
    pub const YELLOW: Rgb = Rgb(255, 230, 0);
    /// Mid grey.
    pub const GREY: Rgb = Rgb(127, 127, 127);
}

/// Ten distinct colours (Tableau 10) for paths and series: use `PALETTE[i % 10]`.
pub const PALETTE: [Rgb; 10] = [
    Rgb(31, 119, 180),  // blue
    Rgb(255, 127, 14),  // orange
    Rgb(44, 160, 44),   // green
    Rgb(214, 39, 40),   // red
    Rgb(148, 103, 189), // purple
    Rgb(140, 86, 75),   // brown
    Rgb(227, 119, 194), // pink
    Rgb(127, 127, 127), // grey
    Rgb(188, 189, 34),  // olive
    Rgb(23, 190, 207),  // cyan
];

/// A regular grid of terrain heights for [`map_png`].
///
/// Node based: `heights_m[iy * nx + ix]` is the height at world
/// `(ix * cell_m, iy * cell_m)` metres; `iy = 0` is the southern (bottom) row and
/// x grows east (to the right). Needs `nx, ny >= 2` and `heights_m.len() == nx * ny`.
#[derive(Debug, Clone, Copy)]
pub struct HeightMap<'a> {
    /// Number of nodes along x (east).
    pub nx: usize,
    /// Number of nodes along y (north).
    pub ny: usize,
    /// Node spacing, metres.
    pub cell_m: f64,
    /// Heights, metres, row-major with `iy` the row.
    pub heights_m: &'a [f64],
}

/// One rover path for [`map_png`]: world x/y in metres.
#[derive(Debug, Clone)]
pub struct PathSeries {
    /// Legend text, e.g. "trial 1".
    pub label: String,
    /// Line colour (see [`PALETTE`]).
    pub color: Rgb,
    /// Points `[x_m, y_m]` in world metres; non-finite points break the line.
    pub xy_m: Vec<[f64; 2]>,
}

/// A labelled point of interest on the map (goal, waypoint, ...), drawn as a diamond.
#[derive(Debug, Clone)]
pub struct Marker {
    /// Text drawn next to the marker and in the legend.
    pub label: String,
    /// Position `[x_m, y_m]`, world metres.
    pub xy_m: [f64; 2],
    /// Fill colour.
    pub color: Rgb,
}

/// One series of [`xy_png`].
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text; an empty label leaves the series out of the legend.
    pub label: String,
    /// Colour (see [`PALETTE`]).
    pub color: Rgb,
    /// Points `[x, y]` in data units; non-finite points are skipped (and break lines).
    pub points: Vec<[f64; 2]>,
    /// How the points are drawn.
    pub style: Style,
}

/// Drawing style of a [`Series`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Polyline through the points in order.
    Line,
    /// A filled circle at every point.
    Points,
    /// Both.
    LinePoints,
}

/// One closed ring or open line of a contour level, from [`contour_lines`].
#[derive(Debug, Clone, PartialEq)]
pub struct Contour {
    /// The height of this contour, metres.
    pub level_m: f64,
    /// True when the line closes on itself; then the first point is repeated last.
    pub closed: bool,
    /// Points `[x_m, y_m]` in world metres (same frame as [`HeightMap`]).
    pub xy_m: Vec<[f64; 2]>,
}

/// Errors of the plotting functions.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Requested image is empty, too small for the decorations, or above
    /// [`MAX_SIDE_PX`] on a side.
    #[error("bad image size {width_px}x{height_px} px (each side must be {MIN_SIDE_PX}..={MAX_SIDE_PX})")]
    BadSize {
        /// Width asked for or derived.
        width_px: u32,
        /// Height asked for or derived.
        height_px: u32,
    },
    /// No finite data point to plot (and no fixed ranges to draw empty axes).
    #[error("no finite data to plot")]
    NoData,
    /// Two inputs that must pair up have different lengths.
    #[error("{what}: lengths differ ({a} vs {b})")]
    LengthMismatch {
        /// Which inputs.
        what: &'static str,
        /// First length.
        a: usize,
        /// Second length.
        b: usize,
    },
    /// The height map is malformed (sizes, cell size, or no finite height).
    #[error("bad height map: {0}")]
    BadMap(String),
    /// A fixed axis range is not finite or not increasing.
    #[error("bad {axis} range ({lo}, {hi}): must be finite with lo < hi")]
    BadRange {
        /// "x" or "y".
        axis: &'static str,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// PNG encoding failed inside tiny-skia.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
}

/// Largest image side accepted, pixels.
pub const MAX_SIDE_PX: u32 = 8192;
/// Smallest image side accepted by the plot functions, pixels.
pub const MIN_SIDE_PX: u32 = 120;
/// Size of the image made by [`scatter_png`], pixels.
pub const SCATTER_SIZE_PX: u32 = 720;
/// Glyph cell of the bitmap font at scale 1, pixels (glyphs are 8x8).
pub const GLYPH_PX: u32 = 8;

// ---------------------------------------------------------------------------
// Text
// ---------------------------------------------------------------------------

/// The 8 rows (bit 0 = leftmost pixel) of a character; unknown characters draw as '?'.
fn glyph(c: char) -> [u8; 8] {
    font8x8::BASIC_FONTS
        .get(c)
        .or_else(|| font8x8::LATIN_FONTS.get(c))
        .or_else(|| font8x8::GREEK_FONTS.get(c))
        .or_else(|| font8x8::BASIC_FONTS.get('?'))
        .unwrap_or([0; 8])
}

/// Width in pixels of `text` drawn at `scale` (every glyph advances `8 * scale`).
pub fn text_width_px(text: &str, scale: u32) -> u32 {
    let n = u32::try_from(text.chars().count()).unwrap_or(u32::MAX);
    n.saturating_mul(GLYPH_PX.saturating_mul(scale.max(1)))
}

/// Calls `put(x, y)` for every lit pixel of `text`.
///
/// Upright (`vertical = false`): `(x, y)` is the top-left corner, text runs right.
/// Vertical: the text is turned 90 degrees counter-clockwise and reads bottom to
/// top; `(x, y)` is the bottom-left corner of the turned block, which covers
/// `[x, x + 8 scale) x [y - width, y)`.
fn for_text_pixels(
    x: i32,
    y: i32,
    text: &str,
    scale: u32,
    vertical: bool,
    mut put: impl FnMut(i64, i64),
) {
    let s = i64::from(scale.clamp(1, 16));
    let (x, y) = (i64::from(x), i64::from(y));
    for (k, c) in text.chars().enumerate() {
        let rows = glyph(c);
        let base = (k as i64) * 8 * s;
        for (gy, row) in rows.iter().enumerate() {
            for gx in 0..8 {
                if row & (1 << gx) == 0 {
                    continue;
                }
                for dy in 0..s {
                    for dx in 0..s {
                        let u = base + (gx as i64) * s + dx; // along the text
                        let v = (gy as i64) * s + dy; // down the glyph
                        if vertical {
                            put(x + v, y - 1 - u);
                        } else {
                            put(x + u, y + v);
                        }
                    }
                }
            }
        }
    }
}

fn put_pixmap_px(pixmap: &mut Pixmap, x: i64, y: i64, c: PremultipliedColorU8) {
    let (w, h) = (i64::from(pixmap.width()), i64::from(pixmap.height()));
    if x < 0 || y < 0 || x >= w || y >= h {
        return;
    }
    let idx = (y * w + x) as usize;
    if let Some(p) = pixmap.pixels_mut().get_mut(idx) {
        *p = c;
    }
}

fn opaque(color: Rgb) -> PremultipliedColorU8 {
    PremultipliedColorU8::from_rgba(color.0, color.1, color.2, 255)
        .unwrap_or(PremultipliedColorU8::TRANSPARENT)
}

/// Draws `text` with its top-left corner at pixel `(x, y)`, glyphs scaled by
/// `scale` (1 = 8 px tall); clipped at the image border.
pub fn draw_text(pixmap: &mut Pixmap, x: i32, y: i32, text: &str, scale: u32, color: Rgb) {
    let c = opaque(color);
    for_text_pixels(x, y, text, scale, false, |px, py| {
        put_pixmap_px(pixmap, px, py, c)
    });
}

/// Draws `text` turned 90 degrees counter-clockwise (reading bottom to top, as a
/// y-axis label); `(x, y)` is the bottom-left corner of the turned block, which
/// covers `[x, x + 8 scale) x [y - text_width_px, y)`.
pub fn draw_text_vertical(pixmap: &mut Pixmap, x: i32, y: i32, text: &str, scale: u32, color: Rgb) {
    let c = opaque(color);
    for_text_pixels(x, y, text, scale, true, |px, py| {
        put_pixmap_px(pixmap, px, py, c)
    });
}

/// Draws `text` onto an RGB8 image (`rgb.len() >= width * height * 3`, row-major,
/// 3 bytes per pixel) with its top-left corner at `(x, y)`, scale 1-16, with a
/// one-pixel dark (or light, for dark text) outline so it reads on any background.
/// Does nothing if the buffer is smaller than `width * height * 3`.
#[allow(clippy::too_many_arguments)] // the signature the glue code calls
pub fn draw_text_rgb(
    rgb: &mut [u8],
    width: u32,
    height: u32,
    x: i32,
    y: i32,
    text: &str,
    scale: u32,
    color: Rgb,
) {
    let (w, h) = (i64::from(width), i64::from(height));
    if (rgb.len() as u64) < (width as u64) * (height as u64) * 3 {
        return;
    }
    let luma = 299 * u32::from(color.0) + 587 * u32::from(color.1) + 114 * u32::from(color.2);
    let halo = if luma > 128_000 {
        Rgb(0, 0, 0)
    } else {
        Rgb(255, 255, 255)
    };
    let mut put = |px: i64, py: i64, c: Rgb| {
        if px < 0 || py < 0 || px >= w || py >= h {
            return;
        }
        let i = ((py * w + px) * 3) as usize;
        if let Some(p) = rgb.get_mut(i..i + 3) {
            p.copy_from_slice(&[c.0, c.1, c.2]);
        }
    };
    for (ox, oy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
        for_text_pixels(x + ox, y + oy, text, scale, false, |px, py| {
            put(px, py, halo)
        });
    }
    for_text_pixels(x, y, text, scale, false, |px, py| put(px, py, color));
}

/// Draws an anti-aliased line segment from `a` to `b` (pixel coordinates, pixel
/// centres at `i + 0.5`) of width `thickness_px` with round ends onto an RGB8 image.
/// Does nothing on non-finite input, non-positive thickness, or a too small buffer.
pub fn draw_line_rgb(
    rgb: &mut [u8],
    width: u32,
    height: u32,
    a: [f64; 2],
    b: [f64; 2],
    thickness_px: f64,
    color: Rgb,
) {
    if (rgb.len() as u64) < (width as u64) * (height as u64) * 3 {
        return;
    }
    if !(a.iter().chain(b.iter()).all(|v| v.is_finite())
        && thickness_px.is_finite()
        && thickness_px > 0.0)
    {
        return;
    }
    let r = 0.5 * thickness_px.min(1e4);
    let (w, h) = (f64::from(width), f64::from(height));
    let x_lo = (a[0].min(b[0]) - r - 1.0).floor().clamp(0.0, w);
    let x_hi = (a[0].max(b[0]) + r + 1.0).ceil().clamp(0.0, w);
    let y_lo = (a[1].min(b[1]) - r - 1.0).floor().clamp(0.0, h);
    let y_hi = (a[1].max(b[1]) + r + 1.0).ceil().clamp(0.0, h);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let mut py = y_lo;
    while py < y_hi {
        let mut px = x_lo;
        while px < x_hi {
            let (cx, cy) = (px + 0.5, py + 0.5);
            let t = if len2 > 0.0 {
                (((cx - a[0]) * dx + (cy - a[1]) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (qx, qy) = (a[0] + t * dx - cx, a[1] + t * dy - cy);
            let d = (qx * qx + qy * qy).sqrt();
            let cover = (r + 0.5 - d).clamp(0.0, 1.0);
            if cover > 0.0 {
                let i = ((py as usize) * (width as usize) + px as usize) * 3;
                if let Some(p) = rgb.get_mut(i..i + 3) {
                    for (ch, target) in p.iter_mut().zip([color.0, color.1, color.2]) {
                        let v = f64::from(*ch) * (1.0 - cover) + f64::from(target) * cover;
                        *ch = v.round().clamp(0.0, 255.0) as u8;
                    }
                }
            }
            px += 1.0;
        }
        py += 1.0;
    }
}

// ---------------------------------------------------------------------------
// Nice numbers
// ---------------------------------------------------------------------------

/// A "nice" step (1, 2 or 5 times a power of ten) giving at most about
/// `max_ticks` intervals over `span`. Returns 1.0 for a non-finite or non-positive span.
pub fn nice_step(span: f64, max_ticks: usize) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / (max_ticks.max(1) as f64);
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = if norm <= 1.0 + 1e-9 {
        1.0
    } else if norm <= 2.0 + 1e-9 {
        2.0
    } else if norm <= 5.0 + 1e-9 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// Multiples of `step` inside `[lo, hi]` (with a tolerance of 1e-9 step), at most 1000.
pub fn ticks_with_step(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite() && step.is_finite() && step > 0.0 && hi >= lo) {
        return Vec::new();
    }
    let k0 = (lo / step - 1e-9).ceil();
    let k1 = (hi / step + 1e-9).floor();
    if !(k1 - k0).is_finite() || k1 - k0 > 1000.0 {
        return Vec::new();
    }
    let mut out = Vec::new();
    let mut k = k0;
    while k <= k1 {
        let v = k * step;
        out.push(if v.abs() < step * 1e-9 { 0.0 } else { v });
        k += 1.0;
    }
    out
}

/// Nice ticks over `[lo, hi]`: multiples of [`nice_step`]`(hi - lo, max_ticks)`.
pub fn nice_ticks(lo: f64, hi: f64, max_ticks: usize) -> Vec<f64> {
    ticks_with_step(lo, hi, nice_step(hi - lo, max_ticks))
}

/// Expands `[lo, hi]` outward to multiples of its nice step; a degenerate range
/// (lo == hi) is widened first. Non-finite input gives `(0, 1)`.
pub fn nice_range(lo: f64, hi: f64, max_ticks: usize) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let (mut lo, mut hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    if hi - lo <= f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
        let pad = if lo.abs() > 0.0 { 0.1 * lo.abs() } else { 1.0 };
        lo -= pad;
        hi += pad;
    }
    let step = nice_step(hi - lo, max_ticks);
    (
        (lo / step + 1e-9).floor() * step,
        (hi / step - 1e-9).ceil() * step,
    )
}

/// `text` cut to fit `avail_px` at `scale`, ending in ".." when cut.
fn fit_text(text: &str, scale: u32, avail_px: i32) -> String {
    if text_width_px(text, scale) as i32 <= avail_px {
        return text.to_string();
    }
    let per = (GLYPH_PX * scale.max(1)) as i32;
    let keep = usize::try_from(avail_px / per - 2).unwrap_or(0);
    let mut out: String = text.chars().take(keep).collect();
    out.push_str("..");
    out
}

/// The data extent widened by 4 % on each side (so no point sits on the frame);
/// a zero-width extent is widened as [`nice_range`] does.
fn padded_range(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    if span > f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) && span.is_finite() {
        (lo - 0.04 * span, hi + 0.04 * span)
    } else {
        nice_range(lo, hi, 8)
    }
}

/// Formats a tick value with just enough decimals for `step`.
fn format_tick(v: f64, step: f64) -> String {
    let a = v.abs().max(step.abs());
    if a >= 1e6 || (step.abs() < 1e-4 && v != 0.0) {
        return format!("{v:.1e}");
    }
    let decimals = if step > 0.0 {
        (-(step.log10() + 1e-9).floor()).max(0.0) as usize
    } else {
        0
    };
    let s = format!("{v:.decimals$}");
    // Avoid "-0" / "-0.0".
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

// ---------------------------------------------------------------------------
// Drawing helpers on a Pixmap
// ---------------------------------------------------------------------------

fn paint_of(color: Rgb, alpha: u8) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(color.0, color.1, color.2, alpha);
    p.anti_alias = true;
    p
}

fn stroke_of(width: f32, dash: Option<&[f32]>) -> Stroke {
    Stroke {
        width,
        line_cap: if dash.is_some() {
            LineCap::Butt
        } else {
            LineCap::Round
        },
        line_join: LineJoin::Round,
        dash: dash.and_then(|d| StrokeDash::new(d.to_vec(), 0.0)),
        ..Stroke::default()
    }
}

/// Keeps far-off coordinates in a range the rasteriser handles.
fn clamp_px(v: f32) -> f32 {
    v.clamp(-1.0e5, 1.0e5)
}

/// Builds a path of polylines from pixel points; `None` entries break the line.
fn polyline_path(points: impl Iterator<Item = Option<(f32, f32)>>) -> Option<Path> {
    let mut pb = PathBuilder::new();
    let mut pen_down = false;
    for p in points {
        match p {
            Some((x, y)) if x.is_finite() && y.is_finite() => {
                let (x, y) = (clamp_px(x), clamp_px(y));
                if pen_down {
                    pb.line_to(x, y);
                } else {
                    pb.move_to(x, y);
                    pen_down = true;
                }
            }
            _ => pen_down = false,
        }
    }
    pb.finish()
}

fn stroke_line(
    pm: &mut Pixmap,
    a: (f32, f32),
    b: (f32, f32),
    color: Rgb,
    width: f32,
    mask: Option<&Mask>,
) {
    if let Some(path) = polyline_path([Some(a), Some(b)].into_iter()) {
        pm.stroke_path(
            &path,
            &paint_of(color, 255),
            &stroke_of(width, None),
            Transform::identity(),
            mask,
        );
    }
}

fn fill_rect_px(pm: &mut Pixmap, x: f32, y: f32, w: f32, h: f32, color: Rgb, alpha: u8) {
    if let Some(r) = Rect::from_xywh(x, y, w, h) {
        pm.fill_rect(r, &paint_of(color, alpha), Transform::identity(), None);
    }
}

fn stroke_rect_px(pm: &mut Pixmap, x: f32, y: f32, w: f32, h: f32, color: Rgb, width: f32) {
    if let Some(r) = Rect::from_xywh(x, y, w, h) {
        let path = PathBuilder::from_rect(r);
        pm.stroke_path(
            &path,
            &paint_of(color, 255),
            &stroke_of(width, None),
            Transform::identity(),
            None,
        );
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Glyph {
    /// Filled circle with a thin dark outline.
    Dot,
    /// Hollow circle (path start).
    Ring,
    /// Diagonal cross (path end).
    Cross,
    /// Filled diamond with a black outline (map markers).
    Diamond,
}

/// Strokes `path` in `color` `width_px` wide over a black outline
/// `outline_px` wider, so markers stand out on any background.
fn stroke_with_outline(
    pm: &mut Pixmap,
    path: &Path,
    color: Rgb,
    width_px: f32,
    outline_px: f32,
    id: Transform,
    mask: Option<&Mask>,
) {
    pm.stroke_path(
        path,
        &paint_of(Rgb::BLACK, 255),
        &stroke_of(width_px + outline_px, None),
        id,
        mask,
    );
    pm.stroke_path(
        path,
        &paint_of(color, 255),
        &stroke_of(width_px, None),
        id,
        mask,
    );
}

fn draw_glyph(
    pm: &mut Pixmap,
    g: Glyph,
    (x, y): (f32, f32),
    r: f32,
    color: Rgb,
    mask: Option<&Mask>,
) {
    if !(x.is_finite() && y.is_finite()) {
        return;
    }
    let (x, y) = (clamp_px(x), clamp_px(y));
    let id = Transform::identity();
    match g {
        Glyph::Dot => {
            if let Some(c) = PathBuilder::from_circle(x, y, r) {
                pm.fill_path(&c, &paint_of(color, 200), FillRule::Winding, id, mask);
                let dark = Rgb(color.0 / 2, color.1 / 2, color.2 / 2);
                pm.stroke_path(&c, &paint_of(dark, 255), &stroke_of(0.8, None), id, mask);
            }
        }
        Glyph::Ring => {
            if let Some(c) = PathBuilder::from_circle(x, y, r) {
                pm.fill_path(&c, &paint_of(Rgb::WHITE, 255), FillRule::Winding, id, mask);
                stroke_with_outline(pm, &c, color, r * 0.55, 1.6, id, mask);
            }
        }
        Glyph::Cross => {
            let mut pb = PathBuilder::new();
            pb.move_to(x - r, y - r);
            pb.line_to(x + r, y + r);
            pb.move_to(x - r, y + r);
            pb.line_to(x + r, y - r);
            if let Some(p) = pb.finish() {
                stroke_with_outline(pm, &p, color, r * 0.6, 2.0, id, mask);
            }
        }
        Glyph::Diamond => {
            let mut pb = PathBuilder::new();
            pb.move_to(x, y - r * 1.3);
            pb.line_to(x + r, y);
            pb.line_to(x, y + r * 1.3);
            pb.line_to(x - r, y);
            pb.close();
            if let Some(p) = pb.finish() {
                pm.fill_path(&p, &paint_of(color, 255), FillRule::Winding, id, mask);
                pm.stroke_path(
                    &p,
                    &paint_of(Rgb::BLACK, 255),
                    &stroke_of(1.2, None),
                    id,
                    mask,
                );
            }
        }
    }
}

fn new_pixmap(width_px: u32, height_px: u32) -> Result<Pixmap, PlotError> {
    let bad = PlotError::BadSize {
        width_px,
        height_px,
    };
    if !(MIN_SIDE_PX..=MAX_SIDE_PX).contains(&width_px)
        || !(MIN_SIDE_PX..=MAX_SIDE_PX).contains(&height_px)
    {
        return Err(bad);
    }
    let mut pm = Pixmap::new(width_px, height_px).ok_or(bad)?;
    pm.fill(Color::WHITE);
    Ok(pm)
}

fn encode(pm: &Pixmap) -> Result<Vec<u8>, PlotError> {
    pm.encode_png()
        .map_err(|e| PlotError::Encode(e.to_string()))
}

/// A mask letting drawing through only inside the pixel rectangle.
fn clip_mask(pm: &Pixmap, f: &Frame) -> Option<Mask> {
    let mut m = Mask::new(pm.width(), pm.height())?;
    let r = Rect::from_ltrb(f.l, f.t, f.r, f.b)?;
    m.fill_path(
        &PathBuilder::from_rect(r),
        FillRule::Winding,
        false,
        Transform::identity(),
    );
    Some(m)
}

// ---------------------------------------------------------------------------
// Axes
// ---------------------------------------------------------------------------

/// Plot area in pixels (edges at integer pixel boundaries) and the data ranges it shows.
#[derive(Debug, Clone, Copy)]
struct Frame {
    l: f32,
    t: f32,
    r: f32,
    b: f32,
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Frame {
    fn px(&self, x: f64, y: f64) -> (f32, f32) {
        let fx = (x - self.x0) / (self.x1 - self.x0);
        let fy = (y - self.y0) / (self.y1 - self.y0);
        (
            self.l + (fx * f64::from(self.r - self.l)) as f32,
            self.b - (fy * f64::from(self.b - self.t)) as f32,
        )
    }
    fn px_opt(&self, p: [f64; 2]) -> Option<(f32, f32)> {
        if p[0].is_finite() && p[1].is_finite() {
            Some(self.px(p[0], p[1]))
        } else {
            None
        }
    }
}

/// Everything drawn around the plot area.
struct Decor<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    x_ticks: &'a [f64],
    y_ticks: &'a [f64],
    x_step: f64,
    y_step: f64,
    /// Text scale.
    s: u32,
    /// Image width, pixels (for fitting the title).
    img_w: u32,
}

impl Decor<'_> {
    fn ch(&self) -> i32 {
        (GLYPH_PX * self.s) as i32
    }
    fn y_tick_label_w(&self) -> i32 {
        self.y_ticks
            .iter()
            .map(|&v| text_width_px(&format_tick(v, self.y_step), self.s) as i32)
            .max()
            .unwrap_or(0)
    }
    /// Title lines and their scale: one line if it fits, else word-wrapped into
    /// two, else at a smaller scale, finally cut with "..".
    fn title_layout(&self) -> (Vec<String>, u32) {
        let avail = self.img_w as i32 - 8;
        let fits = |t: &str, sc: u32| text_width_px(t, sc) as i32 <= avail;
        for sc in (1..=self.s).rev() {
            if fits(self.title, sc) {
                return (vec![self.title.to_string()], sc);
            }
            // Two lines, split at the space that best balances their lengths.
            let chars: Vec<char> = self.title.chars().collect();
            let best = chars
                .iter()
                .enumerate()
                .filter(|(_, c)| **c == ' ')
                .map(|(i, _)| i)
                .min_by_key(|&i| i.max(chars.len() - i - 1));
            let lines: Vec<String> = match best {
                Some(i) => vec![
                    chars[..i].iter().collect::<String>().trim().to_string(),
                    chars[i + 1..].iter().collect::<String>().trim().to_string(),
                ],
                None => vec![self.title.to_string()],
            };
            if lines.len() <= 2 && lines.iter().all(|l| fits(l, sc)) {
                return (lines, sc);
            }
        }
        (vec![fit_text(self.title, 1, avail)], 1)
    }
    fn title_line_h(sc: u32) -> i32 {
        (GLYPH_PX * sc) as i32 + 4
    }
    /// Margins (left, top, right, bottom) in pixels.
    fn margins(&self) -> (i32, i32, i32, i32) {
        let ch = self.ch();
        let pad = 8 + 2 * self.s as i32;
        let left =
            pad + if self.y_label.is_empty() { 0 } else { ch + pad } + self.y_tick_label_w() + 8;
        let top = if self.title.is_empty() {
            pad + ch / 2
        } else {
            let (lines, sc) = self.title_layout();
            2 * pad + lines.len() as i32 * Self::title_line_h(sc) - 4
        };
        let bottom = 8 + ch + pad + if self.x_label.is_empty() { 0 } else { ch + pad };
        // Room for the last x tick label to stick out to the right.
        let right = pad + ch * 2;
        (left, top, right, bottom)
    }
}

fn draw_grid(pm: &mut Pixmap, f: &Frame, d: &Decor) {
    let grey = Rgb(225, 225, 225);
    for &x in d.x_ticks {
        let (px, _) = f.px(x, f.y0);
        let px = px.round() + 0.5;
        stroke_line(pm, (px, f.t), (px, f.b), grey, 1.0, None);
    }
    for &y in d.y_ticks {
        let (_, py) = f.px(f.x0, y);
        let py = py.round() - 0.5;
        stroke_line(pm, (f.l, py), (f.r, py), grey, 1.0, None);
    }
}

fn draw_decor(pm: &mut Pixmap, f: &Frame, d: &Decor) {
    let ch = d.ch();
    let tick = 4.0 + 2.0 * d.s as f32;
    let black = Rgb::BLACK;
    // Ticks on all four sides, pointing in; labels on the bottom and left.
    for &x in d.x_ticks {
        let (px, _) = f.px(x, f.y0);
        let px = px.round() + 0.5;
        stroke_line(pm, (px, f.b), (px, f.b - tick), black, 1.0, None);
        stroke_line(pm, (px, f.t), (px, f.t + tick), black, 1.0, None);
        let label = format_tick(x, d.x_step);
        let w = text_width_px(&label, d.s) as i32;
        draw_text(pm, px as i32 - w / 2, f.b as i32 + 6, &label, d.s, black);
    }
    for &y in d.y_ticks {
        let (_, py) = f.px(f.x0, y);
        let py = py.round() - 0.5;
        stroke_line(pm, (f.l, py), (f.l + tick, py), black, 1.0, None);
        stroke_line(pm, (f.r, py), (f.r - tick, py), black, 1.0, None);
        let label = format_tick(y, d.y_step);
        let w = text_width_px(&label, d.s) as i32;
        draw_text(
            pm,
            f.l as i32 - 6 - w,
            py as i32 - ch / 2,
            &label,
            d.s,
            black,
        );
    }
    // Frame just outside the data area.
    stroke_rect_px(
        pm,
        f.l - 0.5,
        f.t - 0.5,
        f.r - f.l + 1.0,
        f.b - f.t + 1.0,
        black,
        1.0,
    );
    let pad = 8 + 2 * d.s as i32;
    if !d.x_label.is_empty() {
        let w = text_width_px(d.x_label, d.s) as i32;
        let cx = ((f.l + f.r) / 2.0) as i32;
        draw_text(
            pm,
            cx - w / 2,
            f.b as i32 + 6 + ch + pad,
            d.x_label,
            d.s,
            black,
        );
    }
    if !d.y_label.is_empty() {
        let w = text_width_px(d.y_label, d.s) as i32;
        let cy = ((f.t + f.b) / 2.0) as i32;
        let x = f.l as i32 - 8 - d.y_tick_label_w() - pad - ch;
        draw_text_vertical(pm, x.max(2), cy + w / 2, d.y_label, d.s, black);
    }
    if !d.title.is_empty() {
        let (lines, ts) = d.title_layout();
        let lh = Decor::title_line_h(ts);
        let top = f.t as i32 - pad - lines.len() as i32 * lh + 4;
        for (k, line) in lines.iter().enumerate() {
            let w = text_width_px(line, ts) as i32;
            let cx = ((f.l + f.r) / 2.0) as i32;
            let x = (cx - w / 2).clamp(2, (pm.width() as i32 - w - 2).max(2));
            draw_text(pm, x, (top + k as i32 * lh).max(2), line, ts, black);
        }
    }
}

// ---------------------------------------------------------------------------
// Legend
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, Copy)]
enum Swatch {
    Line(Rgb),
    Dashed(Rgb),
    Glyph(Glyph, Rgb),
    LineGlyph(Glyph, Rgb),
    /// Text only.
    None,
}

struct LegendItem {
    swatch: Swatch,
    text: String,
}

struct Legend {
    items: Vec<LegendItem>,
    s: u32,
}

impl Legend {
    fn swatch_w(&self) -> i32 {
        10 + 10 * self.s as i32
    }
    fn row_h(&self) -> i32 {
        (GLYPH_PX * self.s) as i32 + 4 + 2 * self.s as i32
    }
    fn size(&self) -> (i32, i32) {
        let pad = 6 + self.s as i32;
        let text_w = self
            .items
            .iter()
            .map(|i| text_width_px(&i.text, self.s) as i32)
            .max()
            .unwrap_or(0);
        let any_swatch = self.items.iter().any(|i| !matches!(i.swatch, Swatch::None));
        let sw = if any_swatch { self.swatch_w() + pad } else { 0 };
        (
            2 * pad + sw + text_w,
            2 * pad + self.row_h() * self.items.len() as i32
                - (self.row_h() - (GLYPH_PX * self.s) as i32),
        )
    }
    fn draw(&self, pm: &mut Pixmap, x: i32, y: i32) {
        if self.items.is_empty() {
            return;
        }
        let (w, h) = self.size();
        fill_rect_px(pm, x as f32, y as f32, w as f32, h as f32, Rgb::WHITE, 235);
        stroke_rect_px(
            pm,
            x as f32 + 0.5,
            y as f32 + 0.5,
            w as f32 - 1.0,
            h as f32 - 1.0,
            Rgb(120, 120, 120),
            1.0,
        );
        let pad = 6 + self.s as i32;
        let any_swatch = self.items.iter().any(|i| !matches!(i.swatch, Swatch::None));
        let ch = (GLYPH_PX * self.s) as i32;
        let r = 2.0 + 1.5 * self.s as f32;
        for (k, item) in self.items.iter().enumerate() {
            let ty = y + pad + k as i32 * self.row_h();
            let cy = ty as f32 + ch as f32 / 2.0;
            let x0 = (x + pad) as f32;
            let x1 = x0 + self.swatch_w() as f32;
            let xm = (x0 + x1) / 2.0;
            match item.swatch {
                Swatch::Line(c) => {
                    stroke_line(pm, (x0, cy), (x1, cy), c, 1.0 + self.s as f32, None)
                }
                Swatch::Dashed(c) => {
                    if let Some(p) = polyline_path([Some((x0, cy)), Some((x1, cy))].into_iter()) {
                        let dash = [6.0, 4.0];
                        pm.stroke_path(
                            &p,
                            &paint_of(c, 255),
                            &stroke_of(1.5, Some(&dash)),
                            Transform::identity(),
                            None,
                        );
                    }
                }
                Swatch::Glyph(g, c) => draw_glyph(pm, g, (xm, cy), r, c, None),
                Swatch::LineGlyph(g, c) => {
                    stroke_line(pm, (x0, cy), (x1, cy), c, 1.0 + self.s as f32, None);
                    draw_glyph(pm, g, (xm, cy), r, c, None);
                }
                Swatch::None => {}
            }
            let tx = x + pad + if any_swatch { self.swatch_w() + pad } else { 0 };
            draw_text(pm, tx, ty, &item.text, self.s, Rgb::BLACK);
        }
    }
}

/// Picks the corner of the plot area where the legend covers the fewest points.
/// `corners` lists candidates in order of preference (0 = top-left, 1 = top-right,
/// 2 = bottom-left, 3 = bottom-right).
fn place_legend(
    f: &Frame,
    size: (i32, i32),
    pts_px: &[(f32, f32)],
    corners: &[usize],
) -> ((i32, i32), usize) {
    let inset = 8;
    let (w, h) = size;
    let pos = |c: usize| -> (i32, i32) {
        let x = if c.is_multiple_of(2) {
            f.l as i32 + inset
        } else {
            f.r as i32 - inset - w
        };
        let y = if c < 2 {
            f.t as i32 + inset
        } else {
            f.b as i32 - inset - h
        };
        (x, y)
    };
    let mut best = (usize::MAX, pos(corners.first().copied().unwrap_or(1)));
    for &c in corners {
        let (x, y) = pos(c);
        let (xf, yf) = (x as f32 - 4.0, y as f32 - 4.0);
        let n = pts_px
            .iter()
            .filter(|(px, py)| {
                *px >= xf && *px <= xf + w as f32 + 8.0 && *py >= yf && *py <= yf + h as f32 + 8.0
            })
            .count();
        if n < best.0 {
            best = (n, (x, y));
        }
    }
    (best.1, best.0)
}

// ---------------------------------------------------------------------------
// Contours
// ---------------------------------------------------------------------------

/// Contour lines of `map` at `level_m` by marching squares, joined into polylines.
///
/// Cells with a non-finite corner are skipped. Saddle cells are resolved by the
/// mean of the four corners. Lines end where they leave the grid (`closed = false`)
/// or close on themselves (`closed = true`, first point repeated last). A malformed
/// map (sizes, cell size) gives no lines. Output order is deterministic.
pub fn contour_lines(map: &HeightMap, level_m: f64) -> Vec<Contour> {
    let (nx, ny) = (map.nx, map.ny);
    if nx < 2 || ny < 2 || map.heights_m.len() != nx.saturating_mul(ny) || !level_m.is_finite() {
        return Vec::new();
    }
    if !(map.cell_m.is_finite() && map.cell_m > 0.0) {
        return Vec::new();
    }
    let h = |ix: usize, iy: usize| map.heights_m[iy * nx + ix];
    // Edge keys: horizontal edge from node (ix,iy) to (ix+1,iy) = 2*(iy*nx+ix),
    // vertical edge from (ix,iy) to (ix,iy+1) = 2*(iy*nx+ix)+1.
    let hkey = |ix: usize, iy: usize| 2 * (iy * nx + ix) as u64;
    let vkey = |ix: usize, iy: usize| 2 * (iy * nx + ix) as u64 + 1;
    let cell = map.cell_m;
    let mut points: HashMap<u64, [f64; 2]> = HashMap::new();
    let mut segs: Vec<(u64, u64)> = Vec::new();
    let lerp = |a: f64, b: f64| ((level_m - a) / (b - a)).clamp(0.0, 1.0);
    for iy in 0..ny - 1 {
        for ix in 0..nx - 1 {
            let v00 = h(ix, iy);
            let v10 = h(ix + 1, iy);
            let v11 = h(ix + 1, iy + 1);
            let v01 = h(ix, iy + 1);
            if !(v00.is_finite() && v10.is_finite() && v11.is_finite() && v01.is_finite()) {
                continue;
            }
            let case = usize::from(v00 >= level_m)
                | usize::from(v10 >= level_m) << 1
                | usize::from(v11 >= level_m) << 2
                | usize::from(v01 >= level_m) << 3;
            if case == 0 || case == 15 {
                continue;
            }
            let (x0, y0) = (ix as f64 * cell, iy as f64 * cell);
            // Edges: 0 bottom, 1 right, 2 top, 3 left.
            let mut edge = |e: usize| -> u64 {
                let (key, p) = match e {
                    0 => (hkey(ix, iy), [x0 + lerp(v00, v10) * cell, y0]),
                    1 => (vkey(ix + 1, iy), [x0 + cell, y0 + lerp(v10, v11) * cell]),
                    2 => (hkey(ix, iy + 1), [x0 + lerp(v01, v11) * cell, y0 + cell]),
                    _ => (vkey(ix, iy), [x0, y0 + lerp(v00, v01) * cell]),
                };
                points.entry(key).or_insert(p);
                key
            };
            let centre_in = 0.25 * (v00 + v10 + v11 + v01) >= level_m;
            let pairs: &[(usize, usize)] = match case {
                1 | 14 => &[(3, 0)],
                2 | 13 => &[(0, 1)],
                3 | 12 => &[(3, 1)],
                4 | 11 => &[(1, 2)],
                6 | 9 => &[(0, 2)],
                7 | 8 => &[(3, 2)],
                // Saddles: corners 0 and 2 inside (5) or 1 and 3 inside (10).
                5 => {
                    if centre_in {
                        &[(3, 2), (0, 1)]
                    } else {
                        &[(3, 0), (1, 2)]
                    }
                }
                _ => {
                    if centre_in {
                        &[(3, 0), (1, 2)]
                    } else {
                        &[(3, 2), (0, 1)]
                    }
                }
            };
            for &(a, b) in pairs {
                let ka = edge(a);
                let kb = edge(b);
                segs.push((ka, kb));
            }
        }
    }
    // Join segments through shared edges (each edge is in at most two segments).
    let mut at_edge: HashMap<u64, [usize; 2]> = HashMap::new();
    for (i, &(a, b)) in segs.iter().enumerate() {
        for k in [a, b] {
            let e = at_edge.entry(k).or_insert([usize::MAX; 2]);
            if e[0] == usize::MAX {
                e[0] = i;
            } else {
                e[1] = i;
            }
        }
    }
    let degree = |k: u64| {
        at_edge
            .get(&k)
            .map_or(0, |e| e.iter().filter(|&&i| i != usize::MAX).count())
    };
    let mut used = vec![false; segs.len()];
    let mut out = Vec::new();
    let walk = |start_seg: usize, start_edge: u64, used: &mut Vec<bool>| -> Contour {
        let mut keys = vec![start_edge];
        let (mut seg, mut edge) = (start_seg, start_edge);
        loop {
            used[seg] = true;
            let (a, b) = segs[seg];
            let next_edge = if a == edge { b } else { a };
            keys.push(next_edge);
            let next_seg = at_edge.get(&next_edge).and_then(|e| {
                e.iter()
                    .copied()
                    .find(|&i| i != usize::MAX && i != seg && !used[i])
            });
            match next_seg {
                Some(s) => {
                    seg = s;
                    edge = next_edge;
                }
                None => break,
            }
        }
        let closed = keys.len() > 2 && keys.first() == keys.last();
        Contour {
            level_m,
            closed,
            xy_m: keys.iter().filter_map(|k| points.get(k).copied()).collect(),
        }
    };
    // Open lines first, starting from grid-boundary (degree 1) ends, then rings.
    for i in 0..segs.len() {
        if used[i] {
            continue;
        }
        let (a, b) = segs[i];
        if degree(a) == 1 {
            out.push(walk(i, a, &mut used));
        } else if degree(b) == 1 {
            out.push(walk(i, b, &mut used));
        }
    }
    for i in 0..segs.len() {
        if !used[i] {
            let a = segs[i].0;
            out.push(walk(i, a, &mut used));
        }
    }
    out
}

/// Block-averages `heights` by `k` along both axes (node count `(n - 1) / k + 1`).
fn decimate(map: &HeightMap, k: usize) -> (usize, usize, Vec<f64>) {
    let nx2 = (map.nx - 1) / k + 1;
    let ny2 = (map.ny - 1) / k + 1;
    let mut out = Vec::with_capacity(nx2 * ny2);
    let half = k / 2;
    for jy in 0..ny2 {
        for jx in 0..nx2 {
            let (cx, cy) = (jx * k, jy * k);
            let (mut sum, mut n) = (0.0, 0u32);
            for iy in cy.saturating_sub(half)..=(cy + half).min(map.ny - 1) {
                for ix in cx.saturating_sub(half)..=(cx + half).min(map.nx - 1) {
                    let v = map.heights_m[iy * map.nx + ix];
                    if v.is_finite() {
                        sum += v;
                        n += 1;
                    }
                }
            }
            out.push(if n > 0 { sum / f64::from(n) } else { f64::NAN });
        }
    }
    (nx2, ny2, out)
}

// ---------------------------------------------------------------------------
// Map (Fig. 4a)
// ---------------------------------------------------------------------------

/// Pale terrain colour ramp for `t` in [0, 1] (low = blue-grey, high = white).
fn terrain_colour(t: f64) -> [f64; 3] {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [175.0, 200.0, 222.0]),
        (0.3, [185.0, 220.0, 185.0]),
        (0.6, [225.0, 215.0, 165.0]),
        (0.85, [215.0, 185.0, 150.0]),
        (1.0, [245.0, 245.0, 245.0]),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    for w in STOPS.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let f = (t - t0) / (t1 - t0);
            return [0, 1, 2].map(|i| c0[i] + f * (c1[i] - c0[i]));
        }
    }
    STOPS[STOPS.len() - 1].1
}

/// Height statistics and interpolation over a validated map.
struct MapView<'a> {
    map: &'a HeightMap<'a>,
    lo: f64,
    hi: f64,
}

impl MapView<'_> {
    /// Bilinear height and gradient (dz/dx, dz/dy) at world (x, y); None outside or on NaN.
    fn sample(&self, x: f64, y: f64) -> Option<(f64, f64, f64)> {
        let m = self.map;
        let gx = x / m.cell_m;
        let gy = y / m.cell_m;
        let (maxx, maxy) = ((m.nx - 1) as f64, (m.ny - 1) as f64);
        if !(gx >= 0.0 && gy >= 0.0 && gx <= maxx && gy <= maxy) {
            return None;
        }
        let ix = (gx.floor() as usize).min(m.nx - 2);
        let iy = (gy.floor() as usize).min(m.ny - 2);
        let (fx, fy) = (gx - ix as f64, gy - iy as f64);
        let h = |i: usize, j: usize| m.heights_m[j * m.nx + i];
        let (h00, h10, h01, h11) = (h(ix, iy), h(ix + 1, iy), h(ix, iy + 1), h(ix + 1, iy + 1));
        let z = h00 * (1.0 - fx) * (1.0 - fy)
            + h10 * fx * (1.0 - fy)
            + h01 * (1.0 - fx) * fy
            + h11 * fx * fy;
        if !z.is_finite() {
            return None;
        }
        let dzdx = ((h10 - h00) * (1.0 - fy) + (h11 - h01) * fy) / m.cell_m;
        let dzdy = ((h01 - h00) * (1.0 - fx) + (h11 - h10) * fx) / m.cell_m;
        Some((z, dzdx, dzdy))
    }
    fn colour(&self, z: f64, dzdx: f64, dzdy: f64) -> [u8; 3] {
        let t = (z - self.lo) / (self.hi - self.lo);
        let c = terrain_colour(t);
        // Lambertian hill shading, light from the north-west, 45 degrees up.
        let n = [-dzdx, -dzdy, 1.0];
        let norm = (n[0] * n[0] + n[1] * n[1] + 1.0).sqrt();
        let l = [-0.5, 0.5, std::f64::consts::FRAC_1_SQRT_2];
        let dot = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]) / norm;
        let shade = (0.8 + 0.2 * dot / std::f64::consts::FRAC_1_SQRT_2).clamp(0.6, 1.1);
        c.map(|v| (v * shade).round().clamp(0.0, 255.0) as u8)
    }
}

fn validate_map(map: &HeightMap) -> Result<(f64, f64), PlotError> {
    if map.nx < 2 || map.ny < 2 {
        return Err(PlotError::BadMap(format!(
            "need at least 2x2 nodes, got {}x{}",
            map.nx, map.ny
        )));
    }
    if map.heights_m.len() != map.nx.saturating_mul(map.ny) {
        return Err(PlotError::BadMap(format!(
            "{} heights for {}x{} nodes",
            map.heights_m.len(),
            map.nx,
            map.ny
        )));
    }
    if !(map.cell_m.is_finite() && map.cell_m > 0.0) {
        return Err(PlotError::BadMap(format!("cell size {} m", map.cell_m)));
    }
    let (lo, hi) = map
        .heights_m
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(PlotError::BadMap("no finite height".to_string()));
    }
    Ok((lo, hi))
}

/// Contour interval for a height span: a nice step giving about 12 levels.
pub fn contour_interval_m(span_m: f64) -> f64 {
    nice_step(span_m, 12)
}

/// Fig. 4a: shaded elevation with contour lines, paths on top, legend, colour bar.
///
/// - Background: pale terrain colour ramp over the height range with hill shading;
///   grey outside the map or where heights are non-finite.
/// - Contours: interval [`contour_interval_m`] of the height span (about 12 levels,
///   1-2-5 steps, e.g. 0.5 m); every 5th level (multiples of 5 intervals) is
///   drawn heavier. The colour bar on the right marks all levels and labels the
///   heavy ones.
/// - Paths: drawn in their colours with a white halo; start = ring, end = cross.
///   Markers: diamonds with their label. Legend at the top right, outside the map.
/// - Axes: world x and y in metres, equal aspect; the data area covers the map
///   extent and every finite path point / marker. The image is `width_px` wide
///   and as tall as the aspect needs (capped at twice the width).
///
/// Errors: malformed map ([`PlotError::BadMap`]), bad width ([`PlotError::BadSize`]).
/// Paths with no finite point are still listed in the legend.
pub fn map_png(
    map: &HeightMap,
    paths: &[PathSeries],
    markers: &[Marker],
    title: &str,
    width_px: u32,
) -> Result<Vec<u8>, PlotError> {
    let (pm, _) = map_pixmap(map, paths, markers, title, width_px)?;
    encode(&pm)
}

/// [`map_png`] before encoding, with the plot-area frame (for tests).
fn map_pixmap(
    map: &HeightMap,
    paths: &[PathSeries],
    markers: &[Marker],
    title: &str,
    width_px: u32,
) -> Result<(Pixmap, Frame), PlotError> {
    let (h_lo, h_hi) = validate_map(map)?;
    if !(MIN_SIDE_PX..=MAX_SIDE_PX).contains(&width_px) {
        return Err(PlotError::BadSize {
            width_px,
            height_px: 0,
        });
    }
    let s: u32 = if width_px >= 1800 {
        3
    } else if width_px >= 560 {
        2
    } else {
        1
    };
    // Data extent: the map plus anything drawn on it.
    let (mut x0, mut x1) = (0.0, (map.nx - 1) as f64 * map.cell_m);
    let (mut y0, mut y1) = (0.0, (map.ny - 1) as f64 * map.cell_m);
    let finite_pts = paths
        .iter()
        .flat_map(|p| p.xy_m.iter())
        .chain(markers.iter().map(|m| &m.xy_m))
        .filter(|p| p[0].is_finite() && p[1].is_finite() && p[0].abs() < 1e12 && p[1].abs() < 1e12);
    for p in finite_pts {
        x0 = f64::min(x0, p[0]);
        x1 = f64::max(x1, p[0]);
        y0 = f64::min(y0, p[1]);
        y1 = f64::max(y1, p[1]);
    }
    if !(x1 - x0 > 0.0 && y1 - y0 > 0.0) {
        return Err(PlotError::BadMap("zero extent".to_string()));
    }
    // About 8 ticks along the longer side, proportionally fewer (at least 2)
    // along the shorter one.
    let span_max = (x1 - x0).max(y1 - y0);
    let n_ticks = |span: f64| ((8.0 * span / span_max).round() as usize).clamp(2, 8);
    let x_step = nice_step(x1 - x0, n_ticks(x1 - x0));
    let y_step = nice_step(y1 - y0, n_ticks(y1 - y0));
    let x_ticks = ticks_with_step(x0, x1, x_step);
    let y_ticks = ticks_with_step(y0, y1, y_step);
    let decor = Decor {
        title,
        x_label: "x east (m)",
        y_label: "y north (m)",
        x_ticks: &x_ticks,
        y_ticks: &y_ticks,
        x_step,
        y_step,
        s,
        img_w: width_px,
    };
    // Legend and colour bar to the right of the map.
    let mut items: Vec<LegendItem> = paths
        .iter()
        .map(|p| LegendItem {
            swatch: Swatch::Line(p.color),
            text: p.label.clone(),
        })
        .collect();
    if !paths.is_empty() {
        items.push(LegendItem {
            swatch: Swatch::Glyph(Glyph::Ring, Rgb::GREY),
            text: "start".into(),
        });
        items.push(LegendItem {
            swatch: Swatch::Glyph(Glyph::Cross, Rgb::GREY),
            text: "end".into(),
        });
    }
    for m in markers {
        items.push(LegendItem {
            swatch: Swatch::Glyph(Glyph::Diamond, m.color),
            text: m.label.clone(),
        });
    }
    let interval = contour_interval_m(h_hi - h_lo);
    let levels = ticks_with_step(h_lo, h_hi, interval);
    // Levels within a quarter interval of the lowest height would only trace
    // small ripples on flat ground: they are not drawn.
    let drawn_levels: Vec<f64> = levels
        .iter()
        .copied()
        .filter(|&v| v > h_lo + 0.25 * interval)
        .collect();
    if !drawn_levels.is_empty() {
        items.push(LegendItem {
            swatch: Swatch::Line(Rgb(90, 90, 90)),
            text: format!("contour {} m", format_tick(interval, interval)),
        });
    }
    let legend = Legend { items, s };
    let bar_label_w = levels
        .iter()
        .map(|&v| text_width_px(&format_tick(v, interval), s) as i32)
        .max()
        .unwrap_or(0);
    let ch = (GLYPH_PX * s) as i32;
    let bar_w = 6 + 6 * s as i32;
    let bar_title = "height (m)";
    let panel_w = legend
        .size()
        .0
        .max(bar_w + 8 + bar_label_w)
        .max(text_width_px(bar_title, s) as i32)
        + 16;
    let (ml, mt, _mr, mb) = decor.margins();
    let plot_w = width_px as i32 - ml - panel_w - 12;
    if plot_w < 40 {
        return Err(PlotError::BadSize {
            width_px,
            height_px: 0,
        });
    }
    let mut k_px_per_m = f64::from(plot_w) / (x1 - x0);
    let max_plot_h = 2 * width_px as i32 - mt - mb;
    if (y1 - y0) * k_px_per_m > f64::from(max_plot_h) {
        k_px_per_m = f64::from(max_plot_h) / (y1 - y0);
    }
    let pw = ((x1 - x0) * k_px_per_m).round().max(1.0) as i32;
    let ph = ((y1 - y0) * k_px_per_m).round().max(1.0) as i32;
    let min_panel_h = legend.size().1 + 4 * ch + 140;
    let height_px =
        u32::try_from((mt + ph.max(min_panel_h) + mb).max(MIN_SIDE_PX as i32)).unwrap_or(0);
    let mut pm = new_pixmap(width_px, height_px)?;
    let f = Frame {
        l: ml as f32,
        t: mt as f32,
        r: (ml + pw) as f32,
        b: (mt + ph) as f32,
        x0,
        x1,
        y0,
        y1,
    };

    // Shaded relief, pixel by pixel.
    let view = MapView {
        map,
        lo: h_lo,
        hi: if h_hi > h_lo { h_hi } else { h_lo + 1.0 },
    };
    {
        let w = pm.width() as usize;
        let pixels = pm.pixels_mut();
        let nodata = opaque(Rgb(215, 215, 215));
        for py in 0..ph {
            let y = y1 - (f64::from(py) + 0.5) / k_px_per_m;
            for px in 0..pw {
                let x = x0 + (f64::from(px) + 0.5) / k_px_per_m;
                let c = match view.sample(x, y) {
                    Some((z, gx, gy)) => {
                        let [r, g, b] = view.colour(z, gx, gy);
                        opaque(Rgb(r, g, b))
                    }
                    None => nodata,
                };
                let idx = (mt + py) as usize * w + (ml + px) as usize;
                if let Some(p) = pixels.get_mut(idx) {
                    *p = c;
                }
            }
        }
    }
    let mask = clip_mask(&pm, &f);
    let mask = mask.as_ref();

    // Contours; on a grid finer than the pixels, contour a block average with
    // about one node per pixel.
    let nodes_per_px = 1.0 / (map.cell_m * k_px_per_m);
    let k = if nodes_per_px >= 2.0 {
        nodes_per_px.floor() as usize
    } else {
        1
    };
    let coarse;
    let cmap = if k > 1 {
        let (cnx, cny, data) = decimate(map, k);
        coarse = data;
        HeightMap {
            nx: cnx,
            ny: cny,
            cell_m: map.cell_m * k as f64,
            heights_m: &coarse,
        }
    } else {
        *map
    };
    for &level in &drawn_levels {
        let major = ((level / interval).round() as i64) % 5 == 0;
        let (col, wdt, alpha) = if major {
            (Rgb(60, 60, 60), 1.4, 230)
        } else {
            (Rgb(90, 90, 90), 0.7, 170)
        };
        for c in contour_lines(&cmap, level) {
            if let Some(path) = polyline_path(c.xy_m.iter().map(|&p| f.px_opt(p))) {
                pm.stroke_path(
                    &path,
                    &paint_of(col, alpha),
                    &stroke_of(wdt, None),
                    Transform::identity(),
                    mask,
                );
            }
        }
    }

    // Paths: halo, line, then start / end glyphs on top of all lines.
    let lw = 1.0 + 1.0 * s as f32;
    for p in paths {
        if let Some(path) = polyline_path(p.xy_m.iter().map(|&q| f.px_opt(q))) {
            pm.stroke_path(
                &path,
                &paint_of(Rgb::WHITE, 200),
                &stroke_of(lw + 2.5, None),
                Transform::identity(),
                mask,
            );
            pm.stroke_path(
                &path,
                &paint_of(p.color, 255),
                &stroke_of(lw, None),
                Transform::identity(),
                mask,
            );
        }
    }
    let r = 3.0 + 1.5 * s as f32;
    for p in paths {
        let first = p.xy_m.iter().find_map(|&q| f.px_opt(q));
        let last = p.xy_m.iter().rev().find_map(|&q| f.px_opt(q));
        if let (Some(first), Some(last)) = (first, last) {
            draw_glyph(&mut pm, Glyph::Ring, first, r, p.color, mask);
            draw_glyph(&mut pm, Glyph::Cross, last, r, p.color, mask);
        }
    }
    for m in markers {
        if let Some(q) = f.px_opt(m.xy_m) {
            draw_glyph(&mut pm, Glyph::Diamond, q, r + 1.0, m.color, mask);
        }
    }
    // Marker labels after all glyphs so nothing covers them.
    for m in markers {
        if let Some((qx, qy)) = f.px_opt(m.xy_m) {
            let w = text_width_px(&m.label, s) as i32;
            let mut tx = qx as i32 + r as i32 + 6;
            if tx + w > f.r as i32 {
                tx = qx as i32 - r as i32 - 6 - w;
            }
            let ty = qy as i32 - ch / 2;
            fill_rect_px(
                &mut pm,
                (tx - 2) as f32,
                (ty - 2) as f32,
                (w + 4) as f32,
                (ch + 4) as f32,
                Rgb::WHITE,
                200,
            );
            draw_text(&mut pm, tx, ty, &m.label, s, Rgb::BLACK);
        }
    }
    draw_decor(&mut pm, &f, &decor);

    // Right panel: legend, then the colour bar.
    let panel_x = f.r as i32 + 12;
    legend.draw(&mut pm, panel_x, mt);
    let bar_top =
        mt + if legend.items.is_empty() {
            0
        } else {
            legend.size().1
        } + 2 * ch
            + ch / 2
            + 24;
    let bar_bottom = (mt + ph).max(bar_top + 100);
    draw_text(
        &mut pm,
        panel_x,
        bar_top - ch - ch / 2 - 8,
        bar_title,
        s,
        Rgb::BLACK,
    );
    let bar_h = bar_bottom - bar_top;
    for j in 0..bar_h {
        let t = 1.0 - (f64::from(j) + 0.5) / f64::from(bar_h);
        let c = terrain_colour(t).map(|v| v.round() as u8);
        fill_rect_px(
            &mut pm,
            panel_x as f32,
            (bar_top + j) as f32,
            bar_w as f32,
            1.0,
            Rgb(c[0], c[1], c[2]),
            255,
        );
    }
    stroke_rect_px(
        &mut pm,
        panel_x as f32 - 0.5,
        bar_top as f32 - 0.5,
        bar_w as f32 + 1.0,
        bar_h as f32 + 1.0,
        Rgb::BLACK,
        1.0,
    );
    let span = view.hi - view.lo;
    let level_index = |v: f64| (v / interval).round() as i64;
    // Label every `stride`-th level, stride 1-2-5 so that at most 7 labels show.
    let stride = [1i64, 2, 5, 10, 20, 50, 100]
        .into_iter()
        .find(|&st| levels.iter().filter(|&&v| level_index(v) % st == 0).count() <= 7)
        .unwrap_or(1000);
    for &level in &levels {
        let major = ((level / interval).round() as i64) % 5 == 0;
        let yy = bar_bottom as f32 - ((level - view.lo) / span * f64::from(bar_h)) as f32;
        let yy = yy.round() - 0.5;
        let len = if major {
            bar_w as f32
        } else {
            bar_w as f32 * 0.4
        };
        stroke_line(
            &mut pm,
            (panel_x as f32, yy),
            (panel_x as f32 + len, yy),
            Rgb(40, 40, 40),
            1.0,
            None,
        );
        if level_index(level) % stride == 0 {
            let label = format_tick(level, interval);
            draw_text(
                &mut pm,
                panel_x + bar_w + 6,
                yy as i32 - ch / 2,
                &label,
                s,
                Rgb::BLACK,
            );
        }
    }
    Ok((pm, f))
}

// ---------------------------------------------------------------------------
// Scatter (Fig. 5) and generic x-y plots
// ---------------------------------------------------------------------------

/// Fig. 5: estimate (y) against ground truth (x), degrees, [`SCATTER_SIZE_PX`] square.
///
/// `fit = (a, b)` is the best-fit line `y = a x + b` (drawn solid red; skipped if
/// not finite); the identity line is dashed black. Both axes share one nice range
/// covering all finite points. `legend_lines` (e.g. "n = 60", "r = 0.93",
/// "fit slope 0.86", "error mean 0.1 deg, std 2.8 deg") are listed under the line
/// entries in a legend box placed in the emptier of the top-left / bottom-right
/// corners. Pairs with a non-finite member are skipped.
///
/// Errors: different lengths ([`PlotError::LengthMismatch`]), no finite pair
/// ([`PlotError::NoData`]).
pub fn scatter_png(
    truth_deg: &[f64],
    estimate_deg: &[f64],
    fit: (f64, f64),
    legend_lines: &[String],
    title: &str,
) -> Result<Vec<u8>, PlotError> {
    if truth_deg.len() != estimate_deg.len() {
        return Err(PlotError::LengthMismatch {
            what: "truth_deg and estimate_deg",
            a: truth_deg.len(),
            b: estimate_deg.len(),
        });
    }
    let pts: Vec<[f64; 2]> = truth_deg
        .iter()
        .zip(estimate_deg)
        .map(|(&x, &y)| [x, y])
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    if pts.is_empty() {
        return Err(PlotError::NoData);
    }
    let (lo, hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[0]).min(p[1]), b.max(p[0]).max(p[1]))
        });
    let (lo, hi) = padded_range(lo, hi);
    let (lo, hi) = nice_range(lo, hi, 8);
    let step = nice_step(hi - lo, 8);
    let ticks = ticks_with_step(lo, hi, step);
    let s = 2;
    let decor = Decor {
        title,
        x_label: "ground-truth slope (deg)",
        y_label: "estimated slope (deg)",
        x_ticks: &ticks,
        y_ticks: &ticks,
        x_step: step,
        y_step: step,
        s,
        img_w: SCATTER_SIZE_PX,
    };
    let size = SCATTER_SIZE_PX as i32;
    let mut pm = new_pixmap(SCATTER_SIZE_PX, SCATTER_SIZE_PX)?;
    let (ml, mt, mr, mb) = decor.margins();
    // Square plot area.
    let side = (size - ml - mr).min(size - mt - mb);
    let f = Frame {
        l: ml as f32,
        t: mt as f32,
        r: (ml + side) as f32,
        b: (mt + side) as f32,
        x0: lo,
        x1: hi,
        y0: lo,
        y1: hi,
    };
    draw_grid(&mut pm, &f, &decor);
    let mask = clip_mask(&pm, &f);
    let mask = mask.as_ref();
    // Identity line.
    if let Some(p) = polyline_path([Some(f.px(lo, lo)), Some(f.px(hi, hi))].into_iter()) {
        let dash = [8.0, 5.0];
        pm.stroke_path(
            &p,
            &paint_of(Rgb::BLACK, 255),
            &stroke_of(1.5, Some(&dash)),
            Transform::identity(),
            mask,
        );
    }
    let pts_px: Vec<(f32, f32)> = pts.iter().filter_map(|&p| f.px_opt(p)).collect();
    let blue = PALETTE[0];
    for &q in &pts_px {
        draw_glyph(&mut pm, Glyph::Dot, q, 3.5, blue, mask);
    }
    let (a, b) = fit;
    let fit_ok = a.is_finite() && b.is_finite();
    if fit_ok {
        stroke_line(
            &mut pm,
            f.px(lo, a * lo + b),
            f.px(hi, a * hi + b),
            Rgb::RED,
            2.0,
            mask,
        );
    }
    draw_decor(&mut pm, &f, &decor);
    let mut items = vec![
        LegendItem {
            swatch: Swatch::Glyph(Glyph::Dot, blue),
            text: "samples".into(),
        },
        LegendItem {
            swatch: Swatch::Dashed(Rgb::BLACK),
            text: "identity y = x".into(),
        },
    ];
    if fit_ok {
        let sign = if b < 0.0 { '-' } else { '+' };
        items.push(LegendItem {
            swatch: Swatch::Line(Rgb::RED),
            text: format!("fit y = {a:.2}x {sign} {:.2}", b.abs()),
        });
    }
    items.extend(legend_lines.iter().map(|t| LegendItem {
        swatch: Swatch::None,
        text: t.clone(),
    }));
    let legend = Legend { items, s };
    let ((lx, ly), _) = place_legend(&f, legend.size(), &pts_px, &[0, 3]);
    legend.draw(&mut pm, lx, ly);
    encode(&pm)
}

/// Encodes an RGB8 image (`rgb.len() == width * height * 3`, row-major) as PNG,
/// e.g. a camera frame annotated with [`draw_text_rgb`] and [`draw_line_rgb`].
///
/// Errors: zero or above [`MAX_SIDE_PX`] sides ([`PlotError::BadSize`]), wrong
/// buffer length ([`PlotError::LengthMismatch`]).
pub fn rgb_to_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
    if width == 0 || height == 0 || width > MAX_SIDE_PX || height > MAX_SIDE_PX {
        return Err(PlotError::BadSize {
            width_px: width,
            height_px: height,
        });
    }
    let n = width as usize * height as usize;
    if rgb.len() != n * 3 {
        return Err(PlotError::LengthMismatch {
            what: "rgb buffer and width * height * 3",
            a: rgb.len(),
            b: n * 3,
        });
    }
    let mut pm = Pixmap::new(width, height).ok_or(PlotError::BadSize {
        width_px: width,
        height_px: height,
    })?;
    for (p, c) in pm.pixels_mut().iter_mut().zip(rgb.chunks_exact(3)) {
        *p = opaque(Rgb(c[0], c[1], c[2]));
    }
    encode(&pm)
}

/// Generic x-y plot of `series` with nice 1-2-5 ticks.
///
/// Ranges: `Some((lo, hi))` fixes an axis (must be finite, lo < hi, else
/// [`PlotError::BadRange`]); `None` takes the finite data extent widened by 4 %
/// on each side (ticks at nice values inside). Points outside the ranges are clipped. Non-finite points are
/// skipped (breaking lines). With no finite point at all: empty axes if both
/// ranges are given, else [`PlotError::NoData`]. Series with an empty label stay
/// out of the legend, which sits in the plot corner covering the fewest points.
/// `size_px = (width, height)`, each side [`MIN_SIDE_PX`]..=[`MAX_SIDE_PX`].
pub fn xy_png(
    series: &[Series],
    title: &str,
    x_label: &str,
    y_label: &str,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    size_px: (u32, u32),
) -> Result<Vec<u8>, PlotError> {
    let (width_px, height_px) = size_px;
    if !(MIN_SIDE_PX..=MAX_SIDE_PX).contains(&width_px)
        || !(MIN_SIDE_PX..=MAX_SIDE_PX).contains(&height_px)
    {
        return Err(PlotError::BadSize {
            width_px,
            height_px,
        });
    }
    let check =
        |axis: &'static str, r: Option<(f64, f64)>| -> Result<Option<(f64, f64)>, PlotError> {
            match r {
                Some((lo, hi)) if !(lo.is_finite() && hi.is_finite() && lo < hi) => {
                    Err(PlotError::BadRange { axis, lo, hi })
                }
                other => Ok(other),
            }
        };
    let x_range = check("x", x_range)?;
    let y_range = check("y", y_range)?;
    let finite: Vec<[f64; 2]> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    let extent = |i: usize, fixed: Option<(f64, f64)>| -> Option<(f64, f64)> {
        // Auto range of one axis over the points inside the other axis' fixed range.
        let other = 1 - i;
        let other_fixed = if i == 0 { y_range } else { x_range };
        let vals = finite
            .iter()
            .filter(|p| other_fixed.is_none_or(|(lo, hi)| p[other] >= lo && p[other] <= hi))
            .map(|p| p[i]);
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        match fixed {
            Some(r) => Some(r),
            None if lo.is_finite() => Some(padded_range(lo, hi)),
            None => None,
        }
    };
    let (Some((x0, x1)), Some((y0, y1))) = (extent(0, x_range), extent(1, y_range)) else {
        return Err(PlotError::NoData);
    };
    let s: u32 = if width_px.min(height_px) >= 1400 {
        3
    } else if width_px >= 480 && height_px >= 320 {
        2
    } else {
        1
    };
    let max_x_ticks = (width_px / (60 * s)).clamp(2, 10) as usize;
    let max_y_ticks = (height_px / (40 * s)).clamp(2, 10) as usize;
    let x_step = nice_step(x1 - x0, max_x_ticks);
    let y_step = nice_step(y1 - y0, max_y_ticks);
    let x_ticks = ticks_with_step(x0, x1, x_step);
    let y_ticks = ticks_with_step(y0, y1, y_step);
    let decor = Decor {
        title,
        x_label,
        y_label,
        x_ticks: &x_ticks,
        y_ticks: &y_ticks,
        x_step,
        y_step,
        s,
        img_w: width_px,
    };
    let mut pm = new_pixmap(width_px, height_px)?;
    let items: Vec<LegendItem> = series
        .iter()
        .filter(|ser| !ser.label.is_empty())
        .map(|ser| LegendItem {
            swatch: match ser.style {
                Style::Line => Swatch::Line(ser.color),
                Style::Points => Swatch::Glyph(Glyph::Dot, ser.color),
                Style::LinePoints => Swatch::LineGlyph(Glyph::Dot, ser.color),
            },
            text: ser.label.clone(),
        })
        .collect();
    let legend = Legend { items, s };
    let (ml, mt, mr, mb) = decor.margins();
    let frame_with_right = |mr: i32| -> Result<Frame, PlotError> {
        let (pw, ph) = (width_px as i32 - ml - mr, height_px as i32 - mt - mb);
        if pw < 20 || ph < 20 {
            return Err(PlotError::BadSize {
                width_px,
                height_px,
            });
        }
        Ok(Frame {
            l: ml as f32,
            t: mt as f32,
            r: (ml + pw) as f32,
            b: (mt + ph) as f32,
            x0,
            x1,
            y0,
            y1,
        })
    };
    let mut f = frame_with_right(mr)?;
    // Legend inside, in the corner covering no data; if every corner covers
    // some, outside to the right of the plot (when the image is wide enough).
    let mut legend_at = None;
    if !legend.items.is_empty() {
        let (pos, covered) = place_legend(
            &f,
            legend.size(),
            &series_samples_px(series, &f),
            &[1, 0, 3, 2],
        );
        legend_at = Some(pos);
        if covered > 0 {
            if let Ok(f2) = frame_with_right(mr + legend.size().0 + 4) {
                if f2.r - f2.l >= 0.5 * (f.r - f.l) {
                    f = f2;
                    legend_at = Some((f.r as i32 + 12, f.t as i32));
                }
            }
        }
    }
    draw_grid(&mut pm, &f, &decor);
    let mask = clip_mask(&pm, &f);
    let mask = mask.as_ref();
    let lw = 1.0 + 0.5 * s as f32;
    let r = 1.5 + 1.0 * s as f32;
    for ser in series {
        if matches!(ser.style, Style::Line | Style::LinePoints) {
            if let Some(p) = polyline_path(ser.points.iter().map(|&q| f.px_opt(q))) {
                pm.stroke_path(
                    &p,
                    &paint_of(ser.color, 255),
                    &stroke_of(lw, None),
                    Transform::identity(),
                    mask,
                );
            }
        }
        if matches!(ser.style, Style::Points | Style::LinePoints) {
            for q in ser.points.iter().filter_map(|&q| f.px_opt(q)) {
                draw_glyph(&mut pm, Glyph::Dot, q, r, ser.color, mask);
            }
        }
    }
    draw_decor(&mut pm, &f, &decor);
    if let Some((lx, ly)) = legend_at {
        legend.draw(&mut pm, lx, ly);
    }
    encode(&pm)
}

/// Pixel positions of every finite point, plus samples every ~4 px along line
/// segments (at most 256 per segment), for legend placement.
fn series_samples_px(series: &[Series], f: &Frame) -> Vec<(f32, f32)> {
    let mut out = Vec::new();
    for ser in series {
        let lines = matches!(ser.style, Style::Line | Style::LinePoints);
        let mut prev: Option<(f32, f32)> = None;
        for &p in &ser.points {
            let q = f.px_opt(p).map(|(x, y)| (clamp_px(x), clamp_px(y)));
            if let Some(q) = q {
                out.push(q);
                if let (true, Some(a)) = (lines, prev) {
                    let len = ((q.0 - a.0).powi(2) + (q.1 - a.1).powi(2)).sqrt();
                    let n = ((len / 4.0).ceil() as usize).min(256);
                    for k in 1..n {
                        let t = k as f32 / n as f32;
                        out.push((a.0 + t * (q.0 - a.0), a.1 + t * (q.1 - a.1)));
                    }
                }
            }
            prev = q;
        }
    }
    out
}

// ---------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(png: &[u8]) -> Pixmap {
        Pixmap::decode_png(png).expect("valid PNG")
    }

    fn rgb_at(pm: &Pixmap, x: u32, y: u32) -> (u8, u8, u8) {
        let p = pm.pixel(x, y).expect("in bounds").demultiply();
        (p.red(), p.green(), p.blue())
    }

    /// Cone of height 10 m at the centre of a 101 x 81 grid of 1 m cells.
    fn cone() -> (usize, usize, Vec<f64>) {
        let (nx, ny) = (101, 81);
        let mut h = Vec::with_capacity(nx * ny);
        for iy in 0..ny {
            for ix in 0..nx {
                let d = ((ix as f64 - 50.0).powi(2) + (iy as f64 - 40.0).powi(2)).sqrt();
                h.push((10.0 - d * 0.25).max(0.0));
            }
        }
        (nx, ny, h)
    }

    #[test]
    fn nice_step_is_1_2_5() {
        assert_eq!(nice_step(10.0, 10), 1.0);
        assert_eq!(nice_step(10.0, 5), 2.0);
        assert_eq!(nice_step(10.0, 4), 5.0);
        assert!((nice_step(0.37, 8) - 0.05).abs() < 1e-12);
        assert_eq!(nice_step(1234.0, 6), 500.0);
        assert_eq!(nice_step(f64::NAN, 6), 1.0);
        for span in [0.013, 0.9, 7.0, 33.0, 4.2e5] {
            let st = nice_step(span, 7);
            let m = st / 10f64.powf(st.log10().floor());
            assert!(
                [1.0, 2.0, 5.0].iter().any(|&n| (m - n).abs() < 1e-9),
                "span {span} step {st}"
            );
            let n = span / st;
            assert!(
                n <= 7.0 + 1e-9 && n > 7.0 / 5.0 - 1e-9,
                "span {span}: {n} intervals"
            );
        }
    }

    #[test]
    fn ticks_cover_range_with_exact_multiples() {
        let t = nice_ticks(-3.2, 11.7, 8);
        assert_eq!(t, vec![-2.0, 0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let t = ticks_with_step(0.0, 1.0, 0.1);
        assert_eq!(t.len(), 11);
        assert_eq!(format_tick(t[3], 0.1), "0.3");
        assert_eq!(format_tick(-0.0, 1.0), "0");
        assert_eq!(format_tick(2.5, 0.5), "2.5");
        assert_eq!(format_tick(20.0, 5.0), "20");
        assert_eq!(nice_range(0.3, 9.6, 8), (0.0, 10.0));
        let (lo, hi) = nice_range(5.0, 5.0, 8);
        assert!(lo < 5.0 && hi > 5.0);
        assert!(ticks_with_step(0.0, 1e9, 1e-9).is_empty());
    }

    #[test]
    fn cone_contours_are_closed_rings_of_the_right_radius() {
        let (nx, ny, h) = cone();
        let map = HeightMap {
            nx,
            ny,
            cell_m: 1.0,
            heights_m: &h,
        };
        for level in [2.0, 5.0, 8.5] {
            let lines = contour_lines(&map, level);
            assert_eq!(lines.len(), 1, "level {level}: {} lines", lines.len());
            let ring = &lines[0];
            assert!(ring.closed);
            assert_eq!(ring.xy_m.first(), ring.xy_m.last());
            let want_r = (10.0 - level) / 0.25;
            for p in &ring.xy_m {
                let r = ((p[0] - 50.0).powi(2) + (p[1] - 40.0).powi(2)).sqrt();
                assert!(
                    (r - want_r).abs() < 0.3,
                    "level {level}: r {r} want {want_r}"
                );
            }
            // The ring goes all the way round: perimeter close to 2 pi r.
            let per: f64 = ring
                .xy_m
                .windows(2)
                .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt())
                .sum();
            let want = 2.0 * std::f64::consts::PI * want_r;
            assert!(
                (per - want).abs() / want < 0.03,
                "perimeter {per} want {want}"
            );
        }
        // A level above the peak has nothing, and a cut-off cone gives an open line.
        assert!(contour_lines(&map, 11.0).is_empty());
        let cut = HeightMap {
            nx,
            ny: 41,
            cell_m: 1.0,
            heights_m: &h[..nx * 41],
        };
        let lines = contour_lines(&cut, 5.0);
        assert_eq!(lines.len(), 1);
        assert!(!lines[0].closed);
    }

    #[test]
    fn contours_survive_nan_and_bad_maps() {
        let (nx, ny, mut h) = cone();
        h[40 * nx + 30] = f64::NAN; // on the 5 m ring
        let map = HeightMap {
            nx,
            ny,
            cell_m: 1.0,
            heights_m: &h,
        };
        let lines = contour_lines(&map, 5.0);
        assert!(!lines.is_empty());
        assert!(lines.iter().all(|c| !c.closed), "the hole opens the ring");
        let bad = HeightMap {
            nx: 3,
            ny: 3,
            cell_m: 1.0,
            heights_m: &h[..5],
        };
        assert!(contour_lines(&bad, 1.0).is_empty());
    }

    #[test]
    fn map_png_draws_paths_and_has_requested_width() {
        let (nx, ny, h) = cone();
        let map = HeightMap {
            nx,
            ny,
            cell_m: 1.0,
            heights_m: &h,
        };
        let path = PathSeries {
            label: "trial 1".into(),
            color: Rgb(255, 0, 0),
            xy_m: (0..=80).map(|i| [10.0 + i as f64, 70.0]).collect(),
        };
        let png = map_png(&map, &[path], &[], "cone", 900).expect("map");
        let pm = decode(&png);
        assert_eq!(pm.width(), 900);
        // Count pure-ish red pixels along the path's row: the line must be there.
        let reds = (0..pm.height())
            .flat_map(|y| (0..pm.width()).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let (r, g, b) = rgb_at(&pm, x, y);
                r > 200 && g < 60 && b < 60
            })
            .count();
        assert!(reds > 300, "only {reds} red pixels");
        // Equal aspect: 100 m x 80 m map, so the plot is wider than tall and the
        // image height is below its width.
        assert!(pm.height() < pm.width());
    }

    #[test]
    fn map_png_rejects_bad_input_without_panicking() {
        let h = vec![0.0; 4];
        let ok = HeightMap {
            nx: 2,
            ny: 2,
            cell_m: 1.0,
            heights_m: &h,
        };
        assert!(matches!(
            map_png(&HeightMap { nx: 3, ..ok }, &[], &[], "", 600),
            Err(PlotError::BadMap(_))
        ));
        assert!(matches!(
            map_png(
                &HeightMap {
                    cell_m: f64::NAN,
                    ..ok
                },
                &[],
                &[],
                "",
                600
            ),
            Err(PlotError::BadMap(_))
        ));
        let nan = vec![f64::NAN; 4];
        assert!(matches!(
            map_png(
                &HeightMap {
                    heights_m: &nan,
                    ..ok
                },
                &[],
                &[],
                "",
                600
            ),
            Err(PlotError::BadMap(_))
        ));
        assert!(matches!(
            map_png(&ok, &[], &[], "", 0),
            Err(PlotError::BadSize { .. })
        ));
        // Flat map, NaN path points and an empty path: still a valid PNG.
        let paths = [
            PathSeries {
                label: "a".into(),
                color: PALETTE[0],
                xy_m: vec![[0.1, 0.1], [f64::NAN, 0.5], [0.9, 0.9]],
            },
            PathSeries {
                label: "empty".into(),
                color: PALETTE[1],
                xy_m: vec![],
            },
        ];
        let png = map_png(
            &ok,
            &paths,
            &[Marker {
                label: "goal".into(),
                xy_m: [0.5, 0.5],
                color: Rgb::RED,
            }],
            "flat",
            600,
        )
        .expect("flat map");
        assert_eq!(decode(&png).width(), 600);
    }

    #[test]
    fn scatter_png_is_square_and_draws_the_fit_line() {
        let truth: Vec<f64> = (0..60).map(|i| -15.0 + 0.5 * i as f64).collect();
        let est: Vec<f64> = truth
            .iter()
            .enumerate()
            .map(|(i, t)| 0.86 * t + if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let png =
            scatter_png(&truth, &est, (0.86, 0.0), &["n = 60".into()], "Fig. 5").expect("scatter");
        let pm = decode(&png);
        assert_eq!(
            (pm.width(), pm.height()),
            (SCATTER_SIZE_PX, SCATTER_SIZE_PX)
        );
        let reds = pm
            .pixels()
            .iter()
            .filter(|p| p.red() > 180 && p.green() < 80 && p.blue() < 80)
            .count();
        assert!(reds > 200, "fit line missing: {reds}");
        assert!(matches!(
            scatter_png(&[1.0], &[], (1.0, 0.0), &[], ""),
            Err(PlotError::LengthMismatch { .. })
        ));
        assert!(matches!(
            scatter_png(&[f64::NAN], &[1.0], (1.0, 0.0), &[], ""),
            Err(PlotError::NoData)
        ));
        assert!(scatter_png(&[1.0, f64::NAN], &[1.0, 2.0], (f64::NAN, 0.0), &[], "").is_ok());
    }

    #[test]
    fn xy_png_size_ranges_and_empty_policy() {
        let ser = Series {
            label: "sin".into(),
            color: Rgb(0, 0, 255),
            points: (0..100)
                .map(|i| [i as f64 * 0.1, (i as f64 * 0.1).sin()])
                .collect(),
            style: Style::Line,
        };
        let png = xy_png(&[ser], "t", "x", "y", None, None, (640, 400)).expect("xy");
        let pm = decode(&png);
        assert_eq!((pm.width(), pm.height()), (640, 400));
        let blues = pm
            .pixels()
            .iter()
            .filter(|p| p.blue() > 200 && p.red() < 60 && p.green() < 60)
            .count();
        assert!(blues > 300, "line missing: {blues}");
        let empty = Series {
            label: "nan".into(),
            color: PALETTE[0],
            points: vec![[f64::NAN, 1.0]],
            style: Style::Points,
        };
        assert!(matches!(
            xy_png(
                std::slice::from_ref(&empty),
                "",
                "",
                "",
                None,
                None,
                (400, 300)
            ),
            Err(PlotError::NoData)
        ));
        assert!(xy_png(
            &[empty],
            "",
            "",
            "",
            Some((0.0, 1.0)),
            Some((0.0, 1.0)),
            (400, 300)
        )
        .is_ok());
        assert!(matches!(
            xy_png(
                &[],
                "",
                "",
                "",
                Some((1.0, 1.0)),
                Some((0.0, 1.0)),
                (400, 300)
            ),
            Err(PlotError::BadRange { .. })
        ));
        assert!(matches!(
            xy_png(&[], "", "", "", None, None, (0, 300)),
            Err(PlotError::BadSize { .. })
        ));
    }

    #[test]
    fn text_and_lines_on_rgb_buffers() {
        let (w, h) = (64u32, 32u32);
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        draw_text_rgb(&mut rgb, w, h, 2, 2, "A", 2, Rgb::YELLOW);
        let lit = rgb.chunks(3).filter(|p| p == &[255, 230, 0]).count();
        assert!(lit > 20, "{lit} yellow pixels");
        // Outside the image and with a short buffer: no panic, no change.
        draw_text_rgb(&mut rgb, w, h, -500, 900, "far away", 3, Rgb::WHITE);
        let mut short = vec![7u8; 10];
        draw_text_rgb(&mut short, w, h, 0, 0, "x", 1, Rgb::WHITE);
        draw_line_rgb(&mut short, w, h, [0.0, 0.0], [5.0, 5.0], 2.0, Rgb::WHITE);
        assert!(short.iter().all(|&v| v == 7));
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        draw_line_rgb(&mut rgb, w, h, [2.0, 16.5], [60.0, 16.5], 3.0, Rgb::RED);
        let at = |x: u32, y: u32| &rgb[((y * w + x) * 3) as usize..((y * w + x) * 3 + 3) as usize];
        assert_eq!(at(30, 16), &[214, 39, 40]);
        assert_eq!(at(30, 5), &[0, 0, 0]);
        draw_line_rgb(&mut rgb, w, h, [f64::NAN, 0.0], [1.0, 1.0], 3.0, Rgb::WHITE);
        draw_line_rgb(&mut rgb, w, h, [-1e300, 0.0], [1e300, 1.0], 3.0, Rgb::WHITE);
    }

    #[test]
    fn vertical_text_is_the_upright_text_turned() {
        let mut a = Pixmap::new(40, 40).expect("pixmap");
        let mut b = Pixmap::new(40, 40).expect("pixmap");
        draw_text(&mut a, 0, 0, "Fy", 2, Rgb::BLACK);
        draw_text_vertical(&mut b, 0, 40, "Fy", 2, Rgb::BLACK);
        for y in 0..16u32 {
            for x in 0..32u32 {
                // Upright (x, y) goes to (y, 39 - x) when turned counter-clockwise.
                let pa = a.pixel(x, y).map(|p| p.alpha());
                let pb = b.pixel(y, 39 - x).map(|p| p.alpha());
                assert_eq!(pa, pb, "at {x},{y}");
            }
        }
        assert_eq!(text_width_px("abc", 3), 72);
    }

    #[test]
    fn map_orientation_north_up_east_right() {
        // Heights rise to the north (h = 0.1 y) on a 40 m x 40 m map; a short red
        // path sits in the north-east corner.
        let (nx, ny) = (81usize, 81usize);
        let h: Vec<f64> = (0..nx * ny).map(|i| 0.1 * 0.5 * (i / nx) as f64).collect();
        let map = HeightMap {
            nx,
            ny,
            cell_m: 0.5,
            heights_m: &h,
        };
        let path = PathSeries {
            label: "ne".into(),
            color: Rgb(255, 0, 0),
            xy_m: vec![[33.0, 33.0], [37.0, 37.0]],
        };
        let (pm, f) = map_pixmap(&map, &[path], &[], "", 600).expect("map");
        // Half-way between contour levels (interval 0.5 m): low at y = 2.5 m, high at 37.5 m.
        let (xl, yl) = f.px(5.0, 2.5);
        let (xh, yh) = f.px(5.0, 37.5);
        assert!(yh < yl, "north must be up");
        let low = rgb_at(&pm, xl as u32, yl as u32);
        let high = rgb_at(&pm, xh as u32, yh as u32);
        assert!(low.2 > low.0 + 20, "low ground is blue-grey: {low:?}");
        assert!(high.0 >= high.2, "high ground is tan/white: {high:?}");
        // Red pixels only in the north-east quadrant of the plot area.
        let (cx, cy) = ((f.l + f.r) / 2.0, (f.t + f.b) / 2.0);
        let mut ne = 0;
        let mut other = 0;
        for y in f.t as u32..f.b as u32 {
            for x in f.l as u32..f.r as u32 {
                let (r, g, b) = rgb_at(&pm, x, y);
                if r > 200 && g < 60 && b < 60 {
                    if (x as f32) > cx && (y as f32) < cy {
                        ne += 1;
                    } else {
                        other += 1;
                    }
                }
            }
        }
        assert!(ne > 20 && other == 0, "ne {ne}, elsewhere {other}");
    }

    #[test]
    fn decimation_averages_blocks_and_keeps_rings() {
        let (nx, ny, h) = cone();
        let map = HeightMap {
            nx,
            ny,
            cell_m: 1.0,
            heights_m: &h,
        };
        let (nx2, ny2, h2) = decimate(&map, 4);
        assert_eq!((nx2, ny2), (26, 21));
        // Node (jx, jy) = (0, 0) averages the 3x3 block of nodes 0..=2 (clipped).
        let want: f64 = (0..3)
            .flat_map(|iy| (0..3).map(move |ix| (ix, iy)))
            .map(|(ix, iy): (usize, usize)| h[iy * nx + ix])
            .sum::<f64>()
            / 9.0;
        assert!((h2[0] - want).abs() < 1e-12);
        let coarse = HeightMap {
            nx: nx2,
            ny: ny2,
            cell_m: 4.0,
            heights_m: &h2,
        };
        let rings = contour_lines(&coarse, 5.0);
        assert_eq!(rings.len(), 1);
        assert!(rings[0].closed);
    }

    #[test]
    fn long_titles_wrap_into_two_fitting_lines() {
        let d = Decor {
            title: "a rather long title that cannot fit on one line at all",
            x_label: "",
            y_label: "",
            x_ticks: &[],
            y_ticks: &[],
            x_step: 1.0,
            y_step: 1.0,
            s: 2,
            img_w: 500,
        };
        let (lines, sc) = d.title_layout();
        assert_eq!((lines.len(), sc), (2, 2));
        assert!(lines.iter().all(|l| text_width_px(l, sc) <= 492));
        assert_eq!(lines.join(" "), d.title);
        let short = Decor {
            title: "short",
            ..d
        };
        assert_eq!(short.title_layout(), (vec!["short".to_string()], 2));
        assert_eq!(fit_text("abcdefghij", 1, 48), "abcd..");
    }

    #[test]
    fn rgb_to_png_round_trips() {
        let (w, h) = (5u32, 3u32);
        let rgb: Vec<u8> = (0..w * h * 3).map(|i| (i * 7 % 256) as u8).collect();
        let pm = decode(&rgb_to_png(&rgb, w, h).expect("png"));
        assert_eq!((pm.width(), pm.height()), (w, h));
        let p = rgb_at(&pm, 2, 1);
        let i = ((w + 2) * 3) as usize;
        assert_eq!(p, (rgb[i], rgb[i + 1], rgb[i + 2]));
        assert!(matches!(
            rgb_to_png(&rgb[1..], w, h),
            Err(PlotError::LengthMismatch { .. })
        ));
        assert!(matches!(
            rgb_to_png(&[], 0, 0),
            Err(PlotError::BadSize { .. })
        ));
    }

    #[test]
    fn output_is_deterministic() {
        let (nx, ny, h) = cone();
        let map = HeightMap {
            nx,
            ny,
            cell_m: 1.0,
            heights_m: &h,
        };
        let a = map_png(&map, &[], &[], "det", 500).expect("map");
        let b = map_png(&map, &[], &[], "det", 500).expect("map");
        assert_eq!(a, b);
    }
}
