//! The elevation map (Fig. 4a): a hill-shaded height raster, contour lines
//! from the `contour` crate, the rover paths with their start and end
//! markers, and beside the map a legend and a colour bar of the heights.
//!
//! Contours: the `contour` crate (marching squares after d3-contour) treats
//! grid value `i` as sitting at coordinate `i + 0.5` and closes every ring
//! around the grid's border; [`contour_lines`] maps its coordinates back to
//! the node frame of [`HeightMap`] and cuts the rings where they run along
//! the border, so lines end on the map's edge as lines on a map do.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontTransform;

use super::legend::{end_marker, line, start_marker, Legend, Swatch};
use super::{
    canvas, clip_polyline, draw_err, draw_title, finish, frame_box, fs, plot_rect, px, text_at,
    text_size, tick_format, Contour, Frame, HeightMap, PathSeries, PlotError, Rgb, FAMILY,
    MAX_SIDE_PX, MIN_SIDE_PX, SUPERSAMPLE,
};

/// Contour lines of `map` at `level_m` by marching squares (the `contour`
/// crate), as polylines in world metres.
///
/// Nodes with a non-finite height count as below every level, and the line
/// breaks where it would pass next to one. Lines end where they leave the grid
/// (`closed = false`) or close on themselves (`closed = true`, first point
/// repeated last). A malformed map (sizes, cell size) or level gives no
/// lines. Output order is deterministic.
pub fn contour_lines(map: &HeightMap, level_m: f64) -> Vec<Contour> {
    let (nx, ny, cell) = (map.nx, map.ny, map.cell_m);
    if nx < 2 || ny < 2 || map.heights_m.len() != nx.saturating_mul(ny) || !level_m.is_finite() {
        return Vec::new();
    }
    if !(cell.is_finite() && cell > 0.0) {
        return Vec::new();
    }
    let values: Vec<f64> = map
        .heights_m
        .iter()
        .map(|&v| if v.is_finite() { v } else { f64::NAN })
        .collect();
    let Ok(lines) = contour::ContourBuilder::new(nx, ny, true)
        .x_origin(-0.5 * cell)
        .y_origin(-0.5 * cell)
        .x_step(cell)
        .y_step(cell)
        .lines(&values, &[level_m])
    else {
        return Vec::new();
    };
    // Points the crate put on its padding border, half a cell outside the nodes.
    let (xmax, ymax) = ((nx - 1) as f64 * cell, (ny - 1) as f64 * cell);
    let off = |p: &[f64; 2]| {
        !(p[0].is_finite() && p[1].is_finite())
            || p[0] < -0.25 * cell
            || p[1] < -0.25 * cell
            || p[0] > xmax + 0.25 * cell
            || p[1] > ymax + 0.25 * cell
    };
    let mut out = Vec::new();
    for l in lines {
        for ring in l.geometry().0.iter() {
            let mut pts: Vec<[f64; 2]> = ring.0.iter().map(|c| [c.x, c.y]).collect();
            let Some(first_off) = pts.iter().position(off) else {
                if pts.len() >= 2 {
                    if pts.first() != pts.last() {
                        pts.push(pts[0]);
                    }
                    out.push(Contour {
                        level_m,
                        closed: true,
                        xy_m: pts,
                    });
                }
                continue;
            };
            // A closed ring: start at a point off the grid, so no piece wraps.
            if pts.len() > 1 && pts.first() == pts.last() {
                pts.pop();
                pts.rotate_left(first_off);
                pts.push(pts[0]);
            }
            for piece in pts.split(off) {
                if piece.len() >= 2 {
                    out.push(Contour {
                        level_m,
                        closed: false,
                        xy_m: piece.to_vec(),
                    });
                }
            }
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

/// Bilinear height and gradient (dz/dx, dz/dy) at world (x, y); None outside
/// the map or next to a non-finite height.
fn sample(m: &HeightMap, x: f64, y: f64) -> Option<(f64, f64, f64)> {
    let (gx, gy) = (x / m.cell_m, y / m.cell_m);
    if !(gx >= 0.0 && gy >= 0.0 && gx <= (m.nx - 1) as f64 && gy <= (m.ny - 1) as f64) {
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

/// The ramp colour of height `z` over `[lo, hi]`, hill-shaded by its gradient:
/// Lambertian, light from the north-west, 45 degrees up.
fn shaded(z: f64, dzdx: f64, dzdy: f64, lo: f64, hi: f64) -> [u8; 3] {
    let c = terrain_colour((z - lo) / (hi - lo));
    let norm = (dzdx * dzdx + dzdy * dzdy + 1.0).sqrt();
    let l = [-0.5, 0.5, std::f64::consts::FRAC_1_SQRT_2];
    let dot = (-dzdx * l[0] - dzdy * l[1] + l[2]) / norm;
    let shade = (0.8 + 0.2 * dot / std::f64::consts::FRAC_1_SQRT_2).clamp(0.6, 1.1);
    c.map(|v| (v * shade).round().clamp(0.0, 255.0) as u8)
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

/// Contour interval for a height span: the 1-2-5 step plotters' tick
/// algorithm picks for at most 13 levels over the span (about 12 intervals,
/// e.g. 0.5 m over 3 m). A non-finite or non-positive span gives 1.
pub fn contour_interval_m(span_m: f64) -> f64 {
    if !(span_m.is_finite() && span_m > 0.0) {
        return 1.0;
    }
    let kp = Ranged::key_points(
        &plotters::coord::types::RangedCoordf64::from(0.0..span_m),
        13,
    );
    let step = kp
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min)
        .min(span_m);
    // The key points carry rounding noise: snap the step to m * 10^e.
    let e = step.log10().floor() as i32;
    let m = (step / 10f64.powi(e)).round();
    if e < 0 {
        m / 10f64.powi(-e)
    } else {
        m * 10f64.powi(e)
    }
}

/// Multiples of `step` inside `[lo, hi]`, at most 1000.
fn levels(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let (k0, k1) = ((lo / step - 1e-9).ceil(), (hi / step + 1e-9).floor());
    if !(k1 - k0).is_finite() || k1 - k0 > 1000.0 {
        return Vec::new();
    }
    (k0 as i64..=k1 as i64).map(|k| k as f64 * step).collect()
}

/// Fig. 4a: shaded elevation with contour lines, paths on top, legend and
/// colour bar beside the map.
///
/// - Background: pale terrain colour ramp over the height range with hill
///   shading; grey outside the map or where heights are non-finite.
/// - Contours: interval [`contour_interval_m`] of the height span; every 5th
///   level (multiples of 5 intervals) heavier. The colour bar right of the
///   legend marks every level and labels at most seven.
/// - Paths: in their colours with a white halo; start = ring, end = cross.
/// - Axes: world x and y in metres, equal aspect; the plot covers the map
///   and every finite path point. The image is `width_px` wide and as tall as
///   the map's aspect needs (the plot at most twice the width tall), or as
///   the legend when that is taller.
///
/// Errors: malformed map ([`PlotError::BadMap`]), bad width ([`PlotError::BadSize`]).
/// Paths with no finite point are still listed in the legend.
pub fn map_png(
    map: &HeightMap,
    paths: &[PathSeries],
    title: &str,
    width_px: u32,
) -> Result<Vec<u8>, PlotError> {
    map_figure(map, paths, title, width_px).map(|(png, _)| png)
}

/// [`map_png`] with where its plot area and legend landed.
pub(crate) fn map_figure(
    map: &HeightMap,
    paths: &[PathSeries],
    title: &str,
    width_px: u32,
) -> Result<(Vec<u8>, Frame), PlotError> {
    let (h_lo, h_hi) = validate_map(map)?;
    let bad_size = PlotError::BadSize {
        width_px,
        height_px: 0,
    };
    if !(MIN_SIDE_PX..=MAX_SIDE_PX).contains(&width_px) {
        return Err(bad_size);
    }
    super::font()?;
    // Data extent: the map plus every path point.
    let (mut x0, mut x1) = (0.0, (map.nx - 1) as f64 * map.cell_m);
    let (mut y0, mut y1) = (0.0, (map.ny - 1) as f64 * map.cell_m);
    for p in paths.iter().flat_map(|p| p.xy_m.iter()) {
        if p[0].is_finite() && p[1].is_finite() && p[0].abs() < 1e12 && p[1].abs() < 1e12 {
            (x0, x1) = (f64::min(x0, p[0]), f64::max(x1, p[0]));
            (y0, y1) = (f64::min(y0, p[1]), f64::max(y1, p[1]));
        }
    }
    if !(x1 - x0 > 0.0 && y1 - y0 > 0.0) {
        return Err(PlotError::BadMap("zero extent".to_string()));
    }
    let interval = contour_interval_m(h_hi - h_lo);
    let all_levels = levels(h_lo, h_hi, interval);
    // Levels within a quarter interval of the lowest height would only trace
    // small ripples on flat ground: they are not drawn.
    let drawn: Vec<f64> = all_levels
        .iter()
        .copied()
        .filter(|&v| v > h_lo + 0.25 * interval)
        .collect();
    let fmt_level = tick_format(0.0, interval * 12.0, 13);
    let mut items: Vec<(Swatch, String)> = paths
        .iter()
        .map(|p| (Swatch::Line(p.color), p.label.clone()))
        .collect();
    if !paths.is_empty() {
        items.push((Swatch::Start(Rgb::GREY), "start".into()));
        items.push((Swatch::End(Rgb::GREY), "end".into()));
    }
    if !drawn.is_empty() {
        items.push((
            Swatch::Line(Rgb(90, 90, 90)),
            format!("contour {} m", fmt_level(&interval)),
        ));
    }
    let (label, desc) = (px(14), px(15));
    let legend = Legend {
        items,
        size: px(14),
    };
    let (lw, lh) = legend.dims();
    // Layout, drawing pixels: [y labels | plot | legend | colour bar].
    let wd = px(width_px as i32);
    let title_h = {
        let (lines, s) = super::fit_title(title, px(19), wd - px(16));
        if title.is_empty() {
            px(8)
        } else {
            px(6) + lines.len() as i32 * s * 13 / 10 + px(4)
        }
    };
    // About 9 ticks along the longer side, the same spacing along the other.
    let (long, short) = if x1 - x0 >= y1 - y0 {
        ((x0, x1), (y0, y1))
    } else {
        ((y0, y1), (x0, x1))
    };
    let kp = Ranged::key_points(
        &plotters::coord::types::RangedCoordf64::from(long.0..long.1),
        9,
    );
    let step = kp
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(long.1 - long.0, f64::min);
    let n_short = (((short.1 - short.0) / step * (1.0 + 1e-9)).floor() as usize + 1).max(2);
    let (nx_t, ny_t) = if x1 - x0 >= y1 - y0 {
        (9, n_short)
    } else {
        (n_short, 9)
    };
    let fx = tick_format(x0, x1, nx_t);
    let fy = tick_format(y0, y1, ny_t);
    let y_label_w = Ranged::key_points(&plotters::coord::types::RangedCoordf64::from(y0..y1), ny_t)
        .iter()
        .map(|v| text_size(&fy(v), label).0)
        .max()
        .unwrap_or(0)
        + px(14)
        + desc * 3 / 2;
    let x_area_h = label + desc * 2;
    let bar_w = px(16);
    let bar_label_w = all_levels
        .iter()
        .map(|v| text_size(&fmt_level(v), label).0)
        .max()
        .unwrap_or(0);
    let bar_col = bar_w + px(6) + bar_label_w + px(8) + desc * 3 / 2;
    let legend_col = if lw > 0 { lw + px(14) } else { 0 };
    let panel = px(14) + legend_col + bar_col;
    let left = px(10);
    let plot_w_max = wd - left - y_label_w - panel;
    if plot_w_max < px(40) {
        return Err(bad_size);
    }
    let mut k = f64::from(plot_w_max) / (x1 - x0);
    let ph_max = 2 * wd;
    if (y1 - y0) * k > f64::from(ph_max) {
        k = f64::from(ph_max) / (y1 - y0);
    }
    let pw = ((x1 - x0) * k).round().max(1.0) as i32;
    let ph = ((y1 - y0) * k).round().max(1.0) as i32;
    let top = title_h + px(6);
    let body = ph.max(lh);
    let height_px = ((top + body + x_area_h) / px(1) + 1) as u32;
    if height_px > MAX_SIDE_PX {
        return Err(PlotError::BadSize {
            width_px,
            height_px,
        });
    }
    let mut buf = canvas(width_px, height_px.max(MIN_SIDE_PX))?;
    let height_px = height_px.max(MIN_SIDE_PX);
    let frame;
    {
        let root =
            BitMapBackend::with_buffer(&mut buf, (width_px * SUPERSAMPLE, height_px * SUPERSAMPLE))
                .into_drawing_area();
        draw_title(&root, title, px(19))?;
        let (_, lower) = root.split_vertically(title_h);
        let (area, _) = lower.split_horizontally(left + y_label_w + pw);
        let (area, _) = area.split_vertically(px(6) + ph + x_area_h);
        let mut chart = ChartBuilder::on(&area)
            .margin_top(px(6))
            .margin_left(left)
            .x_label_area_size(x_area_h)
            .y_label_area_size(y_label_w)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(draw_err)?;
        let (l, t, r, b) = plot_rect(&chart);
        // Hill-shaded raster, one drawing pixel at a time.
        let (rw, rh) = ((r - l).max(1) as u32, (b - t).max(1) as u32);
        let mut raster = Vec::with_capacity((rw * rh * 3) as usize);
        let hi = if h_hi > h_lo { h_hi } else { h_lo + 1.0 };
        for j in 0..rh {
            let y = y1 - (f64::from(j) + 0.5) / f64::from(rh) * (y1 - y0);
            for i in 0..rw {
                let x = x0 + (f64::from(i) + 0.5) / f64::from(rw) * (x1 - x0);
                raster.extend(match sample(map, x, y) {
                    Some((z, gx, gy)) => shaded(z, gx, gy, h_lo, hi),
                    None => [215, 215, 215],
                });
            }
        }
        if let Some(img) = BitMapElement::with_owned_buffer((l, t), (rw, rh), raster) {
            root.draw(&img).map_err(draw_err)?;
        }
        // Contours; on a grid finer than the drawing pixels, contour a block
        // average with about one node per pixel.
        let nodes_per_px = 1.0 / (map.cell_m * f64::from(rw) / (x1 - x0));
        let kd = if nodes_per_px >= 2.0 {
            nodes_per_px.floor() as usize
        } else {
            1
        };
        let coarse;
        let cmap = if kd > 1 {
            let (cnx, cny, data) = decimate(map, kd);
            coarse = data;
            HeightMap {
                nx: cnx,
                ny: cny,
                cell_m: map.cell_m * kd as f64,
                heights_m: &coarse,
            }
        } else {
            *map
        };
        let rng = (x0, x1, y0, y1);
        for &level in &drawn {
            let major = ((level / interval).round() as i64) % 5 == 0;
            let (col, wdt) = if major {
                (RGBColor(60, 60, 60).mix(0.9), px(1) + 1)
            } else {
                (RGBColor(90, 90, 90).mix(0.6), px(1) - 1)
            };
            for c in contour_lines(&cmap, level) {
                for pc in clip_polyline(&c.xy_m, rng) {
                    let pts: Vec<(i32, i32)> = pc.iter().map(|q| chart.backend_coord(q)).collect();
                    root.draw(&PathElement::new(pts, col.stroke_width(wdt.max(1) as u32)))
                        .map_err(draw_err)?;
                }
            }
        }
        // Paths: halo, line, then the start and end markers over all lines.
        let mut ends = Vec::new();
        for p in paths {
            let pieces: Vec<Vec<(i32, i32)>> = clip_polyline(&p.xy_m, rng)
                .iter()
                .map(|pc| pc.iter().map(|q| chart.backend_coord(q)).collect())
                .collect();
            for pc in &pieces {
                root.draw(&PathElement::new(
                    pc.clone(),
                    WHITE.mix(0.8).stroke_width(px(4) as u32 + 1),
                ))
                .map_err(draw_err)?;
                line(&root, pc, p.color, px(2) + 1)?;
            }
            let first = pieces.first().and_then(|pc| pc.first().copied());
            let last = pieces.last().and_then(|pc| pc.last().copied());
            if let (Some(a), Some(z)) = (first, last) {
                ends.push((a, z, p.color));
            }
        }
        for (a, z, col) in ends {
            start_marker(&root, a, px(5), col)?;
            end_marker(&root, z, px(5), col)?;
        }
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(nx_t)
            .y_labels(ny_t)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .x_desc("x east (m)")
            .y_desc("y north (m)")
            .label_style(fs(14))
            .axis_desc_style(fs(15))
            .set_all_tick_mark_size(px(4))
            .draw()
            .map_err(draw_err)?;
        frame_box(&root, (l, t, r, b))?;
        // Beside the map: the legend, then the colour bar.
        let lx = r + px(14);
        legend.draw(&root, (lx, t))?;
        let bx = lx + legend_col;
        let bar_h = (b - t).max(1);
        for j in 0..bar_h {
            let f = 1.0 - (f64::from(j) + 0.5) / f64::from(bar_h);
            let c = terrain_colour(f).map(|v| v.round() as u8);
            root.draw(&Rectangle::new(
                [(bx, t + j), (bx + bar_w, t + j + 1)],
                RGBColor(c[0], c[1], c[2]).filled(),
            ))
            .map_err(draw_err)?;
        }
        frame_box(&root, (bx, t, bx + bar_w, b))?;
        let level_index = |v: f64| (v / interval).round() as i64;
        // Label every `stride`-th level, stride 1-2-5 so that at most 7 labels show.
        let stride = [1i64, 2, 5, 10, 20, 50, 100]
            .into_iter()
            .find(|&st| {
                all_levels
                    .iter()
                    .filter(|&&v| level_index(v) % st == 0)
                    .count()
                    <= 7
            })
            .unwrap_or(1000);
        for &level in &all_levels {
            let y = b - ((level - h_lo) / (hi - h_lo) * f64::from(bar_h)).round() as i32;
            let major = level_index(level) % 5 == 0;
            let len = if major { bar_w } else { bar_w * 2 / 5 };
            line(&root, &[(bx, y), (bx + len, y)], Rgb(40, 40, 40), 1)?;
            if level_index(level) % stride == 0 {
                text_at(
                    &root,
                    &fmt_level(&level),
                    (bx + bar_w + px(6), y + label * 7 / 20),
                    label,
                    Rgb::BLACK,
                    HPos::Left,
                )?;
            }
        }
        let style = (FAMILY, desc)
            .into_font()
            .transform(FontTransform::Rotate270)
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Center));
        root.draw(&Text::new(
            "height (m)".to_owned(),
            (
                bx + bar_w + px(6) + bar_label_w + px(8) + desc / 2,
                (t + b) / 2,
            ),
            style,
        ))
        .map_err(draw_err)?;
        frame = Frame::new((l, t, r, b), (x0, x1), (y0, y1), Some(((lx, t), (lw, lh))));
        root.present().map_err(draw_err)?;
    }
    Ok((finish(&buf, width_px, height_px)?, frame))
}

#[cfg(test)]
mod tests {
    use super::super::tests::decode;
    use super::super::PALETTE;
    use super::*;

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

    fn at(img: &(u32, u32, Vec<u8>), x: f64, y: f64) -> (u8, u8, u8) {
        let i = ((y as u32 * img.0 + x as u32) * 3) as usize;
        (img.2[i], img.2[i + 1], img.2[i + 2])
    }

    #[test]
    fn contour_interval_is_1_2_5_with_about_12_levels() {
        assert_eq!(contour_interval_m(3.0), 0.5);
        assert_eq!(contour_interval_m(f64::NAN), 1.0);
        for span in [0.013, 0.9, 7.0, 33.0, 4.2e5] {
            let st = contour_interval_m(span);
            let m = st / 10f64.powf(st.log10().floor());
            assert!(
                [1.0, 2.0, 5.0].iter().any(|&n| (m - n).abs() < 1e-6),
                "span {span} step {st}"
            );
            let n = span / st;
            assert!(
                (5.0..=12.0 + 1e-9).contains(&n),
                "span {span}: {n} intervals"
            );
        }
        assert_eq!(levels(-0.2, 1.1, 0.5), vec![0.0, 0.5, 1.0]);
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
        assert!(contour_lines(&map, 11.0).is_empty());
        // A cut-off cone gives one open line, ending on the grid's top edge.
        let cut = HeightMap {
            nx,
            ny: 41,
            cell_m: 1.0,
            heights_m: &h[..nx * 41],
        };
        let lines = contour_lines(&cut, 5.0);
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert!(!lines[0].closed);
        for end in [lines[0].xy_m[0], *lines[0].xy_m.last().unwrap()] {
            assert!((end[1] - 40.0).abs() < 1e-9, "end {end:?} not on the edge");
            assert!(((end[0] - 50.0).abs() - 20.0).abs() < 0.3, "end {end:?}");
        }
        // No point of the line lies outside the node extent.
        assert!(lines[0]
            .xy_m
            .iter()
            .all(|p| p[1] <= 40.0 + 1e-9 && p[1] >= 0.0));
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
        assert!(lines
            .iter()
            .flat_map(|c| &c.xy_m)
            .all(|p| p[0].is_finite() && p[1].is_finite()));
        let bad = HeightMap {
            nx: 3,
            ny: 3,
            cell_m: 1.0,
            heights_m: &h[..5],
        };
        assert!(contour_lines(&bad, 1.0).is_empty());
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
    fn map_draws_paths_beside_a_legend_with_no_space_below() {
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
        let (png, f) = map_figure(&map, &[path], "cone", 900).expect("map");
        let img = decode(&png);
        assert_eq!(img.0, 900);
        let reds = img
            .2
            .chunks(3)
            .filter(|p| p[0] > 200 && p[1] < 60 && p[2] < 60)
            .count();
        assert!(reds > 300, "only {reds} red pixels");
        // Equal aspect: 100 m x 80 m.
        let [l, t, r, b] = f.plot;
        let aspect = (r - l) / (b - t);
        assert!((aspect - 100.0 / 80.0).abs() < 0.02, "aspect {aspect}");
        // The legend is outside the plot, and the image ends under the x labels.
        let lg = f.legend.expect("legend");
        assert!(lg[0] > r, "legend {lg:?} over the plot {:?}", f.plot);
        assert!(
            f64::from(img.1) - b < 60.0,
            "{} px below the plot",
            f64::from(img.1) - b
        );
    }

    #[test]
    fn map_rejects_bad_input_without_panicking() {
        let h = vec![0.0; 4];
        let ok = HeightMap {
            nx: 2,
            ny: 2,
            cell_m: 1.0,
            heights_m: &h,
        };
        assert!(matches!(
            map_png(&HeightMap { nx: 3, ..ok }, &[], "", 600),
            Err(PlotError::BadMap(_))
        ));
        assert!(matches!(
            map_png(
                &HeightMap {
                    cell_m: f64::NAN,
                    ..ok
                },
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
                "",
                600
            ),
            Err(PlotError::BadMap(_))
        ));
        assert!(matches!(
            map_png(&ok, &[], "", 0),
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
        let png = map_png(&ok, &paths, "flat", 600).expect("flat map");
        assert_eq!(decode(&png).0, 600);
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
        let (png, f) = map_figure(&map, &[path], "", 600).expect("map");
        let img = decode(&png);
        let (xl, yl) = f.px(5.0, 2.5);
        let (xh, yh) = f.px(5.0, 37.5);
        assert!(yh < yl, "north must be up");
        let low = at(&img, xl, yl);
        let high = at(&img, xh, yh);
        assert!(low.2 > low.0 + 20, "low ground is blue-grey: {low:?}");
        assert!(high.0 >= high.2, "high ground is tan/white: {high:?}");
        let [l, t, r, b] = f.plot;
        let (cx, cy) = ((l + r) / 2.0, (t + b) / 2.0);
        let (mut ne, mut other) = (0, 0);
        for y in t as u32 + 1..b as u32 {
            for x in l as u32 + 1..r as u32 {
                let (cr, cg, cb) = at(&img, f64::from(x), f64::from(y));
                if cr > 200 && cg < 60 && cb < 60 {
                    if f64::from(x) > cx && f64::from(y) < cy {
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
    fn map_output_is_deterministic() {
        let (nx, ny, h) = cone();
        let map = HeightMap {
            nx,
            ny,
            cell_m: 1.0,
            heights_m: &h,
        };
        let a = map_png(&map, &[], "det", 500).expect("map");
        let b = map_png(&map, &[], "det", 500).expect("map");
        assert_eq!(a, b);
    }
}
