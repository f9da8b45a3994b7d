//! The x-y figures: [`xy_png`] (lines and points against two linear axes)
//! and [`scatter_png`] (Fig. 5: estimate against ground truth with the
//! identity and best-fit lines).
//!
//! Axes, ticks and labels come from plotters; the legend goes in a corner of
//! the plot that holds no data, else outside on the right.

use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::legend::{dot, free_corner, line, samples_along, Corner, Legend, Swatch};
use super::{
    canvas, clip_polyline, draw_err, draw_title, finish, frame_box, fs, plot_rect, px, text_size,
    tick_format, Area, Frame, PlotError, Rgb, Series, Style, PALETTE, SCATTER_SIZE_PX, SUPERSAMPLE,
};

/// Left margin of a chart, drawing pixels: room for the rotated y description.
const LEFT: i32 = px(10);

type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Font sizes (output pixels) of a figure.
#[derive(Clone, Copy)]
struct Sizes {
    title: i32,
    label: i32,
    desc: i32,
    legend: i32,
}

/// Axis descriptions and label counts of a chart.
struct Axes<'s> {
    x_desc: &'s str,
    y_desc: &'s str,
    x_range: (f64, f64),
    y_range: (f64, f64),
    n_x: usize,
    n_y: usize,
}

/// Width of the y label area: the widest tick label, the rotated axis
/// description and gaps, drawing pixels.
fn y_area_w(ax: &Axes, sz: Sizes) -> i32 {
    let f = tick_format(ax.y_range.0, ax.y_range.1, ax.n_y);
    let widest = ["-".to_owned()]
        .into_iter()
        .chain(
            Ranged::key_points(&RangedCoordf64::from(ax.y_range.0..ax.y_range.1), ax.n_y)
                .iter()
                .map(&f),
        )
        .map(|t| text_size(&t, px(sz.label)).0)
        .max()
        .unwrap_or(0);
    widest + px(14) + px(sz.desc) * 3 / 2
}

/// Builds a chart on `area` with the given right margin, drawing pixels.
fn build<'a, 'b>(
    area: &'a Area<'b>,
    ax: &Axes,
    sz: Sizes,
    right: i32,
) -> Result<Chart<'a, 'b>, PlotError> {
    ChartBuilder::on(area)
        .margin_top(px(6))
        .margin_left(LEFT)
        .margin_right(right)
        .x_label_area_size(px(sz.label) + px(sz.desc) * 2)
        .y_label_area_size(y_area_w(ax, sz))
        .build_cartesian_2d(ax.x_range.0..ax.x_range.1, ax.y_range.0..ax.y_range.1)
        .map_err(draw_err)
}

/// Grid, ticks, labels and the frame.
fn decorate(chart: &mut Chart, ax: &Axes, sz: Sizes) -> Result<(), PlotError> {
    let fx = tick_format(ax.x_range.0, ax.x_range.1, ax.n_x);
    let fy = tick_format(ax.y_range.0, ax.y_range.1, ax.n_y);
    chart
        .configure_mesh()
        .x_labels(ax.n_x)
        .y_labels(ax.n_y)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(ax.x_desc)
        .y_desc(ax.y_desc)
        .label_style(fs(sz.label))
        .axis_desc_style(fs(sz.desc))
        .bold_line_style(RGBColor(222, 222, 222).stroke_width(1))
        .light_line_style(TRANSPARENT)
        .set_all_tick_mark_size(px(4))
        .draw()
        .map_err(draw_err)
}

/// The finite data extent of one axis, widened by 4 % on each side; a
/// zero-width extent is widened by 10 % of its value (or 1).
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    if span.is_finite() && span > f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
        (lo - 0.04 * span, hi + 0.04 * span)
    } else {
        let pad = if lo.abs() > 0.0 { 0.1 * lo.abs() } else { 1.0 };
        (lo - pad, hi + pad)
    }
}

/// Generic x-y plot of `series`.
///
/// Ranges: `Some((lo, hi))` fixes an axis (must be finite, lo < hi, else
/// [`PlotError::BadRange`]); `None` takes the finite data extent widened by 4 %
/// on each side. Points outside the ranges are clipped. Non-finite points are
/// skipped (breaking lines). With no finite point at all: empty axes if both
/// ranges are given, else [`PlotError::NoData`]. Series with an empty label stay
/// out of the legend, which sits in the first plot corner (top right, top
/// left, bottom right, bottom left) that covers no data, else outside to the
/// right of the plot. `size_px = (width, height)`, each side
/// `MIN_SIDE_PX..=MAX_SIDE_PX`.
pub fn xy_png(
    series: &[Series],
    title: &str,
    x_label: &str,
    y_label: &str,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    size_px: (u32, u32),
) -> Result<Vec<u8>, PlotError> {
    xy_figure(series, title, x_label, y_label, x_range, y_range, size_px).map(|(png, _)| png)
}

/// [`xy_png`] with where its plot area and legend landed.
pub(crate) fn xy_figure(
    series: &[Series],
    title: &str,
    x_label: &str,
    y_label: &str,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    (w, h): (u32, u32),
) -> Result<(Vec<u8>, Frame), PlotError> {
    let check = |axis: &'static str, r: Option<(f64, f64)>| match r {
        Some((lo, hi)) if !(lo.is_finite() && hi.is_finite() && lo < hi) => {
            Err(PlotError::BadRange { axis, lo, hi })
        }
        other => Ok(other),
    };
    let x_range = check("x", x_range)?;
    let y_range = check("y", y_range)?;
    let mut buf = canvas(w, h)?;
    let finite: Vec<[f64; 2]> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    // Auto range of one axis over the points inside the other axis' fixed range.
    let extent = |i: usize, fixed: Option<(f64, f64)>| -> Option<(f64, f64)> {
        let other = if i == 0 { y_range } else { x_range };
        let (lo, hi) = finite
            .iter()
            .filter(|p| other.is_none_or(|(lo, hi)| p[1 - i] >= lo && p[1 - i] <= hi))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p[i]), b.max(p[i]))
            });
        fixed.or_else(|| lo.is_finite().then(|| padded(lo, hi)))
    };
    let (Some(xr), Some(yr)) = (extent(0, x_range), extent(1, y_range)) else {
        return Err(PlotError::NoData);
    };
    let big = w.min(h) >= 480;
    let sz = Sizes {
        title: if big { 19 } else { 14 },
        label: if big { 14 } else { 11 },
        desc: if big { 15 } else { 12 },
        legend: if big { 14 } else { 11 },
    };
    let ax = Axes {
        x_desc: x_label,
        y_desc: y_label,
        x_range: xr,
        y_range: yr,
        n_x: (w / 80).clamp(2, 10) as usize,
        n_y: (h / 60).clamp(2, 10) as usize,
    };
    let legend = Legend {
        items: series
            .iter()
            .filter(|s| !s.label.is_empty())
            .map(|s| {
                let sw = match s.style {
                    Style::Line => Swatch::Line(s.color),
                    Style::Points => Swatch::Dot(s.color),
                    Style::LinePoints => Swatch::LineDot(s.color),
                };
                (sw, s.label.clone())
            })
            .collect(),
        size: px(sz.legend),
    };
    let frame;
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w * SUPERSAMPLE, h * SUPERSAMPLE))
            .into_drawing_area();
        let th = draw_title(&root, title, px(sz.title))?;
        let (_, lower) = root.split_vertically(th);
        let dims = legend.dims();
        let mut chart = build(&lower, &ax, sz, px(16))?;
        let r = if series.iter().any(|s| s.style != Style::Line) {
            px(2) + px(1)
        } else {
            px(1)
        };
        let pieces = |chart: &Chart, s: &Series| -> Vec<Vec<(i32, i32)>> {
            let rng = (xr.0, xr.1, yr.0, yr.1);
            if s.style == Style::Points {
                s.points
                    .iter()
                    .filter(|p| p[0] >= xr.0 && p[0] <= xr.1 && p[1] >= yr.0 && p[1] <= yr.1)
                    .map(|p| vec![chart.backend_coord(&(p[0], p[1]))])
                    .collect()
            } else {
                clip_polyline(&s.points, rng)
                    .into_iter()
                    .map(|pc| pc.iter().map(|q| chart.backend_coord(q)).collect())
                    .collect()
            }
        };
        let mut at = None;
        if !legend.items.is_empty() {
            let mut samples = Vec::new();
            for s in series {
                for pc in pieces(&chart, s) {
                    samples_along(&pc, s.style != Style::Points, &mut samples);
                }
            }
            let order = [
                Corner::TopRight,
                Corner::TopLeft,
                Corner::BottomRight,
                Corner::BottomLeft,
            ];
            // Grow the boxes by the marker radius so dots do not touch them.
            let grown = (dims.0 + 2 * r, dims.1 + 2 * r);
            at = free_corner(plot_rect(&chart), grown, &samples, &order)
                .map(|(x, y)| (x + r, y + r));
            if at.is_none() {
                chart = build(&lower, &ax, sz, px(16) + dims.0 + px(10))?;
                let (_, t, rr, _) = plot_rect(&chart);
                at = Some((rr + px(10), t));
            }
        }
        decorate(&mut chart, &ax, sz)?;
        for s in series {
            for pc in pieces(&chart, s) {
                if s.style != Style::Points {
                    line(&root, &pc, s.color, px(2))?;
                }
                if s.style != Style::Line {
                    for &q in &pc {
                        dot(&root, q, r, s.color)?;
                    }
                }
            }
        }
        let rect = plot_rect(&chart);
        frame_box(&root, rect)?;
        if let Some(p) = at {
            legend.draw(&root, p)?;
        }
        frame = Frame::new(rect, xr, yr, at.map(|p| (p, dims)));
        root.present().map_err(draw_err)?;
    }
    Ok((finish(&buf, w, h)?, frame))
}

/// Fig. 5: estimate (y) against ground truth (x), degrees.
///
/// `fit = (a, b)` is the best-fit line `y = a x + b` (drawn solid red; skipped if
/// not finite); the identity line is dashed black. Both axes share one range
/// covering all finite points, and the plot area is square. `legend_lines`
/// (e.g. "n = 60", "r = 0.93") are listed under the line entries, in a legend
/// placed in an empty corner (top left, bottom right, top right, bottom left)
/// of the plot, else outside on the right, which widens the image. The image
/// is [`SCATTER_SIZE_PX`] wide (plus that legend) and as tall as the square
/// plot needs. Pairs with a non-finite member are skipped.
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
    scatter_figure(truth_deg, estimate_deg, fit, legend_lines, title).map(|(png, _)| png)
}

/// [`scatter_png`] with where its plot area and legend landed.
pub(crate) fn scatter_figure(
    truth_deg: &[f64],
    estimate_deg: &[f64],
    fit: (f64, f64),
    legend_lines: &[String],
    title: &str,
) -> Result<(Vec<u8>, Frame), PlotError> {
    if truth_deg.len() != estimate_deg.len() {
        return Err(PlotError::LengthMismatch {
            what: "truth_deg and estimate_deg",
            a: truth_deg.len(),
            b: estimate_deg.len(),
        });
    }
    let pts: Vec<(f64, f64)> = truth_deg
        .iter()
        .zip(estimate_deg)
        .map(|(&x, &y)| (x, y))
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    if pts.is_empty() {
        return Err(PlotError::NoData);
    }
    let (lo, hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0).min(p.1), b.max(p.0).max(p.1))
        });
    let rg = padded(lo, hi);
    let sz = Sizes {
        title: 19,
        label: 14,
        desc: 15,
        legend: 14,
    };
    let ax = Axes {
        x_desc: "ground-truth slope (deg)",
        y_desc: "estimated slope (deg)",
        x_range: rg,
        y_range: rg,
        n_x: 8,
        n_y: 8,
    };
    let (a, b) = fit;
    let fit_ok = a.is_finite() && b.is_finite();
    let blue = PALETTE[0];
    let mut items = vec![
        (Swatch::Dot(blue), "samples".to_owned()),
        (Swatch::Dashed(Rgb::BLACK), "identity y = x".to_owned()),
    ];
    if fit_ok {
        let sign = if b < 0.0 { '-' } else { '+' };
        items.push((
            Swatch::Line(Rgb::RED),
            format!("fit y = {a:.2}x {sign} {:.2}", b.abs()),
        ));
    }
    items.extend(legend_lines.iter().map(|t| (Swatch::None, t.clone())));
    let legend = Legend {
        items,
        size: px(sz.legend),
    };
    let dims = legend.dims();
    font_ready()?;
    // Layout in drawing pixels: a square plot as wide as the image allows.
    let wd = px(SCATTER_SIZE_PX as i32);
    let yw = y_area_w(&ax, sz);
    let xh = px(sz.label) + px(sz.desc) * 2;
    let title_h = {
        let (lines, s) = super::fit_title(title, px(sz.title), wd - px(16));
        if title.is_empty() {
            px(8)
        } else {
            px(6) + lines.len() as i32 * s * 13 / 10 + px(4)
        }
    };
    let side = wd - LEFT - yw - px(16);
    let hd = title_h + px(6) + side + xh;
    let h = (hd / px(1)) as u32 + 1;
    let r = px(3);
    // Where the points, the identity and the fit land on the plot, for the legend.
    let (l, t) = (LEFT + yw, title_h + px(6));
    let to_px = |x: f64, y: f64| {
        (
            l + ((x - rg.0) / (rg.1 - rg.0) * f64::from(side)) as i32,
            t + side - ((y - rg.0) / (rg.1 - rg.0) * f64::from(side)) as i32,
        )
    };
    let mut samples: Vec<(i32, i32)> = pts.iter().map(|p| to_px(p.0, p.1)).collect();
    let lines_data: Vec<Vec<[f64; 2]>> = {
        let mut v = vec![vec![[rg.0, rg.0], [rg.1, rg.1]]];
        if fit_ok {
            v.push(vec![[rg.0, a * rg.0 + b], [rg.1, a * rg.1 + b]]);
        }
        v
    };
    for ld in &lines_data {
        for pc in clip_polyline(ld, (rg.0, rg.1, rg.0, rg.1)) {
            let p: Vec<(i32, i32)> = pc.iter().map(|q| to_px(q.0, q.1)).collect();
            samples_along(&p, true, &mut samples);
        }
    }
    let order = [
        Corner::TopLeft,
        Corner::BottomRight,
        Corner::TopRight,
        Corner::BottomLeft,
    ];
    let grown = (dims.0 + 2 * r, dims.1 + 2 * r);
    let corner = free_corner((l, t, l + side, t + side), grown, &samples, &order)
        .map(|(x, y)| (x + r, y + r));
    let extra = if corner.is_none() { dims.0 + px(12) } else { 0 };
    let w = SCATTER_SIZE_PX + (extra / px(1)) as u32;
    let mut buf = canvas(w, h)?;
    let frame;
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w * SUPERSAMPLE, h * SUPERSAMPLE))
            .into_drawing_area();
        draw_title(&root, title, px(sz.title))?;
        let (_, lower) = root.split_vertically(title_h);
        let (area, _) = lower.split_horizontally(LEFT + yw + side + px(16));
        let (area, _) = area.split_vertically(px(6) + side + xh);
        let mut chart = build(&area, &ax, sz, px(16))?;
        decorate(&mut chart, &ax, sz)?;
        let map = |q: &(f64, f64)| chart.backend_coord(q);
        root.draw(&DashedPathElement::new(
            vec![map(&(rg.0, rg.0)), map(&(rg.1, rg.1))],
            px(6),
            px(4),
            BLACK.stroke_width(px(1) as u32 + 1),
        ))
        .map_err(draw_err)?;
        for p in &pts {
            dot(&root, map(p), r, blue)?;
        }
        if fit_ok {
            for pc in clip_polyline(&lines_data[1], (rg.0, rg.1, rg.0, rg.1)) {
                let p: Vec<(i32, i32)> = pc.iter().map(map).collect();
                line(&root, &p, Rgb::RED, px(2))?;
            }
        }
        let rect = plot_rect(&chart);
        frame_box(&root, rect)?;
        let at = corner.unwrap_or((rect.2 + px(12), rect.1));
        legend.draw(&root, at)?;
        frame = Frame::new(rect, rg, rg, Some((at, dims)));
        root.present().map_err(draw_err)?;
    }
    Ok((finish(&buf, w, h)?, frame))
}

/// Loads the font before measuring text outside a canvas.
fn font_ready() -> Result<(), PlotError> {
    super::font()
}

#[cfg(test)]
mod tests {
    use super::super::tests::decode;
    use super::*;

    /// Pixels of exactly-ish `c` inside `[l, t, r, b]` of a decoded image.
    fn count_in(img: &(u32, u32, Vec<u8>), rect: [f64; 4], c: Rgb, tol: i32) -> usize {
        let (w, h, rgb) = img;
        let [l, t, r, b] = rect.map(|v| v.round() as i64);
        let mut n = 0;
        for y in t.max(0)..b.min(i64::from(*h)) {
            for x in l.max(0)..r.min(i64::from(*w)) {
                let i = ((y as u32 * w + x as u32) * 3) as usize;
                let d = (i32::from(rgb[i]) - i32::from(c.0)).abs()
                    + (i32::from(rgb[i + 1]) - i32::from(c.1)).abs()
                    + (i32::from(rgb[i + 2]) - i32::from(c.2)).abs();
                if d <= tol {
                    n += 1;
                }
            }
        }
        n
    }

    #[test]
    fn scatter_is_square_draws_the_fit_and_keeps_the_legend_off_the_data() {
        let truth: Vec<f64> = (0..60).map(|i| -15.0 + 0.5 * i as f64).collect();
        let est: Vec<f64> = truth
            .iter()
            .enumerate()
            .map(|(i, t)| 0.86 * t + if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let (png, f) = scatter_figure(&truth, &est, (0.86, 0.0), &["n = 60".into()], "Fig. 5")
            .expect("scatter");
        let img = decode(&png);
        assert_eq!(img.0, SCATTER_SIZE_PX);
        let [l, t, r, b] = f.plot;
        assert!(
            ((r - l) - (b - t)).abs() <= 1.0,
            "plot not square: {:?}",
            f.plot
        );
        // No empty band below the plot: only the x labels under it.
        assert!(
            f64::from(img.1) - b < 60.0,
            "{} px below the plot",
            f64::from(img.1) - b
        );
        let reds = count_in(&img, f.plot, Rgb::RED, 90);
        assert!(reds > 200, "fit line missing: {reds}");
        // The legend is inside (a corner is free) and holds no sample.
        let lg = f.legend.expect("legend");
        assert!(
            lg[0] >= l && lg[2] <= r && lg[1] >= t && lg[3] <= b,
            "{lg:?}"
        );
        let inside = truth
            .iter()
            .zip(&est)
            .map(|(&x, &y)| f.px(x, y))
            .filter(|&(x, y)| x >= lg[0] && x <= lg[2] && y >= lg[1] && y <= lg[3])
            .count();
        assert_eq!(inside, 0);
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
    fn legends_never_cover_data() {
        // A scatter whose points fill every corner: the legend must go outside.
        let mut truth = Vec::new();
        let mut est = Vec::new();
        for i in 0..41 {
            for j in 0..41 {
                truth.push(-20.0 + i as f64);
                est.push(-20.0 + j as f64);
            }
        }
        let (png, f) =
            scatter_figure(&truth, &est, (1.0, 0.0), &["n = 1681".into()], "").expect("scatter");
        let img = decode(&png);
        let lg = f.legend.expect("legend");
        assert!(
            lg[0] >= f.plot[2],
            "legend {lg:?} not right of the plot {:?}",
            f.plot
        );
        assert!(img.0 > SCATTER_SIZE_PX);
        // Rasterised: the data's blue appears in the plot, and inside the legend
        // box only in its one swatch dot (left of the text).
        let blue = PALETTE[0];
        assert!(count_in(&img, f.plot, blue, 40) > 2000);
        let text_col = [lg[0] + 40.0, lg[1], lg[2], lg[3]];
        assert_eq!(count_in(&img, text_col, blue, 40), 0);

        // An x-y plot with data in the top corners only: the legend goes to a
        // bottom corner, and no data pixel lies under it.
        let red = Rgb(230, 0, 0);
        let ser = |x0: f64| Series {
            label: format!("edge {x0}"),
            color: red,
            points: (0..=20).map(|i| [x0 + 0.1 * i as f64, 9.0]).collect(),
            style: Style::LinePoints,
        };
        let floor = Series {
            label: String::new(),
            color: red,
            points: vec![[5.0, 0.0]],
            style: Style::Points,
        };
        let (png, f) = xy_figure(
            &[ser(0.0), ser(8.0), floor],
            "corners",
            "x",
            "y",
            Some((0.0, 10.0)),
            Some((0.0, 10.0)),
            (640, 400),
        )
        .expect("xy");
        let img = decode(&png);
        let lg = f.legend.expect("legend");
        assert!(
            lg[1] > (f.plot[1] + f.plot[3]) / 2.0,
            "legend {lg:?} not at the bottom"
        );
        let data_px = count_in(&img, f.plot, red, 60);
        assert!(data_px > 300, "{data_px} data pixels");
        let text_col = [lg[0] + 40.0, lg[1], lg[2], lg[3]];
        assert_eq!(count_in(&img, text_col, red, 60), 0);

        // Data everywhere: the legend goes outside the plot, right of it.
        let full = Series {
            label: "everywhere".into(),
            color: red,
            points: (0..400)
                .map(|i| [(i % 20) as f64 * 0.5 + 0.2, (i / 20) as f64 * 0.5 + 0.2])
                .collect(),
            style: Style::Points,
        };
        let (_, f) = xy_figure(
            &[full],
            "",
            "x",
            "y",
            Some((0.0, 10.0)),
            Some((0.0, 10.0)),
            (640, 400),
        )
        .expect("xy");
        let lg = f.legend.expect("legend");
        assert!(
            lg[0] >= f.plot[2],
            "legend {lg:?} overlaps the plot {:?}",
            f.plot
        );
        assert!(lg[2] <= 640.0, "legend {lg:?} cut off");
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
        let img = decode(&png);
        assert_eq!((img.0, img.1), (640, 400));
        let blues = count_in(&img, [0.0, 0.0, 640.0, 400.0], Rgb(0, 0, 255), 90);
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
        // Points outside a fixed range are clipped at the frame.
        let wide = Series {
            label: String::new(),
            color: Rgb(0, 0, 255),
            points: vec![[-5.0, 0.5], [5.0, 0.5]],
            style: Style::Line,
        };
        let (png, f) = xy_figure(
            &[wide],
            "",
            "",
            "",
            Some((0.0, 1.0)),
            Some((0.0, 1.0)),
            (400, 300),
        )
        .expect("xy");
        let img = decode(&png);
        let left_of_plot = [0.0, f.plot[1], f.plot[0] - 2.0, f.plot[3]];
        assert_eq!(count_in(&img, left_of_plot, Rgb(0, 0, 255), 90), 0);
        assert!(count_in(&img, f.plot, Rgb(0, 0, 255), 90) > 100);
    }

    #[test]
    fn figures_are_deterministic() {
        let ser = Series {
            label: "a".into(),
            color: PALETTE[1],
            points: (0..50).map(|i| [i as f64, (i * i) as f64]).collect(),
            style: Style::LinePoints,
        };
        let a = xy_png(
            std::slice::from_ref(&ser),
            "det",
            "x",
            "y",
            None,
            None,
            (500, 300),
        );
        let b = xy_png(&[ser], "det", "x", "y", None, None, (500, 300));
        assert_eq!(a.expect("a"), b.expect("b"));
    }
}
