//! From a frame's cell lines to slopes, for every estimator at once: the
//! paper's (image angle minus measured roll), the perspective-corrected one,
//! the known-bands one and the vanishing-point one (each with one band
//! family, or with two: `vision::crossed`), each estimate with its
//! ground truth; and the `truth` estimator's rows (privileged perception:
//! the parry ground truth at every cell centre). Also the controller's input
//! grid from a frame's rows, and the vision parameters of a scenario.
//!
//! Inputs: the scenario, the camera as the rover knows it (intrinsics, mount,
//! measured roll and pitch), the frame's [`vision::FrameEstimate`]. Outputs:
//! [`EstimateRow`]s, radians, global frame. Vision never sees the world;
//! only the ground truth reads it.

use std::time::Instant;

use glam::DVec3;

use crate::model::camera::Camera;
use crate::model::rover::AttitudeReading;
use crate::model::truth::GroundTruth;
use crate::scenario::Scenario;

use super::{lap, EstimateRow};

/// Vision parameters for a scenario's camera.
pub fn estimator_params(sc: &Scenario) -> vision::EstimatorParams {
    let mut p = vision::EstimatorParams::for_size(sc.camera.width_px, sc.camera.height_px);
    if sc.vision.mask == crate::scenario::MaskChoice::Paper {
        p = p.paper();
    }
    p.grid.rows = sc.vision.grid_rows;
    p.grid.cols = sc.vision.grid_cols;
    if let Some(c) = sc.vision.min_confidence {
        p.min_confidence = c;
    }
    p.tracks.enabled = sc.vision.track_detector;
    p.tracks.max_deviation_rad = sc.vision.track_deviation_deg.to_radians();
    p.tracks.dark_ratio = sc.vision.track_dark_ratio;
    p
}

/// The `vanishing` estimator's fusion over frames: the scenario's window and
/// the heading sensor's noise (the rover's own specification).
pub(super) fn vanishing_tracker(sc: &Scenario) -> vision::vanishing::AzimuthTracker {
    vision::vanishing::AzimuthTracker::new(vision::vanishing::TrackerParams {
        window_frames: sc.vision.vanishing_window_frames,
        heading_noise_std_rad: sc.sensor.yaw_noise_std_deg.to_radians(),
        ..Default::default()
    })
}

/// The camera as the rover knows it: intrinsics, mount and the measured
/// attitude (yaw 0, position irrelevant).
pub(super) fn known_camera_model(
    sc: &Scenario,
    measured: &AttitudeReading,
) -> vision::perspective::CameraModel {
    let known = Camera::from_rover_pose(
        &sc.camera,
        DVec3::ZERO,
        0.0,
        measured.roll_rad,
        measured.pitch_rad,
    );
    vision::perspective::CameraModel {
        fx_px: known.intrinsics.fx_px,
        fy_px: known.intrinsics.fy_px,
        cx_px: known.intrinsics.cx_px,
        cy_px: known.intrinsics.cy_px,
        world_from_camera: known.world_from_camera.matrix3,
    }
}

/// Turns a frame's cell estimates into `estimates.csv` rows: every slope
/// estimate, the one the controller uses, and the ground truth.
#[allow(clippy::too_many_arguments)]
pub(super) fn estimate_rows(
    sc: &Scenario,
    camera: &Camera,
    est: &vision::FrameEstimate,
    measured: &AttitudeReading,
    truth: &GroundTruth,
    tracker: &mut vision::vanishing::AzimuthTracker,
    t_s: f64,
    frame: usize,
    truth_s: &mut f64,
) -> Vec<EstimateRow> {
    let model = known_camera_model(sc, measured);
    let pparams = vision::perspective::PerspectiveParams::default();
    // The cells the estimator uses: those below the skipped top rows (the
    // frame's cells are row-major).
    let cells = &est.cells[est
        .cells
        .partition_point(|c| c.row < sc.vision.skip_top_rows)..];
    // The bands' direction from this frame's own lines, fused with the last
    // frames by the measured heading (one family), or both families' of
    // this frame alone (two).
    let lines: Vec<vision::vanishing::BandLine> = cells
        .iter()
        .map(|c| vision::vanishing::BandLine {
            u_px: c.u_px,
            v_px: c.v_px,
            angle_rad: c.angle_rad,
            weight: c.confidence,
        })
        .collect();
    let rover_plane = known_camera_model(
        sc,
        &AttitudeReading {
            roll_rad: 0.0,
            pitch_rad: 0.0,
            ..*measured
        },
    );
    let vparams = vision::vanishing::VanishingParams::default();
    // With two families, both vanishing points per frame (no fusion over
    // frames); the first family alone when the frame shows one.
    let (vanishing_az, second_az) = if sc.vision.vanishing_families == 2 {
        let [first, second] = vision::vanishing::fit_two_band_azimuths_level_or_rover_plane(
            &model,
            &rover_plane,
            &lines,
            vision::crossed::CrossedParams::default().min_family_angle_rad,
            &vparams,
        );
        (first.map(|f| f.azimuth_rad), second.map(|f| f.azimuth_rad))
    } else {
        let fit = vision::vanishing::fit_band_azimuth_level_or_rover_plane(
            &model,
            &rover_plane,
            &lines,
            &vparams,
        );
        (tracker.update(fit.as_ref(), measured.heading_rad), None)
    };
    // The slope along the heading that the band estimators assume (their
    // lines cannot tell it): the rover's own, nose up = rising ahead.
    let forward_slope_rad = if sc.vision.forward_slope_from_pitch {
        -measured.pitch_rad
    } else {
        0.0
    };
    // With two band families, every line's lateral slope from both (the
    // slope ahead is then measured, not assumed); azimuths relative to the
    // heading.
    let two_families = |azimuths_rad: [f64; 2]| {
        vision::crossed::crossed_slopes_rad(
            &model,
            cells,
            azimuths_rad,
            vision::crossed::rover_plane_gradient(measured.roll_rad, measured.pitch_rad),
            forward_slope_rad,
            &pparams,
            &vision::crossed::CrossedParams::default(),
        )
    };
    let crossed: Option<Vec<Option<f64>>> = match (
        sc.vision.striation_azimuth_deg,
        sc.vision.second_striation_azimuth_deg,
    ) {
        (Some(az0), Some(az1)) => Some(two_families([
            az0.to_radians() - measured.heading_rad,
            az1.to_radians() - measured.heading_rad,
        ])),
        _ => None,
    };
    let vanishing_crossed: Option<Vec<Option<f64>>> = vanishing_az
        .zip(second_az)
        .map(|(a, b)| two_families([a, b]));
    let vanishing_world_az = vanishing_az
        .map(|a| (a + measured.heading_rad).rem_euclid(std::f64::consts::PI))
        .unwrap_or(f64::NAN);
    let mut rows: Vec<EstimateRow> = cells
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let paper = vision::paper_slope_rad(c.angle_rad, measured.roll_rad);
            let persp = vision::perspective::perspective_slope_rad(
                &model,
                c.u_px,
                c.v_px,
                c.angle_rad,
                &pparams,
            )
            .unwrap_or(f64::NAN);
            // The cell's slope under bands at azimuth `az` from the heading.
            let under_bands = |az: f64| {
                vision::perspective::perspective_slope_known_stripe_forward_rad(
                    &model,
                    c.u_px,
                    c.v_px,
                    c.angle_rad,
                    az,
                    forward_slope_rad,
                    &pparams,
                )
            };
            let bands = match &crossed {
                Some(slopes) => slopes[i],
                None => sc
                    .vision
                    .striation_azimuth_deg
                    .and_then(|az_deg| under_bands(az_deg.to_radians() - measured.heading_rad)),
            }
            .unwrap_or(f64::NAN);
            let vanishing = match &vanishing_crossed {
                Some(slopes) => slopes[i],
                None => vanishing_az.and_then(under_bands),
            }
            .unwrap_or(f64::NAN);
            let t = Instant::now();
            let (truth_rad, range_m) = truth
                .slope_at_pixel(camera, c.u_px, c.v_px)
                .unwrap_or((f64::NAN, f64::NAN));
            lap(truth_s, t);
            EstimateRow {
                t_s,
                frame,
                row: c.row,
                col: c.col,
                u_px: c.u_px,
                v_px: c.v_px,
                image_angle_rad: c.angle_rad,
                // Set below, after the neighbour test.
                slope_rad: f64::NAN,
                paper_slope_rad: paper,
                perspective_slope_rad: persp,
                bands_slope_rad: bands,
                vanishing_slope_rad: vanishing,
                vanishing_azimuth_rad: vanishing_world_az,
                truth_rad,
                range_m,
                confidence: c.confidence,
            }
        })
        .collect();
    drop_inconsistent_slopes(sc, &mut rows);
    // The controller's slope is its estimator's column (truth runs take
    // their rows from `truth_rows` instead).
    let used = super::rows::pick(sc.vision.estimator);
    for r in &mut rows {
        r.slope_rad = used(r);
    }
    rows
}

/// The neighbour test ([`vision::consistency`]) on each of the project's
/// estimators' slopes in one frame's rows, each estimator's grid on its own;
/// the paper's estimator is left as the paper has it.
fn drop_inconsistent_slopes(sc: &Scenario, rows: &mut [EstimateRow]) {
    let params = vision::ConsistencyParams {
        threshold: sc.vision.neighbour_threshold,
        noise_rad: sc.vision.neighbour_noise_deg.to_radians(),
        ..Default::default()
    };
    if !params.enabled() {
        return;
    }
    let (nr, nc) = (sc.vision.grid_rows, sc.vision.grid_cols);
    let columns: [fn(&mut EstimateRow) -> &mut f64; 3] = [
        |r| &mut r.perspective_slope_rad,
        |r| &mut r.bands_slope_rad,
        |r| &mut r.vanishing_slope_rad,
    ];
    let mut grid = vec![f64::NAN; nr * nc];
    for column in columns {
        grid.fill(f64::NAN);
        for r in rows.iter_mut() {
            if r.row < nr && r.col < nc {
                grid[r.row * nc + r.col] = *column(r);
            }
        }
        vision::consistency::drop_inconsistent(&mut grid, nr, nc, &params);
        for r in rows.iter_mut() {
            if r.row < nr && r.col < nc {
                *column(r) = grid[r.row * nc + r.col];
            }
        }
    }
}

/// The `truth` estimator's rows: one per grid cell below `skip_top_rows`
/// whose centre ray hits the terrain, with the ground-truth slope there (the
/// construction of [`GroundTruth::slope_at_pixel`], as `truth_deg`) as the
/// slope the controller uses. No image line: `image_angle_rad` and the
/// vision estimates are NaN, confidence 1.
pub(super) fn truth_rows(
    sc: &Scenario,
    camera: &Camera,
    truth: &GroundTruth,
    t_s: f64,
    frame: usize,
    truth_s: &mut f64,
) -> Vec<EstimateRow> {
    let t = Instant::now();
    let grid = vision::GridParams {
        rows: sc.vision.grid_rows,
        cols: sc.vision.grid_cols,
    };
    let layout = vision::grid::CellLayout::new(
        sc.camera.width_px as usize,
        sc.camera.height_px as usize,
        &grid,
    );
    let mut out = Vec::new();
    for row in sc.vision.skip_top_rows..sc.vision.grid_rows {
        for col in 0..sc.vision.grid_cols {
            let r = layout.rect(row * sc.vision.grid_cols + col);
            let u_px = 0.5 * (r.x0 + r.x1) as f64;
            let v_px = 0.5 * (r.y0 + r.y1) as f64;
            let Some((truth_rad, range_m)) = truth.slope_at_pixel(camera, u_px, v_px) else {
                continue;
            };
            out.push(EstimateRow {
                t_s,
                frame,
                row,
                col,
                u_px,
                v_px,
                image_angle_rad: f64::NAN,
                slope_rad: truth_rad,
                paper_slope_rad: f64::NAN,
                perspective_slope_rad: f64::NAN,
                bands_slope_rad: f64::NAN,
                vanishing_slope_rad: f64::NAN,
                vanishing_azimuth_rad: f64::NAN,
                truth_rad,
                range_m,
                confidence: 1.0,
            });
        }
    }
    lap(truth_s, t);
    out
}

/// The controller's input grid from a frame's rows (degrees; missing cells
/// and estimates without a solution are `None`).
pub(super) fn slope_grid(sc: &Scenario, rows: &[EstimateRow]) -> nav::SlopeGrid {
    let (nr, nc) = (sc.vision.grid_rows, sc.vision.grid_cols);
    let mut slopes_deg = vec![None; nr * nc];
    for r in rows {
        if r.row < nr && r.col < nc && r.slope_rad.is_finite() {
            slopes_deg[r.row * nc + r.col] = Some(r.slope_rad.to_degrees());
        }
    }
    nav::SlopeGrid {
        rows: nr,
        cols: nc,
        slopes_deg,
    }
}
