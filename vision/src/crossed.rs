//! Two band families of known azimuths (old and new sastrugi crossing at an
//! angle): the terrain's whole horizontal gradient from the cells' lines,
//! hence the slope across the view without assuming the slope ahead.
//!
//! Inputs: a [`CameraModel`] (intrinsics, mount, MEASURED roll and pitch,
//! yaw 0), the frame's cell lines ([`CellEstimate`]s: grid cell, pixel,
//! image angle), the two families' azimuths relative to the measured heading
//! (radians, counter-clockwise from the horizontal forward, mod π), the
//! rover plane's horizontal gradient ([`rover_plane_gradient`], from the
//! measured roll and pitch) and the slope ahead that the one-family
//! estimator assumes. Output: per line, the terrain slope α (radians) along
//! the camera's horizontal right vector, positive rising to the right (as
//! [`crate::perspective`]), or `None`.
//!
//! Method. A band's image line fixes one number, the terrain's slope along
//! the band's own direction `s`: `tan γ = g·s`, `g` the horizontal gradient
//! ([`perspective_slope_along_stripe`]). One family alone leaves the
//! slope across it unknown; the `bands` estimator assumes the slope ahead,
//! and any error β there reads as lateral slope `β · tan ψ`, ψ the heading's
//! angle from across the bands, which grows without bound as the bands turn
//! end-on. With two families the lines of the two carry two independent
//! components of `g`:
//!
//! 1. **Family.** Each line is read as each family (γ₀, γ₁) and given the
//!    family whose reading is nearer to what a prior plane predicts there
//!    (`atan(g_prior·s)`): a line of the other family usually needs a slope
//!    far from the prior's to look like this one. The prior is level ground
//!    or the rover's own plane, whichever has more lines within
//!    `prior_radius` cells with a reading within `prior_tolerance_rad` of
//!    its prediction, a tie going to the rover's plane (a rover on a flank
//!    may look at level ground, or at the
//!    flank it stands on; the `vanishing` estimator chooses between the same
//!    two planes). A line is dropped when its two readings are within
//!    `ambiguity_margin_rad` of each other in that sense (the two families'
//!    images run nearly together there), when the nearer one is more than
//!    `max_prior_deviation_rad` off, or when the chosen reading is
//!    unreliable (near that family's vanishing point,
//!    [`AlongStripe::reliable`]). Where neither plane is a fair guess at
//!    the ground in view, lines are given the wrong family.
//! 2. **Gradient.** For a line of family X, the other family's `tan γ` is
//!    the median over the lines of that family within `neighbour_radius`
//!    grid cells (Chebyshev distance, nearest ring first); `g` solves the
//!    2 × 2 system `s_X·g = tan γ_X`, `s_Y·g = tan γ_Y`, and α = atan(g·r_h).
//!    The ground is taken as locally planar over a few cells, the premise of
//!    shape from texture (J. Gårding, "Shape from texture for smooth curved
//!    surfaces in perspective projection", J. Math. Imaging Vis. 2, 1992;
//!    two families of parallel lines fix a plane's orientation: the
//!    vanishing line through their two vanishing points, R. Hartley,
//!    A. Zisserman, "Multiple View Geometry", 2nd ed., Sec. 8.6).
//! 3. **Fallback.** A line with no line of the other family near it is
//!    solved as by the one-family estimator
//!    ([`perspective_slope_known_stripe_forward_rad`]), with the assumed
//!    slope ahead.
//!
//! Does not: find the families' azimuths (they are given, as the `bands`
//! estimator's one azimuth is), handle more than two families, or use more
//! than one frame.

use crate::consistency::median_in_place;
use crate::perspective::{
    perspective_slope_along_stripe, perspective_slope_known_stripe_forward_rad, AlongStripe,
    CameraModel, PerspectiveParams,
};
use glam::{DMat3, DVec3};
use std::f64::consts::FRAC_PI_2;

use crate::CellEstimate;

/// Parameters of [`crossed_slopes_rad`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrossedParams {
    /// Farthest grid distance (Chebyshev, cells) at which lines of the
    /// other family are looked for, nearest ring first (default 2).
    pub neighbour_radius: usize,
    /// A line whose two readings are within this of each other in their
    /// distance from the prior plane's prediction is dropped as ambiguous,
    /// radians (default 10°; at 2° one line in twelve of a one-family world
    /// was taken for the other family).
    pub ambiguity_margin_rad: f64,
    /// A line is given a family only when its reading as that family is
    /// within this of the prior plane's prediction, radians (default 15°).
    pub max_prior_deviation_rad: f64,
    /// Smallest angle between the two families (mod π) for which the 2 × 2
    /// system is solved, radians (default 20°); closer families are treated
    /// as one (the one-family estimator of the first).
    pub min_family_angle_rad: f64,
    /// The prior plane of a line is level ground or the rover's own plane,
    /// whichever has more lines within `prior_radius` cells (Chebyshev; the
    /// line itself included) with a reading, reliable or not, within this
    /// of its prediction, radians (default 2°); a tie goes to the rover's
    /// plane.
    pub prior_tolerance_rad: f64,
    /// See `prior_tolerance_rad` (default 1: the 3 × 3 cells around the
    /// line).
    pub prior_radius: usize,
}

impl Default for CrossedParams {
    fn default() -> Self {
        CrossedParams {
            neighbour_radius: 2,
            ambiguity_margin_rad: 10f64.to_radians(),
            max_prior_deviation_rad: 15f64.to_radians(),
            min_family_angle_rad: 20f64.to_radians(),
            prior_tolerance_rad: 2f64.to_radians(),
            prior_radius: 1,
        }
    }
}

/// The horizontal gradient `g` (dz/dx, dz/dy, 0) of the plane the rover
/// stands on, in the yaw-0 world frame of [`CameraModel::from_attitude`]
/// (x forward, y left, z up), from REP 103 roll (positive = right side down)
/// and pitch (positive = nose down); the zero vector if the body is on its
/// side.
pub fn rover_plane_gradient(roll_rad: f64, pitch_rad: f64) -> DVec3 {
    let up = DMat3::from_rotation_y(pitch_rad) * DMat3::from_rotation_x(roll_rad) * DVec3::Z;
    if up.z <= 1e-9 || !up.is_finite() {
        return DVec3::ZERO;
    }
    DVec3::new(-up.x / up.z, -up.y / up.z, 0.0)
}

/// The lateral slope of every line (see the module doc), in the order of
/// `lines`. `azimuths_rad` are the two families' azimuths from the measured
/// heading; `rover_gradient` is [`rover_plane_gradient`] of the measured
/// attitude (a non-finite one counts as level); `forward_slope_rad` is the
/// slope ahead assumed by the fallback.
pub fn crossed_slopes_rad(
    cam: &CameraModel,
    lines: &[CellEstimate],
    azimuths_rad: [f64; 2],
    rover_gradient: DVec3,
    forward_slope_rad: f64,
    pparams: &PerspectiveParams,
    params: &CrossedParams,
) -> Vec<Option<f64>> {
    // A line solved as by the one-family estimator, as family `k`.
    let one_family = |l: &CellEstimate, k: usize| {
        perspective_slope_known_stripe_forward_rad(
            cam,
            l.u_px,
            l.v_px,
            l.angle_rad,
            azimuths_rad[k],
            forward_slope_rad,
            pparams,
        )
    };
    let (Some((_, r_h)), Some(s0), Some(s1)) = (
        cam.horizontal_axes(),
        cam.band_direction(azimuths_rad[0]),
        cam.band_direction(azimuths_rad[1]),
    ) else {
        return lines.iter().map(|_| None).collect();
    };
    let s = [s0, s1];
    let det = s0.x * s1.y - s0.y * s1.x;
    // (A hair below the limit, so that families exactly at it, which the
    // caller may have checked in degrees, are not refused by rounding.)
    if det.is_nan() || det.abs() < params.min_family_angle_rad.min(FRAC_PI_2).sin() - 1e-9 {
        return lines.iter().map(|l| one_family(l, 0)).collect();
    }
    // Every line read as each family.
    let readings: Vec<[Option<AlongStripe>; 2]> = lines
        .iter()
        .map(|l| {
            [0, 1].map(|k| {
                perspective_slope_along_stripe(
                    cam,
                    l.u_px,
                    l.v_px,
                    l.angle_rad,
                    azimuths_rad[k],
                    pparams,
                )
            })
        })
        .collect();
    // Step 1: per line, the prior plane (level or the rover's) that
    // explains more lines around it; then the line's family and its tan γ
    // along that family.
    // Which lines (any reading, reliable or not) fit each prior plane.
    let rover_gradient = if rover_gradient.is_finite() {
        rover_gradient
    } else {
        DVec3::ZERO
    };
    let fits = |g: DVec3| -> Vec<bool> {
        readings
            .iter()
            .map(|r| {
                (0..2).any(|k| {
                    r[k].is_some_and(|r| {
                        (r.slope_rad - g.dot(s[k]).atan()).abs() <= params.prior_tolerance_rad
                    })
                })
            })
            .collect()
    };
    let (fits_level, fits_rover) = (fits(DVec3::ZERO), fits(rover_gradient));
    let assigned: Vec<Option<(usize, f64)>> = readings
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let l = &lines[i];
            // The line itself and its neighbours within `prior_radius`.
            let count = |fit: &[bool]| {
                (0..lines.len())
                    .filter(|&j| cell_distance(&lines[j], l) <= params.prior_radius && fit[j])
                    .count()
            };
            // A tie goes to the rover's plane.
            let prior = if count(&fits_level) > count(&fits_rover) {
                DVec3::ZERO
            } else {
                rover_gradient
            };
            let e = |k: usize| {
                r[k].map_or(f64::INFINITY, |r| {
                    (r.slope_rad - prior.dot(s[k]).atan()).abs()
                })
            };
            let (x, e_x, e_y) = if e(0) <= e(1) {
                (0, e(0), e(1))
            } else {
                (1, e(1), e(0))
            };
            let r = r[x]?;
            (r.reliable
                && e_x <= params.max_prior_deviation_rad
                && e_y - e_x >= params.ambiguity_margin_rad)
                .then(|| (x, r.slope_rad.tan()))
        })
        .collect();
    // Step 2: the other family nearby, and the 2 × 2 solve.
    let mut near: Vec<f64> = Vec::new();
    lines
        .iter()
        .zip(&assigned)
        .map(|(l, a)| {
            let (x, k_x) = (*a)?;
            near.clear();
            for radius in 1..=params.neighbour_radius {
                near.extend(lines.iter().zip(&assigned).filter_map(|(m, b)| {
                    b.filter(|(fam, _)| *fam != x && cell_distance(m, l) == radius)
                        .map(|(_, k)| k)
                }));
                if !near.is_empty() {
                    break;
                }
            }
            // Step 3 when there is none: one family, the slope ahead assumed.
            let Some(k_y) = median_in_place(&mut near) else {
                return one_family(l, x);
            };
            let (k0, k1) = if x == 0 { (k_x, k_y) } else { (k_y, k_x) };
            // s0·g = k0, s1·g = k1 (Cramer's rule on the horizontal parts).
            let gx = (k0 * s1.y - k1 * s0.y) / det;
            let gy = (s0.x * k1 - s1.x * k0) / det;
            let alpha = (gx * r_h.x + gy * r_h.y).atan();
            (alpha.abs() <= pparams.max_abs_slope_rad).then_some(alpha)
        })
        .collect()
}

/// Chebyshev distance between two cells of the grid, in cells.
fn cell_distance(a: &CellEstimate, b: &CellEstimate) -> usize {
    a.row.abs_diff(b.row).max(a.col.abs_diff(b.col))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The image angle of a band along horizontal `s` on a plane of
    /// horizontal gradient `g` through the ground point 8 m out along the
    /// ray of (u, v).
    fn band_angle(cam: &CameraModel, u: f64, v: f64, s: DVec3, g: DVec3) -> f64 {
        crate::perspective::tests::synth_angle_along(cam, u, v, 8.0, s + g.dot(s) * DVec3::Z)
            .expect("the band is in front of the camera")
    }

    fn cam() -> CameraModel {
        CameraModel::from_attitude(554.0, 554.0, 320.0, 240.0, 11f64.to_radians(), 0.0, 0.0)
    }

    /// A checkerboard of the two families over the lower 4 rows of an 8 × 8
    /// grid, on a plane of gradient `g`.
    fn lines_on_plane(cam: &CameraModel, az: [f64; 2], g: DVec3) -> Vec<CellEstimate> {
        let mut out = Vec::new();
        for row in 4..8 {
            for col in 0..8 {
                let u = (col as f64 + 0.5) * 80.0;
                let v = (row as f64 + 0.5) * 60.0;
                let fam = (row + col) % 2;
                let s = cam.band_direction(az[fam]).unwrap();
                out.push(CellEstimate {
                    row,
                    col,
                    u_px: u,
                    v_px: v,
                    angle_rad: band_angle(cam, u, v, s, g),
                    confidence: 1.0,
                    inliers: 0,
                });
            }
        }
        out
    }

    #[test]
    fn two_families_recover_the_lateral_slope_whatever_the_slope_ahead() {
        let cam = cam();
        let (_, r_h) = cam.horizontal_axes().unwrap();
        let mut checked = 0;
        // Bands 40-60° from across the view, where one family leaks.
        for az0_deg in [-50.0f64, -30.0, 40.0, 60.0] {
            let az = [(90.0f64 + az0_deg).to_radians(), (az0_deg).to_radians()];
            for (lat_deg, ahead_deg) in [(8.0f64, 12.0f64), (-10.0, -8.0), (0.0, 15.0), (5.0, 0.0)]
            {
                let f_h = DVec3::Z.cross(r_h);
                let g = lat_deg.to_radians().tan() * r_h + ahead_deg.to_radians().tan() * f_h;
                let lines = lines_on_plane(&cam, az, g);
                let out = crossed_slopes_rad(
                    &cam,
                    &lines,
                    az,
                    g,
                    0.0,
                    &PerspectiveParams::default(),
                    &CrossedParams::default(),
                );
                let got: Vec<f64> = out.iter().flatten().copied().collect();
                assert!(
                    got.len() >= lines.len() / 2,
                    "{az0_deg} {lat_deg} {ahead_deg}: {} of {}",
                    got.len(),
                    lines.len()
                );
                // Lines with no line of the other family within two cells
                // (near a family's vanishing point) fall back to one family.
                let exact = got
                    .iter()
                    .filter(|a| (a.to_degrees() - lat_deg).abs() < 1e-6)
                    .count();
                assert!(
                    exact * 10 >= got.len() * 9,
                    "bands {az0_deg}°: lateral {lat_deg}°, ahead {ahead_deg}°: {exact} of {} exact: {:?}",
                    got.len(),
                    got.iter().map(|a| a.to_degrees()).collect::<Vec<_>>()
                );
                // One family with the level-ahead premise leaks tan β tan ψ.
                let one = crossed_slopes_rad(
                    &cam,
                    &lines
                        .iter()
                        .filter(|l| (l.row + l.col) % 2 == 0)
                        .cloned()
                        .collect::<Vec<_>>(),
                    az,
                    g,
                    0.0,
                    &PerspectiveParams::default(),
                    &CrossedParams::default(),
                );
                if ahead_deg != 0.0 {
                    let worst = one
                        .iter()
                        .flatten()
                        .map(|a| (a.to_degrees() - lat_deg).abs())
                        .fold(0.0, f64::max);
                    assert!(worst > 3.0, "one family should leak here: {worst}°");
                }
                checked += got.len();
            }
        }
        assert!(checked > 200, "{checked}");
    }

    #[test]
    fn families_are_told_apart_with_a_prior_a_few_degrees_off() {
        let cam = cam();
        let (f_h, r_h) = cam.horizontal_axes().unwrap();
        let az = [120f64.to_radians(), 30f64.to_radians()];
        let g = 10f64.to_radians().tan() * r_h + 8f64.to_radians().tan() * f_h;
        let lines = lines_on_plane(&cam, az, g);
        // The rover's plane: 4° off in each component.
        let prior = 6f64.to_radians().tan() * r_h + 4f64.to_radians().tan() * f_h;
        let out = crossed_slopes_rad(
            &cam,
            &lines,
            az,
            prior,
            0.0,
            &PerspectiveParams::default(),
            &CrossedParams::default(),
        );
        let got: Vec<f64> = out.iter().flatten().copied().collect();
        assert!(got.len() >= 24, "{} of {}", got.len(), lines.len());
        for a in got {
            assert!((a.to_degrees() - 10.0).abs() < 1e-6, "{}", a.to_degrees());
        }
    }

    #[test]
    fn a_rover_on_a_flank_looking_at_level_ground_takes_the_level_prior() {
        let cam = cam();
        let (f_h, r_h) = cam.horizontal_axes().unwrap();
        let az = [110f64.to_radians(), 20f64.to_radians()];
        let lines = lines_on_plane(&cam, az, DVec3::ZERO);
        let rover = 14f64.to_radians().tan() * f_h - 12f64.to_radians().tan() * r_h;
        let out = crossed_slopes_rad(
            &cam,
            &lines,
            az,
            rover,
            0.0,
            &PerspectiveParams::default(),
            &CrossedParams::default(),
        );
        let got: Vec<f64> = out.iter().flatten().copied().collect();
        let exact = got.iter().filter(|a| a.abs() < 1e-6).count();
        assert!(
            got.len() >= 24 && exact * 10 >= got.len() * 9,
            "{exact} of {} exact of {} lines: {:?}",
            got.len(),
            lines.len(),
            got.iter().map(|a| a.to_degrees()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn rover_plane_gradient_signs() {
        // Nose down: the ground falls ahead (x forward).
        let g = rover_plane_gradient(0.0, 10f64.to_radians());
        assert!((g.x + 10f64.to_radians().tan()).abs() < 1e-12 && g.y.abs() < 1e-12);
        // Right side down: the ground rises to the left (+y).
        let g = rover_plane_gradient(10f64.to_radians(), 0.0);
        assert!((g.y - 10f64.to_radians().tan()).abs() < 1e-12 && g.x.abs() < 1e-12);
    }

    #[test]
    fn parallel_families_fall_back_to_one() {
        let cam = cam();
        let az = [100f64.to_radians(), 95f64.to_radians()];
        let (f_h, r_h) = cam.horizontal_axes().unwrap();
        let g = 6f64.to_radians().tan() * r_h + 4f64.to_radians().tan() * f_h;
        let lines = lines_on_plane(&cam, az, g);
        let pp = PerspectiveParams::default();
        let out = crossed_slopes_rad(&cam, &lines, az, g, 0.03, &pp, &CrossedParams::default());
        assert_eq!(out.len(), lines.len());
        let mut some = 0;
        for (l, a) in lines.iter().zip(&out) {
            let one = perspective_slope_known_stripe_forward_rad(
                &cam,
                l.u_px,
                l.v_px,
                l.angle_rad,
                az[0],
                0.03,
                &pp,
            );
            assert_eq!(*a, one, "row {} col {}", l.row, l.col);
            some += usize::from(a.is_some());
        }
        assert!(some >= 16, "{some} of {}", lines.len());
    }

    #[test]
    fn a_rolled_and_pitched_rover_on_its_own_plane() {
        // The camera and the prior both from the measured attitude; lines on
        // the plane the rover stands on, the two families 30-35° and 55-60°
        // from across the view.
        let mut checked = 0;
        for (roll_deg, pitch_deg) in [(8.0f64, -6.0f64), (-10.0, 9.0), (5.0, 12.0)] {
            let (roll, pitch) = (roll_deg.to_radians(), pitch_deg.to_radians());
            let cam = CameraModel::from_attitude(
                554.0,
                554.0,
                320.0,
                240.0,
                11f64.to_radians(),
                roll,
                pitch,
            );
            let g = rover_plane_gradient(roll, pitch);
            let (f_h, r_h) = cam.horizontal_axes().unwrap();
            let want = g.dot(r_h).atan();
            // The fallback's slope ahead, 10° off what the rover's plane
            // has, so that a line that falls back to one family is not exact.
            let ahead = g.dot(f_h).atan() + 10f64.to_radians();
            for az0_deg in [35.0f64, -60.0] {
                let az = [(90.0 + az0_deg).to_radians(), az0_deg.to_radians()];
                let lines = lines_on_plane(&cam, az, g);
                let out = crossed_slopes_rad(
                    &cam,
                    &lines,
                    az,
                    g,
                    ahead,
                    &PerspectiveParams::default(),
                    &CrossedParams::default(),
                );
                let got: Vec<f64> = out.iter().flatten().copied().collect();
                let exact = got.iter().filter(|a| (**a - want).abs() < 1e-6).count();
                assert!(
                    got.len() >= 12 && exact * 10 >= got.len() * 7,
                    "roll {roll_deg} pitch {pitch_deg} bands {az0_deg}: {exact} of {} within 1e-6 of {}°: {:?}",
                    got.len(),
                    want.to_degrees(),
                    got.iter().map(|a| a.to_degrees()).collect::<Vec<_>>()
                );
                checked += exact;
            }
        }
        assert!(checked >= 80, "{checked}");
    }
}
