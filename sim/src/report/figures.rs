//! A run's figures as PNG bytes: the map of paths over the elevation
//! contours (the paper's Fig. 4a), the estimate-against-truth scatter
//! (Fig. 5) and the camera frame with one line per cell estimate, coloured
//! by fuzzy set (Fig. 4c).
//!
//! Input: the world, finished runs and their rows (angles in radians, world
//! frame ENU, pixels in the frame). Output: encoded PNGs, the same bytes on
//! every run. Drawing itself is [`crate::report::plot`]'s; nothing is
//! written to disk here.

use anyhow::{Context, Result};

use crate::closed_loop::stats::Accuracy;
use crate::closed_loop::{EstimateRow, RunResult};
use crate::report::plot;
use crate::report::summary::used_accuracy;

/// The world's heights as a plot height map.
pub fn height_samples(world: &worlds::World) -> (usize, usize, Vec<f64>) {
    let (nx, ny) = world.vertex_counts();
    let mut h = Vec::with_capacity(nx * ny);
    for iy in 0..ny {
        for ix in 0..nx {
            h.push(world.vertex_height_m(ix, iy));
        }
    }
    (nx, ny, h)
}

/// Half the length of a slope line drawn on a frame, in cell widths.
pub const SLOPE_LINE_HALF_CELLS: f64 = 0.42;

/// Fig. 4a for a set of runs: elevation contours and each path.
pub fn map_png(world: &worlds::World, runs: &[(&str, &RunResult)], title: &str) -> Result<Vec<u8>> {
    let (nx, ny, h) = height_samples(world);
    let map = plot::HeightMap {
        nx,
        ny,
        cell_m: world.cell_m(),
        heights_m: &h,
    };
    let paths: Vec<plot::PathSeries> = runs
        .iter()
        .enumerate()
        .map(|(i, (name, r))| plot::PathSeries {
            label: (*name).to_owned(),
            color: plot::PALETTE[i % plot::PALETTE.len()],
            xy_m: r
                .steps
                .iter()
                .map(|s| [s.state.position_in_world.x, s.state.position_in_world.y])
                .collect(),
        })
        .collect();
    plot::map_png(&map, &paths, title, 1200).context("map plot")
}

/// Fig. 5: estimate against truth for the estimates the controller used.
pub fn scatter_png(rows: &[EstimateRow], title: &str) -> Result<Option<Vec<u8>>> {
    scatter_png_of(rows, &used_accuracy(rows), title)
}

/// [`scatter_png`] with the statistics (legend, fit line) given: those of
/// the whole run when `rows` are a thinned sample of it.
pub fn scatter_png_of(rows: &[EstimateRow], a: &Accuracy, title: &str) -> Result<Option<Vec<u8>>> {
    let (t, e): (Vec<f64>, Vec<f64>) = rows
        .iter()
        .filter(|r| r.truth_rad.is_finite() && r.slope_rad.is_finite())
        .map(|r| (r.truth_rad.to_degrees(), r.slope_rad.to_degrees()))
        .unzip();
    let (Some(slope), Some(icpt)) = (a.fit_slope, a.fit_intercept_deg) else {
        return Ok(None);
    };
    let f = |x: Option<f64>| x.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into());
    let legend = vec![
        format!("n = {}", a.n),
        format!("r = {}", f(a.correlation)),
        format!("fit slope = {}", f(a.fit_slope)),
        format!("error mean = {} deg", f(a.error_mean_deg)),
        format!("error std = {} deg", f(a.error_std_deg)),
    ];
    plot::scatter_png(&t, &e, (slope, icpt), &legend, title)
        .map(Some)
        .context("scatter plot")
}

/// Colour of a fuzzy input set, for slope lines: red/orange = positive
/// steep/sloped (rising to the right), grey = flat, light/dark blue =
/// negative sloped/steep.
pub fn term_rgb(term: &str) -> [u8; 3] {
    let t = term.to_ascii_lowercase();
    if t.contains("positive") && t.contains("steep") {
        [220, 30, 30]
    } else if t.contains("positive") {
        [245, 150, 30]
    } else if t.contains("negative") && t.contains("steep") {
        [20, 40, 200]
    } else if t.contains("negative") {
        [80, 170, 245]
    } else {
        [200, 200, 200]
    }
}

/// The image angle to draw a row's line at: its line angle, or level for a
/// row without one (the `truth` estimator runs no vision).
pub fn display_angle_rad(r: &EstimateRow) -> f64 {
    if r.image_angle_rad.is_finite() {
        r.image_angle_rad
    } else {
        0.0
    }
}

/// A camera frame annotated like the paper's Fig. 4c: each estimate's line
/// through its centre, coloured by the fuzzy set of the slope the controller
/// used, and a caption with time, roll and the command.
pub struct AnnotatedFrame {
    /// Frame time, seconds.
    pub t_s: f64,
    /// The frame.
    pub gray: image::GrayImage,
    /// Its estimate rows.
    pub rows: Vec<EstimateRow>,
    /// The controller's input set of each row ([`FrameRecord::terms`](crate::closed_loop::FrameRecord::terms)).
    pub terms: Vec<String>,
    /// Grid columns.
    pub grid_cols: usize,
    /// Yaw-rate command issued, deg/s (None under a scripted drive).
    pub command_deg_s: Option<f64>,
    /// Measured roll, degrees.
    pub roll_deg: f64,
}

/// Encodes an [`AnnotatedFrame`] as PNG.
pub fn annotated_frame_png(f: &AnnotatedFrame) -> Result<Vec<u8>> {
    let (w, h) = f.gray.dimensions();
    let mut rgb: Vec<u8> = f.gray.as_raw().iter().flat_map(|&g| [g, g, g]).collect();
    let half = SLOPE_LINE_HALF_CELLS * f64::from(w) / f.grid_cols.max(1) as f64;
    let segments: Vec<plot::Segment> = f
        .rows
        .iter()
        .zip(&f.terms)
        .map(|(r, term)| {
            // Truth-mode rows have no image line: drawn level, coloured by set.
            let (s, c) = display_angle_rad(r).sin_cos();
            let (du, dv) = (c * half, -s * half);
            let [cr, cg, cb] = term_rgb(term);
            plot::Segment {
                a: [r.u_px - du, r.v_px - dv],
                b: [r.u_px + du, r.v_px + dv],
                thickness_px: 3.0,
                color: plot::Rgb(cr, cg, cb),
            }
        })
        .collect();
    plot::draw_lines_rgb(&mut rgb, w, h, &segments);
    let cmd = f
        .command_deg_s
        .map(|c| format!(" cmd {c:+.1} deg/s"))
        .unwrap_or_default();
    let caption = format!("t {:.1} s roll {:+.1}{cmd}", f.t_s, f.roll_deg);
    plot::draw_text_rgb(&mut rgb, w, h, 6, 6, &caption, 16, plot::Rgb(255, 255, 60));
    plot::rgb_to_png(&rgb, w, h).context("annotated frame")
}
