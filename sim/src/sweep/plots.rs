//! PNG plots of a merged campaign, drawn with plotters' bitmap backend and
//! the shipped Liberation Sans font (SIL Open Font License 1.1,
//! `sim/assets/fonts/`), through ab_glyph; the font, its registration and
//! the supersampling are shared with the figures of [`crate::report::plot`].
//!
//! - [`line_png`]: a quantity against one swept key, one series per level
//!   of another key, each point with a vertical bar (a Wilson interval or
//!   ± one standard deviation), the legend outside the data on the right.
//! - [`heatmap_png`]: a quantity over the levels of two swept keys, one cell
//!   per pair of levels, its value written in the cell, a viridis colour bar
//!   (the matplotlib default map; anchors from its published table). Empty
//!   cells (no completed run) are light grey.
//!
//! Inputs are plain numbers and labels; x positions of the line plot are the
//! levels' values (or indices), and only the levels are ticked. Output is
//! encoded PNG bytes (RGB8). Drawing is deterministic: same input, same bytes.
//! Nothing here reads or writes files.

use anyhow::{anyhow, Result};
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontTransform;

use crate::report::plot::{downsample, fs, px};

/// Tableau 10, as the project's other plots.
const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// One point of a line series: its value and the ends of its bar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Position on the x axis.
    pub x: f64,
    /// Value.
    pub y: f64,
    /// Lower end of the bar.
    pub lo: f64,
    /// Upper end of the bar.
    pub hi: f64,
}

/// One series of a [`LinePlot`].
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points, in x order.
    pub points: Vec<Point>,
}

/// A quantity against one swept key.
#[derive(Clone, Debug)]
pub struct LinePlot {
    /// Title.
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// Ticks: (position, label), one per level.
    pub ticks: Vec<(f64, String)>,
    /// Series.
    pub series: Vec<Series>,
    /// Fixed y range (None: the data's, padded).
    pub y_range: Option<(f64, f64)>,
}

/// A quantity over two swept keys.
#[derive(Clone, Debug)]
pub struct HeatMap {
    /// Title.
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// Labels of the x levels (columns).
    pub x_levels: Vec<String>,
    /// y axis label.
    pub y_label: String,
    /// Labels of the y levels (rows, bottom to top).
    pub y_levels: Vec<String>,
    /// Values, row-major: `cells[iy * nx + ix]`.
    pub cells: Vec<Option<f64>>,
    /// Text of each cell (lines split by `\n`).
    pub text: Vec<String>,
    /// Colour-bar label.
    pub z_label: String,
    /// Fixed colour range (None: the data's).
    pub z_range: Option<(f64, f64)>,
}

/// A linear axis ticked only at given positions (the levels of a key).
#[derive(Clone, Debug)]
struct Ticked {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        if self.hi == self.lo {
            return (limit.0 + limit.1) / 2;
        }
        let f = (v - self.lo) / (self.hi - self.lo);
        let len = f64::from(limit.1 - limit.0);
        if len >= 0.0 {
            limit.0 + (len * f + 1e-3).floor() as i32
        } else {
            limit.0 + (len * f - 1e-3).ceil() as i32
        }
    }

    fn key_points<H: KeyPointHint>(&self, _hint: H) -> Vec<f64> {
        self.ticks.clone()
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

const WIDTH: u32 = 1000;
const HEIGHT: u32 = 620;

/// Supersampling factor shared with the simulator's figures.
const S: u32 = crate::report::plot::SUPERSAMPLE;

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plot: {e}")
}

/// Registers the shared plot font.
fn font() -> Result<()> {
    crate::report::plot::font().map_err(err)
}

/// Encodes an RGB8 buffer as PNG.
fn encode(buf: &[u8], w: u32, h: u32) -> Result<Vec<u8>> {
    crate::report::plot::rgb_to_png(buf, w, h).map_err(err)
}

/// A padded range around finite values.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let scale = lo.abs().max(hi.abs()).max(1e-300);
    if hi - lo > 1e-9 * scale {
        let p = 0.06 * (hi - lo);
        (lo - p, hi + p)
    } else {
        let p = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - p, hi + p)
    }
}

/// Draws a [`LinePlot`] as PNG.
pub fn line_png(p: &LinePlot) -> Result<Vec<u8>> {
    font()?;
    let (w, h) = (WIDTH, HEIGHT);
    let mut buf = vec![255u8; (w * h * S * S * 3) as usize];
    let legend_w = {
        let longest = p
            .series
            .iter()
            .map(|s| s.label.chars().count())
            .max()
            .unwrap_or(0) as u32;
        (60 + 8 * longest).clamp(140, 360) * S
    };
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w * S, h * S)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (left, right) = root.split_horizontally(w * S - legend_w);
        let xs: Vec<f64> = p.ticks.iter().map(|t| t.0).collect();
        let (x0, x1) = padded(
            xs.iter().copied().fold(f64::INFINITY, f64::min),
            xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        let (y0, y1) = p.y_range.unwrap_or_else(|| {
            let (lo, hi) = p
                .series
                .iter()
                .flat_map(|s| s.points.iter())
                .flat_map(|q| [q.lo, q.hi, q.y])
                .filter(|v| v.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                });
            padded(lo, hi)
        });
        let (y0, y1) = if p.y_range.is_some() {
            (y0 - 0.03 * (y1 - y0), y1 + 0.03 * (y1 - y0))
        } else {
            (y0, y1)
        };
        let ticks = p.ticks.clone();
        let mut chart = ChartBuilder::on(&left)
            .caption(&p.title, fs(22))
            .margin(px(14))
            .x_label_area_size(px(52))
            .y_label_area_size(px(78))
            .build_cartesian_2d(
                Ticked {
                    lo: x0,
                    hi: x1,
                    ticks: xs.clone(),
                },
                y0..y1,
            )
            .map_err(err)?;
        let fmt = move |v: &f64| -> String {
            ticks
                .iter()
                .min_by(|a, b| (a.0 - v).abs().total_cmp(&(b.0 - v).abs()))
                .map(|t| t.1.clone())
                .unwrap_or_default()
        };
        // y ticks with as many decimals as their spacing needs.
        let decimals = (-((y1 - y0) / 8.0).log10()).ceil().clamp(0.0, 8.0) as usize;
        let fy = move |v: &f64| format!("{v:.decimals$}");
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(&p.x_label)
            .y_desc(&p.y_label)
            .x_label_formatter(&fmt)
            .y_label_formatter(&fy)
            .y_labels(8)
            .label_style(fs(15))
            .axis_desc_style(fs(17))
            .draw()
            .map_err(err)?;
        for (i, s) in p.series.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            chart
                .draw_series(LineSeries::new(
                    s.points.iter().map(|q| (q.x, q.y)),
                    c.stroke_width(px(2) as u32),
                ))
                .map_err(err)?;
            chart
                .draw_series(s.points.iter().map(|q| {
                    ErrorBar::new_vertical(
                        q.x,
                        q.lo,
                        q.y,
                        q.hi,
                        c.stroke_width(px(1) as u32),
                        px(10) as u32,
                    )
                }))
                .map_err(err)?;
            chart
                .draw_series(
                    s.points
                        .iter()
                        .map(|q| Circle::new((q.x, q.y), px(4), c.filled())),
                )
                .map_err(err)?;
        }
        // The legend, outside the axes.
        let font = fs(15).into_font().color(&BLACK);
        for (i, s) in p.series.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            let y = px(70 + 26 * i as i32);
            right
                .draw(&PathElement::new(
                    vec![(px(4), y), (px(30), y)],
                    c.stroke_width(px(2) as u32),
                ))
                .map_err(err)?;
            right
                .draw(&Circle::new((px(17), y), px(4), c.filled()))
                .map_err(err)?;
            right
                .draw(&Text::new(
                    s.label.clone(),
                    (px(38), y),
                    font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
                ))
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    encode(&downsample(&buf, w, h), w, h)
}

/// Viridis at `t` in [0, 1] ([`crate::report::plot::viridis`]) as a
/// plotters colour.
pub fn viridis(t: f64) -> RGBColor {
    let c = crate::report::plot::viridis(t);
    RGBColor(c.0, c.1, c.2)
}

/// Draws a [`HeatMap`] as PNG.
pub fn heatmap_png(m: &HeatMap) -> Result<Vec<u8>> {
    font()?;
    let (nx, ny) = (m.x_levels.len().max(1), m.y_levels.len().max(1));
    let (w, h) = (WIDTH, HEIGHT.max(200 + 40 * ny as u32).min(2000));
    let mut buf = vec![255u8; (w * h * S * S * 3) as usize];
    let (z0, z1) = m.z_range.unwrap_or_else(|| {
        let (lo, hi) = m
            .cells
            .iter()
            .flatten()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let scale = lo.abs().max(hi.abs()).max(1e-300);
        if lo.is_finite() && hi - lo > 1e-9 * scale {
            (lo, hi)
        } else if lo.is_finite() {
            let d = if lo == 0.0 { 0.5 } else { 0.05 * lo.abs() };
            (lo - d, hi + d)
        } else {
            (0.0, 1.0)
        }
    });
    let norm = |v: f64| (v - z0) / (z1 - z0);
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w * S, h * S)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let bar_w = 150 * S;
        let (left, right) = root.split_horizontally(w * S - bar_w);
        let xl = m.x_levels.clone();
        let yl = m.y_levels.clone();
        let centres = |n: usize| (0..n).map(|i| i as f64 + 0.5).collect::<Vec<f64>>();
        let label_w = 10 + 8 * yl.iter().map(|s| s.chars().count()).max().unwrap_or(1) as u32;
        let mut chart = ChartBuilder::on(&left)
            .caption(&m.title, fs(22))
            .margin(px(14))
            .x_label_area_size(px(52))
            .y_label_area_size((label_w.clamp(60, 220) + 30) * S)
            .build_cartesian_2d(
                Ticked {
                    lo: 0.0,
                    hi: nx as f64,
                    ticks: centres(nx),
                },
                Ticked {
                    lo: 0.0,
                    hi: ny as f64,
                    ticks: centres(ny),
                },
            )
            .map_err(err)?;
        let pick = |labels: &[String], v: f64| -> String {
            let i = v.floor();
            if i >= 0.0 && (i as usize) < labels.len() {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        };
        let fx = |v: &f64| pick(&xl, *v);
        let fy = |v: &f64| pick(&yl, *v);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(&m.x_label)
            .y_desc(&m.y_label)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style(fs(15))
            .axis_desc_style(fs(17))
            .draw()
            .map_err(err)?;
        for iy in 0..ny {
            for ix in 0..nx {
                let k = iy * nx + ix;
                let v = m.cells.get(k).copied().flatten();
                let fill = v.map_or(RGBColor(225, 225, 225), |v| viridis(norm(v)));
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(ix as f64, iy as f64), (ix as f64 + 1.0, iy as f64 + 1.0)],
                        fill.filled(),
                    )))
                    .map_err(err)?;
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(ix as f64, iy as f64), (ix as f64 + 1.0, iy as f64 + 1.0)],
                        WHITE.stroke_width(px(1) as u32),
                    )))
                    .map_err(err)?;
                let text = m.text.get(k).cloned().unwrap_or_default();
                let lines: Vec<&str> = text.lines().collect();
                let dark = v.is_some_and(|v| norm(v) < 0.6);
                let col = if dark { WHITE } else { BLACK };
                let n = lines.len() as f64;
                for (j, line) in lines.iter().enumerate() {
                    // Lines stacked about the cell centre, in data units.
                    let dy = (n - 1.0) / 2.0 - j as f64;
                    let cell_px = (f64::from(h) - 110.0) / ny as f64;
                    let y = iy as f64 + 0.5 + dy * 20.0 / cell_px;
                    let size = if j == 0 { 17 } else { 13 };
                    chart
                        .draw_series(std::iter::once(Text::new(
                            (*line).to_owned(),
                            (ix as f64 + 0.5, y),
                            fs(size)
                                .into_font()
                                .color(&col)
                                .pos(Pos::new(HPos::Center, VPos::Center)),
                        )))
                        .map_err(err)?;
                }
            }
        }
        // Colour bar.
        let (top, bottom) = (px(60), px(h as i32 - 80));
        let (bx0, bx1) = (px(16), px(40));
        for y in top..bottom {
            let t = 1.0 - f64::from(y - top) / f64::from(bottom - top - 1);
            right
                .draw(&Rectangle::new(
                    [(bx0, y), (bx1, y + 1)],
                    viridis(t).filled(),
                ))
                .map_err(err)?;
        }
        right
            .draw(&Rectangle::new(
                [(bx0, top), (bx1, bottom)],
                BLACK.stroke_width(px(1) as u32),
            ))
            .map_err(err)?;
        let font = fs(14).into_font().color(&BLACK);
        for k in 0..=4 {
            let t = f64::from(k) / 4.0;
            let y = bottom - ((f64::from(bottom - top)) * t).round() as i32;
            right
                .draw(&PathElement::new(
                    vec![(bx1, y), (bx1 + px(5), y)],
                    BLACK.stroke_width(px(1) as u32),
                ))
                .map_err(err)?;
            right
                .draw(&Text::new(
                    super::merge::short(z0 + t * (z1 - z0)),
                    (bx1 + px(8), y),
                    font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
                ))
                .map_err(err)?;
        }
        // The quantity's name along the bar, read bottom to top, right of
        // the tick labels (a long dotted key does not fit across the strip).
        right
            .draw(&Text::new(
                m.z_label.clone(),
                (bx1 + px(78), (top + bottom) / 2),
                fs(14)
                    .into_font()
                    .transform(FontTransform::Rotate270)
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Center, VPos::Center)),
            ))
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    encode(&downsample(&buf, w, h), w, h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plots_are_png_and_deterministic() {
        let lp = LinePlot {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            ticks: vec![(0.0, "a".into()), (1.0, "b".into())],
            series: vec![Series {
                label: "s".into(),
                points: vec![
                    Point {
                        x: 0.0,
                        y: 0.5,
                        lo: 0.2,
                        hi: 0.8,
                    },
                    Point {
                        x: 1.0,
                        y: 0.7,
                        lo: 0.4,
                        hi: 0.9,
                    },
                ],
            }],
            y_range: Some((0.0, 1.0)),
        };
        let a = line_png(&lp).unwrap();
        assert_eq!(&a[1..4], b"PNG");
        assert_eq!(a, line_png(&lp).unwrap());
        let hm = HeatMap {
            title: "h".into(),
            x_label: "x".into(),
            x_levels: vec!["1".into(), "2".into()],
            y_label: "y".into(),
            y_levels: vec!["p".into()],
            cells: vec![Some(0.25), None],
            text: vec!["25%\n1/4".into(), String::new()],
            z_label: "z".into(),
            z_range: None,
        };
        let b = heatmap_png(&hm).unwrap();
        assert_eq!(&b[1..4], b"PNG");
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
    }
}
