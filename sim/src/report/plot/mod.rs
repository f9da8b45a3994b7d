//! PNG figures for the simulator's outputs, drawn with plotters' bitmap
//! backend and the shipped Liberation Sans font (SIL Open Font License 1.1,
//! `sim/assets/fonts/`) through ab_glyph: anti-aliased, proportional text.
//!
//! - [`map_png`]: Fig. 4a, a top-down elevation map (hill-shaded relief plus
//!   contour lines from the `contour` crate's marching squares) with rover
//!   paths, start (ring) and end (cross) of every path, a legend and a colour
//!   bar beside the map, equal aspect.
//! - [`scatter_png`]: Fig. 5, slope estimate (y) against ground truth (x) in
//!   degrees with the identity line (dashed) and a best-fit line.
//! - [`xy_png`]: generic x-y line / point plot.
//! - [`draw_text_rgb`], [`draw_lines_rgb`] (tiny-skia strokes): annotate an existing RGB8 image
//!   (Fig. 4c); [`rgb_to_png`] encodes it.
//!
//! Axes, ticks, tick labels and text come from plotters. What no crate does
//! is here: the hill-shade raster, the colour bar, the start and end
//! markers, and the legend, which is placed in a corner of the plot that
//! holds no data, or outside the plot when every corner holds some, so it
//! never covers data.
//!
//! Inputs and frames: map coordinates are world metres, x east to the right,
//! y north up. A [`HeightMap`] is node based: sample `heights_m[iy * nx + ix]`
//! sits at `(ix * cell_m, iy * cell_m)`, so the map covers
//! `[0, (nx-1) cell_m] x [0, (ny-1) cell_m]` and `iy = 0` is the southern
//! (bottom) row. Scatter inputs are degrees. Pixel coordinates (text, lines on
//! RGB images) are image pixels, x right, y down, pixel (i, j) covering
//! `[i, i+1) x [j, j+1)`. Outputs are encoded PNG bytes (RGB8) or in-place
//! edits of RGB8 buffers.
//!
//! Figures are drawn at [`SUPERSAMPLE`] times their size and averaged down,
//! which smooths lines and halves the text's per-glyph rounding.
//!
//! Bad input policy: nothing here panics on input. Non-finite points are
//! skipped (a non-finite point breaks a polyline into pieces); non-finite
//! heights are drawn as "no data" grey and contours break around them. A plot
//! with no finite data at all is an error ([`PlotError::NoData`]), except
//! [`xy_png`] when both ranges are given, which then draws empty axes. Zero or
//! huge image sizes are [`PlotError::BadSize`].
//!
//! Deliberately not done: file IO (callers write the bytes), log axes,
//! contour labels along the lines (the colour bar carries the levels).
//! Output is deterministic: the same input gives the same bytes.
//!
//! References: marching squares (W. E. Lorensen and H. E. Cline, "Marching
//! cubes", SIGGRAPH 1987, in its 2-D form, as implemented by the `contour`
//! crate after d3-contour); hill shading (B. K. P. Horn, "Hill shading and the
//! reflectance map", Proc. IEEE 69(1), 1981, Lambertian form); colours from
//! the Tableau 10 palette.

mod legend;
mod map;
mod xy;

pub use map::{contour_interval_m, contour_lines, map_png};
pub use xy::{scatter_png, xy_png};

use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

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

    /// The plotters colour.
    fn c(self) -> RGBColor {
        RGBColor(self.0, self.1, self.2)
    }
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

/// Viridis at `t` in [0, 1] (matplotlib's map, linear between 9 anchors).
pub fn viridis(t: f64) -> Rgb {
    const A: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let f = t * (A.len() - 1) as f64;
    let i = (f.floor() as usize).min(A.len() - 2);
    let u = f - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + u * (f64::from(b) - f64::from(a))).round() as u8;
    Rgb(
        mix(A[i].0, A[i + 1].0),
        mix(A[i].1, A[i + 1].1),
        mix(A[i].2, A[i + 1].2),
    )
}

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

/// One open line or closed ring of a contour level, from [`contour_lines`].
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
    /// The plot font could not be loaded, or plotters failed to draw.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
}

/// Largest image side accepted, pixels.
pub const MAX_SIDE_PX: u32 = 8192;
/// Smallest image side accepted by the plot functions, pixels.
pub const MIN_SIDE_PX: u32 = 120;
/// Height of the image made by [`scatter_png`], pixels; it is as wide, or
/// wider by the legend when the legend fits in no empty corner.
pub const SCATTER_SIZE_PX: u32 = 720;
/// Figures are drawn this many times larger and averaged down.
pub const SUPERSAMPLE: u32 = 2;

// ---------------------------------------------------------------------------
// Font and canvas, shared with the campaign plots
// ---------------------------------------------------------------------------

/// The font family name registered with plotters.
pub(crate) const FAMILY: &str = "sans-serif";

/// Liberation Sans Regular (OFL 1.1).
static FONT: &[u8] = include_bytes!("../../../assets/fonts/LiberationSans-Regular.ttf");

/// Registers the font with plotters, once per process.
pub(crate) fn font() -> Result<(), PlotError> {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *DONE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Draw("cannot load the plot font".into()))
    }
}

/// `n` output pixels in drawing pixels.
pub(crate) const fn px(n: i32) -> i32 {
    n * SUPERSAMPLE as i32
}

/// A font of `n` output pixels, in drawing pixels.
pub(crate) fn fs(n: i32) -> (&'static str, i32) {
    (FAMILY, px(n))
}

/// Averages `SUPERSAMPLE`² blocks of an RGB8 buffer of `w × h` output pixels.
pub(crate) fn downsample(big: &[u8], w: u32, h: u32) -> Vec<u8> {
    let (w, h, s) = (w as usize, h as usize, SUPERSAMPLE as usize);
    let bw = w * s;
    let n = (s * s) as u32;
    let mut out = vec![0u8; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                let mut sum = 0u32;
                for dy in 0..s {
                    for dx in 0..s {
                        sum += u32::from(big[((y * s + dy) * bw + x * s + dx) * 3 + c]);
                    }
                }
                out[(y * w + x) * 3 + c] = ((sum + n / 2) / n) as u8;
            }
        }
    }
    out
}

/// A plotters error as a [`PlotError`].
pub(crate) fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// The drawing area over a supersampled buffer.
pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// A white supersampled RGB8 buffer for a `w × h` figure.
pub(crate) fn canvas(w: u32, h: u32) -> Result<Vec<u8>, PlotError> {
    if !(MIN_SIDE_PX..=MAX_SIDE_PX).contains(&w) || !(MIN_SIDE_PX..=MAX_SIDE_PX).contains(&h) {
        return Err(PlotError::BadSize {
            width_px: w,
            height_px: h,
        });
    }
    font()?;
    Ok(vec![
        255u8;
        (w * h * SUPERSAMPLE * SUPERSAMPLE * 3) as usize
    ])
}

/// Averages a supersampled canvas down and encodes it.
pub(crate) fn finish(big: &[u8], w: u32, h: u32) -> Result<Vec<u8>, PlotError> {
    encode_rgb(&downsample(big, w, h), w, h)
}

/// Encodes RGB8 as PNG with the `image` crate.
fn encode_rgb(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, PlotError> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(rgb, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| PlotError::Encode(e.to_string()))?;
    Ok(out)
}

/// Width and height of `text` in a font of `size` drawing pixels.
pub(crate) fn text_size(text: &str, size: i32) -> (i32, i32) {
    (FAMILY, size)
        .into_font()
        .box_size(text)
        .map_or((size * text.chars().count() as i32 / 2, size), |(w, h)| {
            (w as i32, h as i32)
        })
}

/// Draws `text` with its baseline at `y` and its left, centre or right at `x`.
pub(crate) fn text_at(
    area: &Area,
    text: &str,
    (x, y): (i32, i32),
    size: i32,
    color: Rgb,
    h: HPos,
) -> Result<(), PlotError> {
    // plotters' ab_glyph text puts the baseline half a size below the top anchor.
    let style = (FAMILY, size)
        .into_font()
        .color(&color.c())
        .pos(Pos::new(h, VPos::Top));
    area.draw(&Text::new(text.to_owned(), (x, y - size / 2), style))
        .map_err(draw_err)
}

/// A title that fits `avail` drawing pixels: at `size`, else smaller (down to
/// 70 %), else wrapped at spaces into lines at that smaller size.
pub(crate) fn fit_title(title: &str, size: i32, avail: i32) -> (Vec<String>, i32) {
    let mut s = size;
    while s > size * 7 / 10 && text_size(title, s).0 > avail {
        s -= 1;
    }
    if text_size(title, s).0 <= avail {
        return (vec![title.to_owned()], s);
    }
    let mut lines: Vec<String> = Vec::new();
    for word in title.split(' ') {
        match lines.last_mut() {
            Some(l) if text_size(&format!("{l} {word}"), s).0 <= avail => {
                l.push(' ');
                l.push_str(word);
            }
            _ => lines.push(word.to_owned()),
        }
    }
    (lines, s)
}

/// Draws a fitted title centred at the top of `area`; returns the drawing
/// pixels it takes from the top.
pub(crate) fn draw_title(area: &Area, title: &str, size: i32) -> Result<i32, PlotError> {
    if title.is_empty() {
        return Ok(px(8));
    }
    let w = area.dim_in_pixel().0 as i32;
    let (lines, s) = fit_title(title, size, w - px(16));
    let line_h = s * 13 / 10;
    for (i, l) in lines.iter().enumerate() {
        text_at(
            area,
            l,
            (w / 2, px(6) + s + i as i32 * line_h),
            s,
            Rgb::BLACK,
            HPos::Center,
        )?;
    }
    Ok(px(6) + lines.len() as i32 * line_h + px(4))
}

/// A tick-label formatter for `n` labels over `[lo, hi]`: as many decimals as
/// the tick spacing plotters picks needs, and no "-0".
pub(crate) fn tick_format(lo: f64, hi: f64, n: usize) -> impl Fn(&f64) -> String {
    let kp = RangedCoordf64::from(lo..hi).key_points(n);
    let step = kp
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let decimals = if step.is_finite() && step > 0.0 {
        (-(step.log10() + 1e-9).floor()).clamp(0.0, 9.0) as usize
    } else {
        1
    };
    move |v: &f64| {
        let s = format!("{v:.decimals$}");
        if s.trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            s.trim_start_matches('-').to_owned()
        } else {
            s
        }
    }
}

/// Pieces of the polyline `pts` inside `[x0, x1] x [y0, y1]` (Liang-Barsky
/// clipping per segment); non-finite points break the line.
pub(crate) fn clip_polyline(
    pts: &[[f64; 2]],
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let inside = |p: [f64; 2]| p[0] >= x0 && p[0] <= x1 && p[1] >= y0 && p[1] <= y1;
    let finite = |p: [f64; 2]| p[0].is_finite() && p[1].is_finite();
    let mut flush = |cur: &mut Vec<(f64, f64)>| {
        if !cur.is_empty() {
            out.push(std::mem::take(cur));
        }
    };
    if pts.len() == 1 && finite(pts[0]) && inside(pts[0]) {
        return vec![vec![(pts[0][0], pts[0][1])]];
    }
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if !(finite(a) && finite(b)) {
            flush(&mut cur);
            continue;
        }
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let mut keep = true;
        for (p, q) in [
            (-dx, a[0] - x0),
            (dx, x1 - a[0]),
            (-dy, a[1] - y0),
            (dy, y1 - a[1]),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    keep = false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        if !keep || t0 > t1 {
            flush(&mut cur);
            continue;
        }
        let s = (a[0] + t0 * dx, a[1] + t0 * dy);
        let e = (a[0] + t1 * dx, a[1] + t1 * dy);
        if cur.last() != Some(&s) {
            flush(&mut cur);
            cur.push(s);
        }
        cur.push(e);
        if t1 < 1.0 {
            flush(&mut cur);
        }
    }
    flush(&mut cur);
    out
}

/// Draws the plot frame (a box around the plot area) in drawing pixels.
pub(crate) fn frame_box(area: &Area, (l, t, r, b): (i32, i32, i32, i32)) -> Result<(), PlotError> {
    area.draw(&PathElement::new(
        vec![(l, t), (r, t), (r, b), (l, b), (l, t)],
        BLACK.stroke_width(px(1) as u32),
    ))
    .map_err(draw_err)
}

/// Where a figure's plot area and legend landed, in output pixels, and the
/// data ranges of the plot area (for tests and callers that overlay).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Frame {
    /// Plot area: left, top, right, bottom, output pixels.
    pub plot: [f64; 4],
    /// Data range along x: left and right edges.
    pub x: (f64, f64),
    /// Data range along y: bottom and top edges.
    pub y: (f64, f64),
    /// Legend box (left, top, right, bottom), output pixels, if drawn.
    pub legend: Option<[f64; 4]>,
}

impl Frame {
    /// A frame from drawing-pixel rectangles.
    pub(crate) fn new(
        (l, t, r, b): (i32, i32, i32, i32),
        x: (f64, f64),
        y: (f64, f64),
        legend: Option<((i32, i32), (i32, i32))>,
    ) -> Frame {
        let s = f64::from(SUPERSAMPLE);
        let o = |v: i32| f64::from(v) / s;
        Frame {
            plot: [o(l), o(t), o(r), o(b)],
            x,
            y,
            legend: legend.map(|((x, y), (w, h))| [o(x), o(y), o(x + w), o(y + h)]),
        }
    }

    /// Output-pixel position of data point `(x, y)`.
    #[cfg(test)]
    pub(crate) fn px(&self, x: f64, y: f64) -> (f64, f64) {
        let [l, t, r, b] = self.plot;
        (
            l + (x - self.x.0) / (self.x.1 - self.x.0) * (r - l),
            b - (y - self.y.0) / (self.y.1 - self.y.0) * (b - t),
        )
    }
}

/// The plot rectangle (left, top, right, bottom) of a chart, drawing pixels.
pub(crate) fn plot_rect<X: Ranged, Y: Ranged>(
    chart: &ChartContext<BitMapBackend, Cartesian2d<X, Y>>,
) -> (i32, i32, i32, i32) {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    (xr.start, yr.start, xr.end, yr.end)
}

// ---------------------------------------------------------------------------
// Annotating RGB8 images
// ---------------------------------------------------------------------------

/// Draws `text` onto an RGB8 image (`rgb.len() >= width * height * 3`,
/// row-major, 3 bytes per pixel) in the plot font, `size_px` pixels per em,
/// anti-aliased, on a translucent box (dark behind light text, light behind
/// dark text) so it reads on any background. `(x, y)` is the top-left corner
/// of the box. Clipped at the image border; does nothing if the buffer is
/// smaller than `width * height * 3` or the font cannot be loaded.
#[allow(clippy::too_many_arguments)] // the signature the glue code calls
pub fn draw_text_rgb(
    rgb: &mut [u8],
    width: u32,
    height: u32,
    x: i32,
    y: i32,
    text: &str,
    size_px: u32,
    color: Rgb,
) {
    let n = (width as usize) * (height as usize) * 3;
    if rgb.len() < n || width == 0 || height == 0 || font().is_err() || text.is_empty() {
        return;
    }
    let size = size_px.clamp(4, 512) as i32;
    let luma = 299 * u32::from(color.0) + 587 * u32::from(color.1) + 114 * u32::from(color.2);
    let back = if luma > 128_000 { BLACK } else { WHITE };
    let area = BitMapBackend::with_buffer(&mut rgb[..n], (width, height)).into_drawing_area();
    let (tw, _) = text_size(text, size);
    let pad = (size / 3).max(2);
    let (bw, bh) = (tw + 2 * pad, size * 5 / 4 + 2 * pad);
    // Drawing errors on a borrowed buffer cannot leave it half valid: ignore.
    let _ = area.draw(&Rectangle::new(
        [(x, y), (x + bw, y + bh)],
        back.mix(0.55).filled(),
    ));
    let _ = text_at(
        &area,
        text,
        (x + pad, y + pad + size),
        size,
        color,
        HPos::Left,
    );
    let _ = area.present();
}

/// One line segment for [`draw_lines_rgb`]: from `a` to `b` in pixel
/// coordinates (pixel `i` covers `[i, i + 1)`), `thickness_px` wide, with
/// round ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Start, pixels.
    pub a: [f64; 2],
    /// End, pixels.
    pub b: [f64; 2],
    /// Stroke width, pixels.
    pub thickness_px: f64,
    /// Colour.
    pub color: Rgb,
}

/// Draws anti-aliased line segments onto an RGB8 image (row-major,
/// `width * height * 3` bytes) with tiny-skia's stroker and rasteriser.
/// Segments with a non-finite coordinate or a non-positive or non-finite
/// thickness are skipped; a too small buffer draws nothing.
pub fn draw_lines_rgb(rgb: &mut [u8], width: u32, height: u32, segments: &[Segment]) {
    if (rgb.len() as u64) < (width as u64) * (height as u64) * 3 {
        return;
    }
    let Some(mut pm) = tiny_skia::Pixmap::new(width, height) else {
        return;
    };
    // Opaque pixels: premultiplied RGBA equals straight RGBA.
    for (d, s) in pm.data_mut().chunks_exact_mut(4).zip(rgb.chunks_exact(3)) {
        d[..3].copy_from_slice(s);
        d[3] = 255;
    }
    let mut paint = tiny_skia::Paint {
        anti_alias: true,
        ..Default::default()
    };
    // Far outside the image is as good as infinitely far; keeps f32 sane.
    let px = |v: f64| v.clamp(-1e6, 1e6) as f32;
    for s in segments {
        let finite = s.a.iter().chain(s.b.iter()).all(|v| v.is_finite());
        if !(finite && s.thickness_px.is_finite() && s.thickness_px > 0.0) {
            continue;
        }
        let mut pb = tiny_skia::PathBuilder::new();
        pb.move_to(px(s.a[0]), px(s.a[1]));
        pb.line_to(px(s.b[0]), px(s.b[1]));
        let Some(path) = pb.finish() else {
            continue;
        };
        paint.set_color_rgba8(s.color.0, s.color.1, s.color.2, 255);
        let stroke = tiny_skia::Stroke {
            width: s.thickness_px.min(1e4) as f32,
            line_cap: tiny_skia::LineCap::Round,
            ..Default::default()
        };
        pm.stroke_path(
            &path,
            &paint,
            &stroke,
            tiny_skia::Transform::identity(),
            None,
        );
    }
    for (s, d) in pm.data().chunks_exact(4).zip(rgb.chunks_exact_mut(3)) {
        d.copy_from_slice(&s[..3]);
    }
}

/// [`draw_lines_rgb`] for one segment.
pub fn draw_line_rgb(
    rgb: &mut [u8],
    width: u32,
    height: u32,
    a: [f64; 2],
    b: [f64; 2],
    thickness_px: f64,
    color: Rgb,
) {
    let seg = Segment {
        a,
        b,
        thickness_px,
        color,
    };
    draw_lines_rgb(rgb, width, height, &[seg]);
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
    let n = width as usize * height as usize * 3;
    if rgb.len() != n {
        return Err(PlotError::LengthMismatch {
            what: "rgb buffer and width * height * 3",
            a: rgb.len(),
            b: n,
        });
    }
    encode_rgb(rgb, width, height)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Decodes a PNG into (width, height, RGB8).
    pub(crate) fn decode(png: &[u8]) -> (u32, u32, Vec<u8>) {
        let img = image::load_from_memory(png).expect("valid PNG").to_rgb8();
        let (w, h) = img.dimensions();
        (w, h, img.into_raw())
    }

    #[test]
    fn text_on_rgb_is_anti_aliased_and_bounded() {
        let (w, h) = (200u32, 60u32);
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        draw_text_rgb(&mut rgb, w, h, 4, 4, "Slope 12.5", 20, Rgb::YELLOW);
        let px = |x: u32, y: u32| &rgb[((y * w + x) * 3) as usize..((y * w + x) * 3 + 3) as usize];
        let full = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| px(x, y) == [255, 230, 0])
            .count();
        // Edge pixels of the glyphs mix yellow into the (light) box: anti-aliased.
        let partial = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let p = px(x, y);
                p[0] > 150 && p[2] < 100 && p != [255, 230, 0] && p[1] < 225
            })
            .count();
        assert!(full > 40, "{full} fully yellow pixels");
        assert!(partial > 20, "{partial} partly covered pixels");
        // Nothing is drawn right of the text box (proportional width, well short of 200 px).
        let right = (0..h).filter(|&y| px(190, y) != [0, 0, 0]).count();
        assert_eq!(right, 0);
        // Outside the image and with a short buffer: no panic, no change.
        draw_text_rgb(&mut rgb, w, h, -500, 900, "far away", 30, Rgb::WHITE);
        let mut short = vec![7u8; 10];
        draw_text_rgb(&mut short, w, h, 0, 0, "x", 12, Rgb::WHITE);
        draw_line_rgb(&mut short, w, h, [0.0, 0.0], [5.0, 5.0], 2.0, Rgb::WHITE);
        assert!(short.iter().all(|&v| v == 7));
    }

    #[test]
    fn lines_on_rgb_buffers() {
        let (w, h) = (64u32, 32u32);
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        draw_line_rgb(&mut rgb, w, h, [2.0, 16.5], [60.0, 16.5], 3.0, Rgb::RED);
        let at = |x: u32, y: u32| &rgb[((y * w + x) * 3) as usize..((y * w + x) * 3 + 3) as usize];
        assert_eq!(at(30, 16), &[214, 39, 40]);
        assert_eq!(at(30, 5), &[0, 0, 0]);
        draw_line_rgb(&mut rgb, w, h, [f64::NAN, 0.0], [1.0, 1.0], 3.0, Rgb::WHITE);
        draw_line_rgb(&mut rgb, w, h, [-1e300, 0.0], [1e300, 1.0], 3.0, Rgb::WHITE);
    }

    #[test]
    fn rgb_to_png_round_trips() {
        let (w, h) = (5u32, 3u32);
        let rgb: Vec<u8> = (0..w * h * 3).map(|i| (i * 7 % 256) as u8).collect();
        let (dw, dh, back) = decode(&rgb_to_png(&rgb, w, h).expect("png"));
        assert_eq!((dw, dh), (w, h));
        assert_eq!(back, rgb);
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
    fn tick_labels_titles_and_clipping() {
        let f = tick_format(0.0, 1.0, 11);
        assert_eq!(f(&0.30000000000000004), "0.3");
        assert_eq!(f(&-0.0), "0.0");
        let f = tick_format(-20.0, 30.0, 6);
        assert_eq!(f(&20.0), "20");
        assert_eq!(f(&-0.0), "0");
        font().expect("font");
        let title = "a rather long title that cannot fit on one line at all";
        let (lines, s) = fit_title(title, px(20), px(200));
        assert!(lines.len() >= 2, "{lines:?}");
        assert!(lines.iter().all(|l| text_size(l, s).0 <= px(200)));
        assert_eq!(lines.join(" "), title);
        assert_eq!(
            fit_title("short", px(20), px(300)),
            (vec!["short".into()], px(20))
        );
        // Proportional font: "iii" is much narrower than "MMM".
        assert!(text_size("iii", 40).0 * 2 < text_size("MMM", 40).0);
        let r = (0.0, 10.0, 0.0, 10.0);
        let pieces = clip_polyline(&[[-5.0, 5.0], [5.0, 5.0], [15.0, 5.0]], r);
        assert_eq!(pieces, vec![vec![(0.0, 5.0), (5.0, 5.0), (10.0, 5.0)]]);
        let pieces = clip_polyline(
            &[
                [1.0, 1.0],
                [2.0, 1.0],
                [f64::NAN, 1.0],
                [2.0, 2.0],
                [3.0, 3.0],
            ],
            r,
        );
        assert_eq!(pieces.len(), 2);
        assert!(clip_polyline(&[[-5.0, -5.0], [-1.0, 20.0]], r).is_empty());
    }
}
