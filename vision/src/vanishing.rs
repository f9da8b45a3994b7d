//! The bands' direction found in the frame itself: the "vanishing"
//! estimator's azimuth fit, and its fusion over frames.
//!
//! Inputs: one frame's striation lines ([`BandLine`]: pixel `(u_px, v_px)`,
//! image angle in radians counter-clockwise from the image horizontal with v
//! down, and a weight such as the Hough confidence), and a [`CameraModel`]
//! built from the intrinsics, the mount and the MEASURED roll and pitch (yaw
//! 0). Output: the bands' azimuth relative to the camera, radians
//! counter-clockwise from the camera's forward direction projected onto the
//! horizontal plane, in `[0, π)` (bands are undirected), the value
//! [`crate::perspective::perspective_slope_known_stripe_rad`] takes. Nothing
//! here knows the world, the rover's position or any configured band
//! direction.
//!
//! Model. Every band in view runs along one horizontal world direction
//! `s(ψ) = cos ψ · f_h − sin ψ · r_h` (`f_h`, `r_h` the camera's horizontal
//! forward and right vectors). On level ground all their images meet at the
//! vanishing point of `s`, which lies on the horizon line that the measured
//! roll and pitch place. At a pixel the image direction of such a band is,
//! independent of the unknown depth (see [`crate::perspective`]),
//! `d(ψ) = cos ψ (A₁, A₂) + sin ψ (B₁, B₂)` with `A₁ = f_x (a_x − x a_z)`,
//! `A₂ = f_y (a_y − y a_z)`, `a = Rᵀ f_h`, and `B` likewise with
//! `b = −Rᵀ r_h`. A measured line of direction `m = (cos θ, −sin θ)` meets
//! the horizon at the vanishing point of the `ψᵢ` solving
//! `m × d(ψ) = P cos ψ + Q sin ψ = 0`, i.e. `ψᵢ = atan(−P/Q)` mod π, and at
//! any ψ its angular residual is `sin r = (m × d(ψ)) / |d(ψ)|`. Working in
//! azimuth rather than in image coordinates, a vanishing point at infinity
//! (bands square across the view, all images parallel to the horizon) is no
//! special case.
//!
//! Fit ([`fit_band_azimuth`]), robust to cells on sloped ground: such a cell
//! sees bands tilted out of the horizontal plane, whose images meet the
//! horizon elsewhere. On one hillside the displacement varies with the
//! cell's distance below the horizon, so sloped cells scatter in ψ while
//! level cells agree. Every intersection `ψᵢ` is a candidate; each is scored
//! by the weighted truncated-quadratic consensus of all lines' angular
//! residuals (MSAC: Torr & Zisserman, "MLESAC: a new robust estimator with
//! application to estimating image geometry", CVIU 78, 2000; exhaustive over
//! the candidates, no random sampling, so deterministic). The best candidate
//! is refined by iteratively reweighted least squares over its inliers
//! (Tukey's biweight; each step the smallest eigenvector of a 2×2 scatter
//! matrix, closed form), five times. The
//! standard error of ψ follows from the inliers' residual spread and the
//! sensitivity `∂r/∂ψ`. A frame is blind, and has no fit, when too few lines
//! or too little of the weight agree, or when that standard error is too
//! large: the azimuth parametrisation makes a far-off vanishing point
//! harmless in itself, so "too far off the frame to be placed" is measured
//! by its own uncertainty. Lines whose pixel is not below the horizon (sky,
//! distant ridges) are not used.
//!
//! The premise that some ground in view is level fails on a hillside that
//! fills the view; there the bands on ground parallel to the rover's own
//! meet on the vanishing line of the rover's plane.
//! [`fit_band_azimuth_level_or_rover_plane`] fits under both premises and
//! keeps the one more lines support.
//!
//! Fusion over frames ([`AzimuthTracker`]). Assumed: the bands are fixed in
//! the world over the tracker's window (a few frames, a few metres of
//! drive), and the measured heading has white noise of a known standard
//! deviation (the rover's own sensor specification) plus at most a constant
//! bias, which cancels because each past fit is carried to the present by
//! the measured heading change. Each past fit predicts today's relative
//! azimuth with its own variance plus twice the heading variance; the
//! current fit enters without heading noise. A weighted median drops fits
//! that disagree by more than a few standard deviations (a frame dominated
//! by one hillside), and the rest are averaged with inverse-variance
//! weights. Without fits in the window there is no azimuth.
//!
//! Two band families ([`fit_two_band_azimuths_level_or_rover_plane`]): a
//! second vanishing point is fitted on the lines the first leaves
//! unexplained; there is no fusion over frames for it.
//!
//! Does not: handle more than two band families or strongly curved bands,
//! ground that curves away from both level and the rover's plane across
//! the view (a dome seen from its flank: the better premise still fits only
//! part of it), use the terrain, or estimate slopes (that is
//! `perspective_slope_known_stripe_rad`, with the fitted azimuth).

use std::collections::VecDeque;
use std::f64::consts::{FRAC_PI_2, PI};

use glam::DVec3;

use crate::perspective::CameraModel;

/// One striation line seen in a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BandLine {
    /// A pixel on the line, u right, pixels.
    pub u_px: f64,
    /// A pixel on the line, v down, pixels.
    pub v_px: f64,
    /// Image angle, radians counter-clockwise from the image horizontal
    /// (positive rising to the right), taken mod π.
    pub angle_rad: f64,
    /// Weight ≥ 0 in the fit (e.g. the cell's confidence).
    pub weight: f64,
}

/// Parameters of [`fit_band_azimuth`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VanishingParams {
    /// Angular residual up to which a line supports an azimuth, radians.
    pub inlier_tol_rad: f64,
    /// Fewest supporting lines for a fit.
    pub min_inliers: usize,
    /// Smallest fraction of the total weight that must support the fit.
    pub min_inlier_weight_frac: f64,
    /// Largest standard error of the fitted azimuth, radians; above it the
    /// frame has no fit.
    pub max_azimuth_std_rad: f64,
    /// Smallest angle below the horizon of a line's pixel ray, radians;
    /// lines at or above the horizon are not used.
    pub min_depression_rad: f64,
}

impl Default for VanishingParams {
    /// Inliers within 2°, at least 6 lines carrying 30 % of the weight, a
    /// standard error of at most 3°, pixels at least 1° below the horizon.
    fn default() -> Self {
        VanishingParams {
            inlier_tol_rad: 2f64.to_radians(),
            min_inliers: 6,
            min_inlier_weight_frac: 0.3,
            max_azimuth_std_rad: 3f64.to_radians(),
            min_depression_rad: 1f64.to_radians(),
        }
    }
}

/// The fitted direction of the bands in one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AzimuthFit {
    /// Bands' azimuth, radians counter-clockwise from the camera's
    /// horizontal forward direction, in `[0, π)`.
    pub azimuth_rad: f64,
    /// Standard error of `azimuth_rad`, radians.
    pub std_rad: f64,
    /// Lines that support the fit.
    pub inliers: usize,
    /// Lines below the horizon that took part.
    pub lines_used: usize,
}

/// A line's coefficients: its level-band image direction at ψ is
/// `cos ψ (a1, a2) + sin ψ (b1, b2)`; the cross product of the measured
/// direction with it is `p cos ψ + q sin ψ`.
#[derive(Clone, Copy, Debug)]
struct Coeffs {
    a1: f64,
    a2: f64,
    b1: f64,
    b2: f64,
    p: f64,
    q: f64,
    w: f64,
    /// The azimuth at which this line passes through the vanishing point, in `[0, π)`.
    psi: f64,
}

impl Coeffs {
    /// `sin²` of the angular residual at (cos ψ, sin ψ), and the residual's
    /// sensitivity `∂(sin r)/∂ψ` (to first order).
    fn residual(&self, c: f64, s: f64) -> Option<(f64, f64)> {
        let du = c * self.a1 + s * self.b1;
        let dv = c * self.a2 + s * self.b2;
        let n2 = du * du + dv * dv;
        if n2 <= 0.0 || !n2.is_finite() {
            return None;
        }
        let n = n2.sqrt();
        let x = (self.p * c + self.q * s) / n;
        let dx = (-self.p * s + self.q * c) / n;
        Some((x, dx))
    }
}

/// Wraps an angle into `[0, π)`.
fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(PI);
    if w >= PI {
        0.0
    } else {
        w
    }
}

/// Wraps an angle difference into `[−π/2, π/2)`.
fn wrap_half(a: f64) -> f64 {
    wrap_pi(a + FRAC_PI_2) - FRAC_PI_2
}

fn coefficients(cam: &CameraModel, lines: &[BandLine], params: &VanishingParams) -> Vec<Coeffs> {
    let mut out = Vec::with_capacity(lines.len());
    let finite_cam = [cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px]
        .iter()
        .all(|x| x.is_finite())
        && cam.fx_px > 0.0
        && cam.fy_px > 0.0;
    let Some(r_h) = cam.horizontal_right().filter(|_| finite_cam) else {
        return out;
    };
    let f_h = DVec3::Z.cross(r_h);
    let camera_from_world = cam.world_from_camera.transpose();
    let a = camera_from_world * f_h;
    let b = camera_from_world * (-r_h);
    let min_down = params.min_depression_rad.sin();
    for l in lines {
        if ![l.u_px, l.v_px, l.angle_rad, l.weight]
            .iter()
            .all(|x| x.is_finite())
            || l.weight <= 0.0
        {
            continue;
        }
        let x = (l.u_px - cam.cx_px) / cam.fx_px;
        let y = (l.v_px - cam.cy_px) / cam.fy_px;
        let ray = cam.world_from_camera * DVec3::new(x, y, 1.0);
        if ray.z > -min_down * ray.length() {
            continue;
        }
        let a1 = cam.fx_px * (a.x - x * a.z);
        let a2 = cam.fy_px * (a.y - y * a.z);
        let b1 = cam.fx_px * (b.x - x * b.z);
        let b2 = cam.fy_px * (b.y - y * b.z);
        let (mu, mv) = (l.angle_rad.cos(), -l.angle_rad.sin());
        let p = a1 * mv - a2 * mu;
        let q = b1 * mv - b2 * mu;
        if p == 0.0 && q == 0.0 {
            continue;
        }
        out.push(Coeffs {
            a1,
            a2,
            b1,
            b2,
            p,
            q,
            w: l.weight,
            psi: wrap_pi((-p).atan2(q)),
        });
    }
    out
}

/// Weighted MSAC score of azimuth ψ over all lines.
fn score(coeffs: &[Coeffs], psi: f64, tol2: f64) -> f64 {
    let (s, c) = psi.sin_cos();
    coeffs
        .iter()
        .filter_map(|k| {
            let (x, _) = k.residual(c, s)?;
            let e = x * x / tol2;
            (e < 1.0).then_some(k.w * (1.0 - e))
        })
        .sum()
}

/// Fits the bands' azimuth to one frame's lines; `None` where the frame is
/// blind (see the module doc).
pub fn fit_band_azimuth(
    cam: &CameraModel,
    lines: &[BandLine],
    params: &VanishingParams,
) -> Option<AzimuthFit> {
    let coeffs = coefficients(cam, lines, params);
    if coeffs.len() < params.min_inliers.max(2) {
        return None;
    }
    let sin_tol = params.inlier_tol_rad.sin();
    let tol2 = sin_tol * sin_tol;
    if tol2.is_nan() || tol2 <= 0.0 {
        return None;
    }
    // Exhaustive consensus over the lines' own vanishing azimuths; ties
    // keep the first (deterministic).
    let mut best = (f64::NEG_INFINITY, 0.0);
    for k in &coeffs {
        let sc = score(&coeffs, k.psi, tol2);
        if sc > best.0 {
            best = (sc, k.psi);
        }
    }
    let mut psi = best.1;
    let total_w: f64 = coeffs.iter().map(|k| k.w).sum();
    // Iteratively reweighted least squares over the inliers: minimise
    // Σ w (p c + q s)² / |d|², the smallest eigenvector of the 2×2 scatter
    // matrix of (p, q) / |d|, with biweights from the last residuals.
    for _ in 0..5 {
        let (s, c) = psi.sin_cos();
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for k in &coeffs {
            let Some((x, _)) = k.residual(c, s) else {
                continue;
            };
            if x * x >= tol2 {
                continue;
            }
            // Tukey's biweight: lines near the tolerance pull little.
            let e = 1.0 - x * x / tol2;
            let w = k.w * e * e;
            let du = c * k.a1 + s * k.b1;
            let dv = c * k.a2 + s * k.b2;
            let n2 = du * du + dv * dv;
            sxx += w * k.p * k.p / n2;
            sxy += w * k.p * k.q / n2;
            syy += w * k.q * k.q / n2;
        }
        // Eigenvector of the smaller eigenvalue of [[sxx, sxy], [sxy, syy]]:
        // its direction angle φ satisfies tan 2φ = 2 sxy / (sxx − syy) for
        // the larger one, so the smaller is φ + π/2.
        if sxx + syy <= 0.0 {
            return None;
        }
        let phi_big = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        let next = wrap_pi(phi_big + FRAC_PI_2);
        if !next.is_finite() {
            return None;
        }
        psi = next;
    }
    // Inliers, residual spread and sensitivity at the refined azimuth.
    let (s, c) = psi.sin_cos();
    let (mut n, mut w_in, mut wr2, mut wj2) = (0usize, 0.0, 0.0, 0.0);
    for k in &coeffs {
        let Some((x, dx)) = k.residual(c, s) else {
            continue;
        };
        if x * x >= tol2 {
            continue;
        }
        n += 1;
        w_in += k.w;
        let r = x.clamp(-1.0, 1.0).asin();
        wr2 += k.w * r * r;
        wj2 += k.w * dx * dx;
    }
    if n < params.min_inliers.max(2) || w_in < params.min_inlier_weight_frac * total_w {
        return None;
    }
    let mean_w = w_in / n as f64;
    // Residual variance with n − 1 degrees of freedom; a floor of a tenth of
    // the tolerance keeps a perfect fit from claiming zero uncertainty.
    let sigma_r2 = (wr2 / mean_w / (n - 1) as f64).max((0.1 * params.inlier_tol_rad).powi(2));
    let info = wj2 / mean_w;
    if info.is_nan() || info <= 0.0 {
        return None;
    }
    let std_rad = (sigma_r2 / info).sqrt();
    (std_rad <= params.max_azimuth_std_rad).then_some(AzimuthFit {
        azimuth_rad: psi,
        std_rad,
        inliers: n,
        lines_used: coeffs.len(),
    })
}

/// Parameters of [`AzimuthTracker`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerParams {
    /// Frames whose fits are fused (the current one included); 1 = no
    /// fusion over frames.
    pub window_frames: usize,
    /// Standard deviation of the measured heading's white noise, radians
    /// (the heading sensor's specification).
    pub heading_noise_std_rad: f64,
    /// Fits farther than this many standard deviations from the weighted
    /// median are left out.
    pub outlier_sigmas: f64,
    /// Error a fit's own residual spread does not show (a hillside that
    /// fools most of one frame), added in quadrature to every fit's
    /// standard error, radians.
    pub fit_floor_std_rad: f64,
}

impl Default for TrackerParams {
    /// Five frames, 1° heading noise, 3 σ, a 1° floor.
    fn default() -> Self {
        TrackerParams {
            window_frames: 5,
            heading_noise_std_rad: 1f64.to_radians(),
            outlier_sigmas: 3.0,
            fit_floor_std_rad: 1f64.to_radians(),
        }
    }
}

/// Fuses per-frame azimuth fits over a window of frames in the world frame
/// (see the module doc).
#[derive(Clone, Debug)]
pub struct AzimuthTracker {
    params: TrackerParams,
    /// Past frames: (world azimuth = fit + measured heading, fit variance),
    /// `None` where the frame had no fit. Newest last.
    history: VecDeque<Option<(f64, f64)>>,
}

impl AzimuthTracker {
    /// An empty tracker.
    pub fn new(params: TrackerParams) -> Self {
        AzimuthTracker {
            params,
            history: VecDeque::new(),
        }
    }

    /// Adds this frame's fit (taken at measured heading `heading_rad`,
    /// counter-clockwise from east) and returns the fused azimuth relative to
    /// the camera's forward direction now, in `[0, π)`, or `None` when no
    /// frame in the window had a fit.
    pub fn update(&mut self, fit: Option<&AzimuthFit>, heading_rad: f64) -> Option<f64> {
        let window = self.params.window_frames.max(1);
        let entry = fit
            .filter(|f| heading_rad.is_finite() && f.azimuth_rad.is_finite())
            .map(|f| {
                (
                    wrap_pi(f.azimuth_rad + heading_rad),
                    f.std_rad.powi(2) + self.params.fit_floor_std_rad.powi(2),
                )
            });
        self.history.push_back(entry);
        while self.history.len() > window {
            self.history.pop_front();
        }
        if !heading_rad.is_finite() {
            return None;
        }
        let vh = self.params.heading_noise_std_rad.powi(2);
        let newest = self.history.len() - 1;
        // Each fit's prediction of the relative azimuth now, and its variance.
        let preds: Vec<(f64, f64)> = self
            .history
            .iter()
            .enumerate()
            .filter_map(|(i, e)| {
                let (w_az, var) = (*e)?;
                let var = if i == newest { var } else { var + 2.0 * vh };
                Some((wrap_pi(w_az - heading_rad), var.max(1e-12)))
            })
            .collect();
        fuse(&preds, self.params.outlier_sigmas)
    }
}

/// Robust inverse-variance mean of azimuths mod π: weighted median, drop
/// those beyond `k` σ of it, average the rest.
fn fuse(preds: &[(f64, f64)], k: f64) -> Option<f64> {
    if preds.is_empty() {
        return None;
    }
    // Weighted median on the circle mod π: the prediction minimising the
    // weighted sum of absolute wrapped differences (few entries: exhaustive).
    let mut best = (f64::INFINITY, preds[0].0);
    for &(c, _) in preds {
        let cost: f64 = preds
            .iter()
            .map(|&(a, v)| wrap_half(a - c).abs() / v.sqrt())
            .sum();
        // Ties go to the later (newer) prediction.
        if cost <= best.0 {
            best = (cost, c);
        }
    }
    let med = best.1;
    let med_var = preds
        .iter()
        .find(|p| p.0 == med)
        .map(|p| p.1)
        .unwrap_or(0.0);
    let (mut sw, mut swd) = (0.0, 0.0);
    for &(a, v) in preds {
        let d = wrap_half(a - med);
        if d.abs() <= k * (v + med_var).sqrt() {
            sw += 1.0 / v;
            swd += d / v;
        }
    }
    (sw > 0.0).then(|| wrap_pi(med + swd / sw))
}

/// [`fit_band_azimuth`] under two premises, the better supported one
/// kept: the bands lie on level ground (the horizon of `level`, the camera
/// with the measured roll and pitch), or on the plane the rover stands on
/// (the horizon of `ground`, the same camera with zero roll and pitch: the
/// vanishing line of that plane). On a hillside that fills the view no
/// cell is level, and the level premise can find a minority of cells that
/// agree by chance on a wrong azimuth; the bands on ground parallel to the
/// rover's own meet on the rover plane's horizon instead. The premise with
/// more inlying lines wins (a tie goes to level ground, where both agree
/// when the rover is level). A band direction found on the rover's plane
/// is carried to the world by the measured attitude (`level`'s rotation
/// times `ground`'s inverse) and its horizontal part gives the azimuth,
/// relative to `level`'s horizontal forward as [`fit_band_azimuth`]'s.
pub fn fit_band_azimuth_level_or_rover_plane(
    level: &CameraModel,
    ground: &CameraModel,
    lines: &[BandLine],
    params: &VanishingParams,
) -> Option<AzimuthFit> {
    let on_level = fit_band_azimuth(level, lines, params);
    let on_plane = fit_band_azimuth(ground, lines, params).and_then(|f| to_level(level, ground, f));
    match (on_level, on_plane) {
        (Some(l), Some(g)) if g.inliers > l.inliers => Some(g),
        (None, g) => g,
        (l, _) => l,
    }
}

/// A fit made on `ground`'s horizon, as an azimuth relative to `level`'s
/// horizontal forward (see [`fit_band_azimuth_level_or_rover_plane`]).
fn to_level(level: &CameraModel, ground: &CameraModel, f: AzimuthFit) -> Option<AzimuthFit> {
    let attitude = level.world_from_camera * ground.world_from_camera.transpose();
    let t = attitude * ground.band_direction(f.azimuth_rad)?;
    let (f_h, r_h) = level.horizontal_axes()?;
    let az = (-t.dot(r_h)).atan2(t.dot(f_h));
    az.is_finite().then(|| AzimuthFit {
        azimuth_rad: wrap_pi(az),
        ..f
    })
}

/// Two band families (old and new sastrugi): the first family's azimuth as
/// [`fit_band_azimuth`] finds it, then a second fit on the lines that the
/// first does not explain (angular residual at or above
/// `inlier_tol_rad`), kept when it lies at least `min_separation_rad` from
/// the first (mod π) and meets the same tests on those lines (sequential
/// RANSAC, as for several vanishing points: e.g. J.-P. Tardif, "Non-iterative
/// approach for fast and accurate vanishing point detection", ICCV 2009,
/// which discusses its limits). Under both premises of
/// [`fit_band_azimuth_level_or_rover_plane`]; the separation is checked
/// after both fits are carried to `level`'s frame, and the premise whose
/// two fits have more inlying lines wins (a tie goes to level ground).
/// Deciding on the first fit alone was tried: on two families over level
/// ground under a camera rolled 6° and pitched −4° (the unit test) the
/// second azimuth came out 9° off. The price of the sum is that a spurious
/// second family can tip the choice. Output in `level`'s frame, `[first,
/// second]`; the second is `None` when only one family is found, both are
/// `None` when none is. Which family comes first can change from frame to
/// frame.
pub fn fit_two_band_azimuths_level_or_rover_plane(
    level: &CameraModel,
    ground: &CameraModel,
    lines: &[BandLine],
    min_separation_rad: f64,
    params: &VanishingParams,
) -> [Option<AzimuthFit>; 2] {
    let two = |cam: &CameraModel| {
        let Some(first) = fit_band_azimuth(cam, lines, params) else {
            return [None, None];
        };
        let rest = lines_off_azimuth(cam, lines, first.azimuth_rad, params);
        [Some(first), fit_band_azimuth(cam, &rest, params)]
    };
    // Separation checked in `level`'s frame, the one the caller solves in.
    let separated = |[first, second]: [Option<AzimuthFit>; 2]| {
        let second = second.filter(|f| {
            first.is_some_and(|a| {
                wrap_half(f.azimuth_rad - a.azimuth_rad).abs() >= min_separation_rad
            })
        });
        [first, second]
    };
    let inliers =
        |f: &[Option<AzimuthFit>; 2]| f.iter().flatten().map(|f| f.inliers).sum::<usize>();
    let on_level = separated(two(level));
    let on_plane = separated(two(ground).map(|f| f.and_then(|f| to_level(level, ground, f))));
    if on_plane[0].is_some() && inliers(&on_plane) > inliers(&on_level) {
        on_plane
    } else {
        on_level
    }
}

/// The lines below the horizon whose angular residual at azimuth `psi`
/// (relative to `cam`'s horizontal forward) is at least `inlier_tol_rad`.
fn lines_off_azimuth(
    cam: &CameraModel,
    lines: &[BandLine],
    psi: f64,
    params: &VanishingParams,
) -> Vec<BandLine> {
    let (s, c) = psi.sin_cos();
    let sin_tol = params.inlier_tol_rad.sin();
    lines
        .iter()
        .filter(|l| {
            coefficients(cam, std::slice::from_ref(l), params)
                .first()
                .and_then(|k| k.residual(c, s))
                .is_some_and(|(x, _)| x.abs() >= sin_tol)
        })
        .copied()
        .collect()
}

/// The image point where bands of relative azimuth `azimuth_rad` vanish on
/// level ground, pixels; `None` when it lies behind the camera or at
/// infinity (bands parallel to the image plane).
pub fn vanishing_point_px(cam: &CameraModel, azimuth_rad: f64) -> Option<(f64, f64)> {
    let d = cam.world_from_camera.transpose() * cam.band_direction(azimuth_rad)?;
    // Either direction of the undirected bands may face the camera.
    let d = if d.z < 0.0 { -d } else { d };
    (d.z > 1e-9).then(|| cam.project_camera_point(d)).flatten()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perspective::{perspective_slope_known_stripe_rad, PerspectiveParams};

    const W: f64 = 640.0;
    const H: f64 = 480.0;

    /// The image line at pixel (u, v) of a 3-D line along `d_world` through
    /// the point seen there, by projecting two of its points (no use of the
    /// closed form).
    fn synth_angle(cam: &CameraModel, u: f64, v: f64, depth_m: f64, d_world: DVec3) -> f64 {
        let camera_from_world = cam.world_from_camera.transpose();
        let ray = DVec3::new(
            (u - cam.cx_px) / cam.fx_px,
            (v - cam.cy_px) / cam.fy_px,
            1.0,
        );
        let p = ray * depth_m;
        let d = camera_from_world * d_world;
        let (u1, v1) = cam.project_camera_point(p - 0.2 * d).expect("front");
        let (u2, v2) = cam.project_camera_point(p + 0.2 * d).expect("front");
        (-(v2 - v1)).atan2(u2 - u1)
    }

    fn cam(roll_deg: f64, pitch_deg: f64) -> CameraModel {
        CameraModel::from_attitude(
            554.3,
            554.3,
            W / 2.0,
            H / 2.0,
            20f64.to_radians(),
            roll_deg.to_radians(),
            pitch_deg.to_radians(),
        )
    }

    /// Band direction of azimuth `psi` (relative to the camera's forward)
    /// on ground of slope `alpha` along the camera's horizontal right.
    fn band_dir(cam: &CameraModel, psi: f64, alpha: f64) -> DVec3 {
        let r_h = cam.horizontal_right().expect("right");
        let f_h = DVec3::Z.cross(r_h);
        let s = psi.cos() * f_h - psi.sin() * r_h;
        alpha.cos() * s + alpha.sin() * r_h.dot(s) * DVec3::Z
    }

    /// The band direction on the plane of a rover whose measured camera is
    /// `c` and whose level camera is `g`: the direction within the plane
    /// that `g` sees at relative azimuth `psi`, carried to the world, and its
    /// azimuth relative to `c`'s horizontal forward.
    fn on_rover_plane(c: &CameraModel, g: &CameraModel, psi: f64) -> (DVec3, f64) {
        let t =
            c.world_from_camera * g.world_from_camera.transpose() * g.band_direction(psi).unwrap();
        let (f_h, r_h) = c.horizontal_axes().unwrap();
        (t, wrap_pi((-t.dot(r_h)).atan2(t.dot(f_h))))
    }

    /// Cells of the lower 7 rows of an 8×8 grid of a 640×480 frame.
    fn grid_pixels() -> Vec<(usize, usize, f64, f64)> {
        let mut out = Vec::new();
        for row in 1..8 {
            for col in 0..8 {
                let u = (col as f64 + 0.5) * W / 8.0 + 7.0 * ((row * 3 + col) % 5) as f64 - 14.0;
                let v = (row as f64 + 0.5) * H / 8.0 + 5.0 * ((row + 2 * col) % 3) as f64;
                out.push((row, col, u, v));
            }
        }
        out
    }

    /// Lines of bands at `psi` on level ground everywhere except where
    /// `slope_of(row, col)` says otherwise (radians).
    fn lines(cam: &CameraModel, psi: f64, slope_of: impl Fn(usize, usize) -> f64) -> Vec<BandLine> {
        grid_pixels()
            .into_iter()
            .map(|(row, col, u, v)| {
                let d = band_dir(cam, psi, slope_of(row, col));
                BandLine {
                    u_px: u,
                    v_px: v,
                    angle_rad: synth_angle(cam, u, v, 8.0, d),
                    weight: 0.6 + 0.05 * ((row + col) % 4) as f64,
                }
            })
            .collect()
    }

    #[test]
    fn recovers_the_azimuth_on_level_ground() {
        let params = VanishingParams::default();
        let mut n = 0;
        for (roll, pitch) in [(0.0, 0.0), (6.0, -4.0), (-9.0, 7.0)] {
            let c = cam(roll, pitch);
            for psi_deg in [20.0f64, 45.0, 70.0, 90.0, 105.0, 135.0, 160.0] {
                let psi = psi_deg.to_radians();
                let fit = fit_band_azimuth(&c, &lines(&c, psi, |_, _| 0.0), &params)
                    .unwrap_or_else(|| panic!("no fit at {psi_deg}"));
                assert!(
                    wrap_half(fit.azimuth_rad - psi).abs() < 1e-6,
                    "roll {roll} pitch {pitch} psi {psi_deg}: got {}",
                    fit.azimuth_rad.to_degrees()
                );
                assert_eq!(fit.inliers, fit.lines_used);
                assert!(fit.lines_used >= 48, "{} lines", fit.lines_used);
                assert!(fit.std_rad < 0.5f64.to_radians());
                n += 1;
            }
        }
        assert_eq!(n, 21);
    }

    #[test]
    fn two_families_give_two_vanishing_points_and_one_gives_one() {
        let params = VanishingParams::default();
        let sep = 20f64.to_radians();
        let mut n = 0;
        for (roll, pitch) in [(0.0, 0.0), (6.0, -4.0)] {
            let c = cam(roll, pitch);
            let rover_plane = cam(0.0, 0.0);
            for (a_deg, b_deg) in [(90.0f64, 45.0f64), (110.0, 20.0), (60.0, 150.0)] {
                let (a, b) = (a_deg.to_radians(), b_deg.to_radians());
                // The two families in alternate grid cells.
                let la = lines(&c, a, |_, _| 0.0);
                let lb = lines(&c, b, |_, _| 0.0);
                let mixed: Vec<BandLine> = la
                    .iter()
                    .zip(&lb)
                    .enumerate()
                    .map(|(i, (x, y))| if i % 2 == 0 { *x } else { *y })
                    .collect();
                let [first, second] = fit_two_band_azimuths_level_or_rover_plane(
                    &c,
                    &rover_plane,
                    &mixed,
                    sep,
                    &params,
                );
                let (first, second) = (first.expect("first"), second.expect("second"));
                let found = [first.azimuth_rad, second.azimuth_rad];
                // Within 0.05°: where the other family's image runs within
                // the inlier tolerance of a band's, it pulls the refit a
                // little.
                for want in [a, b] {
                    assert!(
                        found
                            .iter()
                            .any(|f| wrap_half(f - want).abs() < 0.05f64.to_radians()),
                        "roll {roll} pitch {pitch} families {a_deg}/{b_deg}: found {:?}",
                        found.map(f64::to_degrees)
                    );
                }
                // One family alone: no second vanishing point.
                let [one, none] =
                    fit_two_band_azimuths_level_or_rover_plane(&c, &rover_plane, &la, sep, &params);
                let one = one.expect("one");
                assert!(wrap_half(one.azimuth_rad - a).abs() < 1e-6, "{one:?}");
                assert!(none.is_none(), "{none:?}");
                n += 1;
            }
        }
        assert_eq!(n, 6);
        // Two families on the plane a rolled and pitched rover stands on:
        // both fitted on that plane's horizon and carried to level's frame.
        let c = cam(-12.0, 4.0);
        let g = cam(0.0, 0.0);
        let (ta, wa) = on_rover_plane(&c, &g, 80f64.to_radians());
        let (tb, wb) = on_rover_plane(&c, &g, 20f64.to_radians());
        let mixed: Vec<BandLine> = grid_pixels()
            .into_iter()
            .enumerate()
            .map(|(i, (row, col, u, v))| BandLine {
                u_px: u,
                v_px: v,
                angle_rad: synth_angle(&c, u, v, 8.0, if i % 2 == 0 { ta } else { tb }),
                weight: 0.6 + 0.05 * ((row + col) % 4) as f64,
            })
            .collect();
        let [first, second] =
            fit_two_band_azimuths_level_or_rover_plane(&c, &g, &mixed, sep, &params);
        let found = [
            first.expect("first").azimuth_rad,
            second.expect("second").azimuth_rad,
        ];
        for want in [wa, wb] {
            assert!(
                found
                    .iter()
                    .any(|f| wrap_half(f - want).abs() < 0.05f64.to_radians()),
                "on the rover's plane: found {:?}, want {} and {}",
                found.map(f64::to_degrees),
                wa.to_degrees(),
                wb.to_degrees()
            );
        }
    }

    #[test]
    fn a_hillside_does_not_drag_the_azimuth() {
        // The right three columns see a hillside of +12° (about 40 % of the
        // cells), two scattered cells are clutter at random angles.
        let params = VanishingParams::default();
        let mut worst: f64 = 0.0;
        let mut n = 0;
        for (roll, pitch) in [(0.0, 0.0), (4.0, 3.0)] {
            let c = cam(roll, pitch);
            for psi_deg in [40.0f64, 65.0, 90.0, 120.0, 145.0] {
                let psi = psi_deg.to_radians();
                let mut ls = lines(
                    &c,
                    psi,
                    |_, col| {
                        if col >= 5 {
                            12f64.to_radians()
                        } else {
                            0.0
                        }
                    },
                );
                ls[3].angle_rad = 0.7;
                ls[30].angle_rad = -1.1;
                let fit = fit_band_azimuth(&c, &ls, &params).expect("fit");
                let err = wrap_half(fit.azimuth_rad - psi).abs();
                worst = worst.max(err);
                assert!(
                    err < 0.25f64.to_radians(),
                    "psi {psi_deg}: got {} ({} inliers)",
                    fit.azimuth_rad.to_degrees(),
                    fit.inliers
                );
                // The naive alternative, a plain mean of every line's own
                // vanishing azimuth, is dragged far off by the same cells.
                let coeffs = coefficients(&c, &ls, &params);
                let naive = coeffs.iter().map(|k| wrap_half(k.psi - psi)).sum::<f64>()
                    / coeffs.len() as f64;
                assert!(
                    naive.abs() > 1f64.to_radians(),
                    "naive {}",
                    naive.to_degrees()
                );
                n += 1;
            }
        }
        assert_eq!(n, 10);
        assert!(worst.is_finite());
    }

    #[test]
    fn slopes_from_the_fitted_azimuth_match_the_known_one() {
        let vparams = VanishingParams::default();
        let pparams = PerspectiveParams::default();
        let c = cam(3.0, -2.0);
        let mut n = 0;
        for psi_deg in [50.0f64, 75.0, 90.0, 110.0, 130.0] {
            let psi = psi_deg.to_radians();
            // A gentle hillside on the left two columns, rising both ways.
            let slope = |row: usize, col: usize| match col {
                0 => 8f64.to_radians(),
                1 if row.is_multiple_of(2) => -6f64.to_radians(),
                _ => 0.0,
            };
            let ls = lines(&c, psi, slope);
            let fit = fit_band_azimuth(&c, &ls, &vparams).expect("fit");
            for ((row, col, _, _), l) in grid_pixels().into_iter().zip(&ls) {
                let known = perspective_slope_known_stripe_rad(
                    &c,
                    l.u_px,
                    l.v_px,
                    l.angle_rad,
                    psi,
                    &pparams,
                );
                let found = perspective_slope_known_stripe_rad(
                    &c,
                    l.u_px,
                    l.v_px,
                    l.angle_rad,
                    fit.azimuth_rad,
                    &pparams,
                );
                match (known, found) {
                    (Some(k), Some(f)) => {
                        assert!((k - f).abs() < 1e-3, "psi {psi_deg} ({row},{col})");
                        assert!((k - slope(row, col)).abs() < 1e-6);
                        n += 1;
                    }
                    (None, None) => {}
                    other => panic!("psi {psi_deg} ({row},{col}): {other:?}"),
                }
            }
        }
        assert!(n > 150, "only {n} slopes compared");
    }

    #[test]
    fn noisy_angles_give_an_honest_standard_error() {
        // Deterministic pseudo-noise of ±0.6° on every line.
        let params = VanishingParams::default();
        let c = cam(0.0, 0.0);
        let mut errs = Vec::new();
        for (trial, psi_deg) in [60.0f64, 80.0, 90.0, 100.0, 125.0].iter().enumerate() {
            let psi = psi_deg.to_radians();
            let mut ls = lines(&c, psi, |_, _| 0.0);
            for (i, l) in ls.iter_mut().enumerate() {
                let h = ((i * 7919 + trial * 104_729) % 1000) as f64 / 1000.0 - 0.5;
                l.angle_rad += 1.2f64.to_radians() * h;
            }
            let fit = fit_band_azimuth(&c, &ls, &params).expect("fit");
            let err = wrap_half(fit.azimuth_rad - psi).abs();
            assert!(
                err < 4.0 * fit.std_rad && fit.std_rad < 1f64.to_radians(),
                "psi {psi_deg}: err {} std {}",
                err.to_degrees(),
                fit.std_rad.to_degrees()
            );
            errs.push(err);
        }
        assert_eq!(errs.len(), 5);
    }

    #[test]
    fn blind_frames_have_no_fit() {
        let params = VanishingParams::default();
        let c = cam(0.0, 0.0);
        // Too few lines.
        let few: Vec<BandLine> = lines(&c, 1.2, |_, _| 0.0).into_iter().take(4).collect();
        assert_eq!(fit_band_azimuth(&c, &few, &params), None);
        // No agreement: lines at scattered angles.
        let mut scattered = lines(&c, 1.2, |_, _| 0.0);
        for (i, l) in scattered.iter_mut().enumerate() {
            l.angle_rad = ((i * 37) % 180) as f64 * PI / 180.0 - FRAC_PI_2;
        }
        assert_eq!(fit_band_azimuth(&c, &scattered, &params), None);
        // Only lines above the horizon (the top of a camera pitched up).
        let up = CameraModel::from_attitude(
            554.3,
            554.3,
            W / 2.0,
            H / 2.0,
            -40f64.to_radians(),
            0.0,
            0.0,
        );
        let sky: Vec<BandLine> = (0..20)
            .map(|i| BandLine {
                u_px: 30.0 * i as f64,
                v_px: 60.0,
                angle_rad: 0.0,
                weight: 1.0,
            })
            .collect();
        assert_eq!(fit_band_azimuth(&up, &sky, &params), None);
        // Bad input.
        let mut bad = lines(&c, 1.2, |_, _| 0.0);
        for l in &mut bad {
            l.angle_rad = f64::NAN;
        }
        assert_eq!(fit_band_azimuth(&c, &bad, &params), None);
        let zero_f = CameraModel { fx_px: 0.0, ..c };
        assert_eq!(
            fit_band_azimuth(&zero_f, &lines(&c, 1.2, |_, _| 0.0), &params),
            None
        );
        assert_eq!(fit_band_azimuth(&c, &[], &params), None);
    }

    #[test]
    fn vanishing_point_lies_on_the_lines() {
        let c = cam(5.0, 2.0);
        let psi = 50f64.to_radians();
        let (vu, vv) = vanishing_point_px(&c, psi).expect("in front");
        for l in lines(&c, psi, |_, _| 0.0) {
            // The line through (u, v) at its angle passes through the VP.
            let (mu, mv) = (l.angle_rad.cos(), -l.angle_rad.sin());
            let cross = (vu - l.u_px) * mv - (vv - l.v_px) * mu;
            let dist = ((vu - l.u_px).powi(2) + (vv - l.v_px).powi(2)).sqrt();
            assert!(cross.abs() < 1e-6 * dist.max(1.0), "{cross}");
        }
        // Square across the view: parallel to the image plane only when the
        // camera is not pitched; pitched down they meet far to the side.
        let level = CameraModel::from_attitude(554.3, 554.3, W / 2.0, H / 2.0, 0.0, 0.0, 0.0);
        assert_eq!(vanishing_point_px(&level, FRAC_PI_2), None);
    }

    #[test]
    fn tracker_carries_fits_by_the_heading_and_drops_outliers() {
        let mut t = AzimuthTracker::new(TrackerParams::default());
        let fit = |az_deg: f64| AzimuthFit {
            azimuth_rad: wrap_pi(az_deg.to_radians()),
            std_rad: 0.5f64.to_radians(),
            inliers: 20,
            lines_used: 40,
        };
        // Bands at world azimuth 90°; the rover turns from heading 0° to 40°.
        let world = 90.0;
        let mut out = Vec::new();
        for (i, heading_deg) in [0.0f64, 10.0, 20.0, 30.0, 40.0].iter().enumerate() {
            let rel = world - heading_deg;
            // Frame 1 is fooled by a hillside by 15°.
            let f = fit(if i == 1 { rel + 15.0 } else { rel });
            let got = t
                .update(Some(&f), heading_deg.to_radians())
                .expect("azimuth");
            out.push(wrap_half(got - rel.to_radians()).to_degrees());
        }
        assert_eq!(out.len(), 5);
        for (i, e) in out.iter().enumerate() {
            // Frame 1 has only frame 0 beside it, a tie it breaks towards
            // itself; later frames outvote it.
            assert!(e.abs() < 1e-9 || i == 1, "frame {i}: {e}");
        }
        // Frames without a fit keep the window's estimate, until it empties.
        for k in 0..5 {
            let got = t.update(None, 40f64.to_radians());
            if k < 4 {
                let e = wrap_half(got.expect("still in window") - 50f64.to_radians());
                assert!(e.abs() < 0.5f64.to_radians());
            } else {
                assert_eq!(got, None);
            }
        }
        // Wrap-around mod π: fits at 179° and 1° average to 0°.
        let mut t = AzimuthTracker::new(TrackerParams::default());
        t.update(Some(&fit(179.0)), 0.0);
        let got = t.update(Some(&fit(1.0)), 0.0).expect("azimuth");
        assert!(
            wrap_half(got).abs() < 1.5f64.to_radians(),
            "{}",
            got.to_degrees()
        );
    }

    #[test]
    fn a_hillside_under_the_rover_and_in_view_is_fitted_on_its_own_plane() {
        let params = VanishingParams::default();
        let ground = cam(0.0, 0.0);
        let mut n = 0;
        for (roll_deg, pitch_deg) in [(-14.0f64, 0.0f64), (-8.0, 5.0)] {
            // The rover stands on the plane the bands lie on: rolled by
            // `roll_deg` (right side up for a rise to the right) and
            // pitched by `pitch_deg`; every cell in view is on that plane.
            let c = cam(roll_deg, pitch_deg);
            let g = cam(0.0, 0.0);
            for psi_deg in [60.0f64, 90.0, 120.0] {
                let psi = psi_deg.to_radians();
                let (t, psi_world) = on_rover_plane(&c, &g, psi);
                let ls: Vec<BandLine> = grid_pixels()
                    .into_iter()
                    .map(|(row, col, u, v)| BandLine {
                        u_px: u,
                        v_px: v,
                        angle_rad: synth_angle(&c, u, v, 8.0, t),
                        weight: 0.6 + 0.05 * ((row + col) % 4) as f64,
                    })
                    .collect();
                let level_only = fit_band_azimuth(&c, &ls, &params);
                let fit = fit_band_azimuth_level_or_rover_plane(&c, &g, &ls, &params)
                    .expect("a fit on the rover's plane");
                assert!(
                    wrap_half(fit.azimuth_rad - psi_world).abs() < 1e-6,
                    "roll {roll_deg} pitch {pitch_deg} psi {psi_deg}: got {} for {}",
                    fit.azimuth_rad.to_degrees(),
                    psi_world.to_degrees()
                );
                assert_eq!(fit.inliers, fit.lines_used);
                // The level premise alone is blind here, or wrong.
                assert!(
                    level_only.is_none_or(
                        |l| wrap_half(l.azimuth_rad - psi_world).abs() > 1f64.to_radians()
                    ),
                    "{level_only:?}"
                );
                n += 1;
            }
        }
        assert_eq!(n, 6);
        // A level rover over level ground: both premises are one, and the
        // level fit is returned as it is.
        for psi_deg in [45.0f64, 90.0, 135.0] {
            let ls = lines(&ground, psi_deg.to_radians(), |_, _| 0.0);
            assert_eq!(
                fit_band_azimuth_level_or_rover_plane(&ground, &ground, &ls, &params),
                fit_band_azimuth(&ground, &ls, &params)
            );
        }
        // A rover tilted on a hill's foot that sees level ground ahead:
        // the level premise holds and is kept.
        let c = cam(-9.0, 4.0);
        let ls = lines(&c, 70f64.to_radians(), |_, _| 0.0);
        let fit = fit_band_azimuth_level_or_rover_plane(&c, &ground, &ls, &params).expect("fit");
        assert!(wrap_half(fit.azimuth_rad - 70f64.to_radians()).abs() < 1e-6);
    }
}
