//! Legend boxes and the start / end markers of the map.
//!
//! A [`Legend`] is a list of entries (a swatch and a text) drawn in a white
//! box in the plot font; [`free_corner`] picks the first corner of the plot
//! area, in a given order, where the box covers none of the data's pixel
//! samples, so the caller can put it outside the plot when no corner is free.
//! All sizes and positions are drawing pixels (see `SUPERSAMPLE`).

use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;

use super::{draw_err, px, text_at, text_size, Area, PlotError, Rgb};

/// What an entry shows left of its text.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Swatch {
    /// Nothing (a line of text, e.g. a statistic).
    None,
    /// A solid line.
    Line(Rgb),
    /// A dashed line.
    Dashed(Rgb),
    /// A dot, as a point series.
    Dot(Rgb),
    /// A line with a dot on it.
    LineDot(Rgb),
    /// The start marker of a path.
    Start(Rgb),
    /// The end marker of a path.
    End(Rgb),
}

/// A legend: entries and the font size, drawing pixels.
pub(crate) struct Legend {
    /// Entries, top to bottom.
    pub items: Vec<(Swatch, String)>,
    /// Font size, drawing pixels.
    pub size: i32,
}

/// A corner of the plot area.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Corner {
    /// Top left.
    TopLeft,
    /// Top right.
    TopRight,
    /// Bottom left.
    BottomLeft,
    /// Bottom right.
    BottomRight,
}

impl Legend {
    fn row_h(&self) -> i32 {
        self.size * 3 / 2
    }
    fn pad(&self) -> i32 {
        self.size / 2
    }
    fn swatch_w(&self) -> i32 {
        if self.items.iter().all(|(s, _)| matches!(s, Swatch::None)) {
            0
        } else {
            self.size * 2 + self.pad()
        }
    }

    /// Width and height of the box; (0, 0) when there are no entries.
    pub fn dims(&self) -> (i32, i32) {
        if self.items.is_empty() {
            return (0, 0);
        }
        let text_w = self
            .items
            .iter()
            .map(|(_, t)| text_size(t, self.size).0)
            .max()
            .unwrap_or(0);
        (
            2 * self.pad() + self.swatch_w() + text_w,
            2 * self.pad() + self.items.len() as i32 * self.row_h(),
        )
    }

    /// Draws the box with its top-left corner at `(x, y)`.
    pub fn draw(&self, area: &Area, (x, y): (i32, i32)) -> Result<(), PlotError> {
        if self.items.is_empty() {
            return Ok(());
        }
        let (w, h) = self.dims();
        area.draw(&Rectangle::new(
            [(x, y), (x + w, y + h)],
            WHITE.mix(0.92).filled(),
        ))
        .map_err(draw_err)?;
        area.draw(&Rectangle::new(
            [(x, y), (x + w, y + h)],
            RGBColor(150, 150, 150).stroke_width(1),
        ))
        .map_err(draw_err)?;
        let (pad, sw) = (self.pad(), self.size * 2);
        for (i, (swatch, text)) in self.items.iter().enumerate() {
            let mid = y + pad + i as i32 * self.row_h() + self.row_h() / 2;
            let (a, b) = ((x + pad, mid), (x + pad + sw, mid));
            let c = (x + pad + sw / 2, mid);
            let r = self.size / 4;
            match *swatch {
                Swatch::None => {}
                Swatch::Line(col) => line(area, &[a, b], col, px(2))?,
                Swatch::Dashed(col) => area
                    .draw(&DashedPathElement::new(
                        vec![a, b],
                        px(5),
                        px(3),
                        col.c().stroke_width(px(1) as u32 + 1),
                    ))
                    .map_err(draw_err)?,
                Swatch::Dot(col) => dot(area, c, r, col)?,
                Swatch::LineDot(col) => {
                    line(area, &[a, b], col, px(2))?;
                    dot(area, c, r, col)?;
                }
                Swatch::Start(col) => start_marker(area, c, self.size * 2 / 5, col)?,
                Swatch::End(col) => end_marker(area, c, self.size * 2 / 5, col)?,
            }
            text_at(
                area,
                text,
                (x + pad + self.swatch_w(), mid + self.size * 7 / 20),
                self.size,
                Rgb::BLACK,
                HPos::Left,
            )?;
        }
        Ok(())
    }
}

/// The top-left corner of a `dims` box in the first corner of `plot`
/// (`l, t, r, b`), in `order`, whose box (grown by a small clearance) holds
/// none of `samples`; None when every corner holds some or the box does not fit.
pub(crate) fn free_corner(
    (l, t, r, b): (i32, i32, i32, i32),
    (w, h): (i32, i32),
    samples: &[(i32, i32)],
    order: &[Corner],
) -> Option<(i32, i32)> {
    let inset = px(8);
    if w + 2 * inset > r - l || h + 2 * inset > b - t {
        return None;
    }
    let clear = px(4);
    order.iter().find_map(|&c| {
        let x = match c {
            Corner::TopLeft | Corner::BottomLeft => l + inset,
            Corner::TopRight | Corner::BottomRight => r - inset - w,
        };
        let y = match c {
            Corner::TopLeft | Corner::TopRight => t + inset,
            Corner::BottomLeft | Corner::BottomRight => b - inset - h,
        };
        let covered = samples.iter().any(|&(sx, sy)| {
            sx >= x - clear && sx <= x + w + clear && sy >= y - clear && sy <= y + h + clear
        });
        (!covered).then_some((x, y))
    })
}

/// Pixel samples along `pts` (already in drawing pixels): every point, and
/// points every two pixels along each segment when `lines` (at most 512 per
/// segment).
pub(crate) fn samples_along(pts: &[(i32, i32)], lines: bool, out: &mut Vec<(i32, i32)>) {
    out.extend_from_slice(pts);
    if !lines {
        return;
    }
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = f64::from(b.0 - a.0).hypot(f64::from(b.1 - a.1));
        let n = ((len / f64::from(px(1))).ceil() as usize).min(512);
        for k in 1..n {
            let t = k as f64 / n as f64;
            out.push((
                a.0 + (t * f64::from(b.0 - a.0)).round() as i32,
                a.1 + (t * f64::from(b.1 - a.1)).round() as i32,
            ));
        }
    }
}

/// A polyline in drawing pixels.
pub(crate) fn line(area: &Area, pts: &[(i32, i32)], col: Rgb, width: i32) -> Result<(), PlotError> {
    area.draw(&PathElement::new(
        pts.to_vec(),
        col.c().stroke_width(width.max(1) as u32),
    ))
    .map_err(draw_err)
}

/// A filled dot of radius `r` with a thin darker outline.
pub(crate) fn dot(area: &Area, c: (i32, i32), r: i32, col: Rgb) -> Result<(), PlotError> {
    area.draw(&Circle::new(c, r, col.c().filled()))
        .map_err(draw_err)?;
    let dark = RGBColor(col.0 / 2, col.1 / 2, col.2 / 2);
    area.draw(&Circle::new(c, r, dark.stroke_width(1)))
        .map_err(draw_err)
}

/// The start of a path: a ring in the path's colour with a dark outline.
pub(crate) fn start_marker(area: &Area, c: (i32, i32), r: i32, col: Rgb) -> Result<(), PlotError> {
    area.draw(&Circle::new(c, r + px(1), BLACK.filled()))
        .map_err(draw_err)?;
    area.draw(&Circle::new(c, r, col.c().filled()))
        .map_err(draw_err)?;
    area.draw(&Circle::new(c, r * 2 / 5, WHITE.filled()))
        .map_err(draw_err)
}

/// The end of a path: a cross in the path's colour with a dark outline.
pub(crate) fn end_marker(
    area: &Area,
    (x, y): (i32, i32),
    r: i32,
    col: Rgb,
) -> Result<(), PlotError> {
    for (colour, w) in [(Rgb(20, 20, 20), r * 3 / 4 + px(2)), (col, r * 3 / 4)] {
        line(area, &[(x - r, y - r), (x + r, y + r)], colour, w)?;
        line(area, &[(x - r, y + r), (x + r, y - r)], colour, w)?;
    }
    Ok(())
}
