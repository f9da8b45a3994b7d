//! Image line angle to terrain slope with the camera's known geometry: the
//! "perspective" estimator, which removes the paper's under-estimate.
//!
//! Inputs: a [`CameraModel`] (pinhole intrinsics in pixels and the rotation
//! `world_from_camera`, camera frame x right, y down, z forward, world z up,
//! built from the mount pitch and the MEASURED roll and pitch, yaw 0), the
//! pixel `(u_px, v_px)` where the striation line was measured, and its image
//! angle (radians, counter-clockwise from the image horizontal, positive
//! rising to the right with v down; taken mod π). Output: the terrain slope α
//! (radians) along the camera's horizontal right vector, positive when the
//! terrain rises to the right, or `None` when the geometry is degenerate or
//! |α| exceeds the search range.
//!
//! Derivation. Let `f_h`, `r_h` be the camera's forward and right vectors
//! projected onto the horizontal plane and normalised (`r_h` is the vector
//! along which ground truth measures slope), `z` world up. A striation on
//! terrain of slope α along `r_h` runs along `d(α) = cos α · r_h + sin α · z`.
//! In the camera frame `d_c(α) = cos α · a + sin α · b` with `a = Rᵀ r_h`,
//! `b = Rᵀ z` (R = world_from_camera). The 3-D point seen at the pixel lies on
//! the ray `P = λ (x, y, 1)`, `x = (u − c_x)/f_x`, `y = (v − c_y)/f_y`. Moving
//! along the stripe, `P + t d_c` projects to `u(t) = f_x (λx + t d_x)/(λ + t d_z) + c_x`
//! (likewise v), whose derivative at t = 0 is, up to the positive factor 1/λ,
//!
//! ```text
//! du = f_x (d_x − x d_z),   dv = f_y (d_y − y d_z).
//! ```
//!
//! This is the direction of the line through (u, v) and the vanishing point of
//! `d` (and, when `d_z = 0`, the direction of d's projection), independent of
//! the unknown depth λ. Both components are linear in (cos α, sin α):
//! `du = A₁ cos α + B₁ sin α`, `dv = A₂ cos α + B₂ sin α` with
//! `A₁ = f_x (a_x − x a_z)`, `B₁ = f_x (b_x − x b_z)`, `A₂ = f_y (a_y − y a_z)`,
//! `B₂ = f_y (b_y − y b_z)`. The measured angle θ gives the image direction
//! `m = (cos θ, −sin θ)` in (u, v); parallelism `du·m_v − dv·m_u = 0` reads
//! `cos α (A₁ m_v − A₂ m_u) + sin α (B₁ m_v − B₂ m_u) = 0`, so
//!
//! ```text
//! α = atan( −(A₁ m_v − A₂ m_u) / (B₁ m_v − B₂ m_u) ),
//! ```
//!
//! the unique solution mod π (the map from stripe directions in the plane
//! spanned by `r_h` and `z` to image directions at the pixel is projective,
//! hence one-to-one, unless that plane contains the camera centre: then both
//! coefficients vanish and the result is `None`). Closed form, no iteration.
//! The paper's `angle − roll` is the special case of a camera looking
//! horizontally at the image centre; lower in the image the camera looks down
//! more steeply, the stripe is foreshortened and `angle − roll` under-estimates
//! |α| (at the centre of a camera pitched down by p, `tan θ = cos p · tan α`).
//!
//! Bands of a known direction that are not perpendicular to the view (a
//! rover that heads across the wind-aligned sastrugi at an angle):
//! [`perspective_slope_known_stripe_rad`] replaces `r_h` by the bands'
//! horizontal direction, from their known azimuth and the measured heading.
//! Without it a heading error ψ alone reads, at the image centre, as an
//! image angle of `atan(tan ψ · sin p)`.
//!
//! Does not: know the terrain or the rover's position (only intrinsics, mount
//! and measured attitude, so ground truth cannot leak in), correct lens
//! distortion, or check that the pixel's ray hits the ground.

use glam::{DMat3, DVec3};

/// Pinhole camera with a known attitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraModel {
    /// Focal length along u, pixels.
    pub fx_px: f64,
    /// Focal length along v, pixels.
    pub fy_px: f64,
    /// Principal point u, pixels.
    pub cx_px: f64,
    /// Principal point v, pixels.
    pub cy_px: f64,
    /// Rotation from camera (x right, y down, z forward) to world (z up).
    /// Yaw is irrelevant (use 0).
    pub world_from_camera: DMat3,
}

impl CameraModel {
    /// Camera on a rover: the camera looks along the body x axis, pitched
    /// down by `mount_pitch_rad`; the body has REP 103 roll (positive = right
    /// side down) and pitch (positive = nose down), yaw 0.
    /// `world_from_camera = Ry(pitch)·Rx(roll)·Ry(mount_pitch)·C`, where `C`
    /// maps camera (right, down, forward) to body (−y, −z, x) and `Rx`, `Ry`
    /// are right-handed rotations about the body x (forward) and y (left) axes.
    pub fn from_attitude(
        fx_px: f64,
        fy_px: f64,
        cx_px: f64,
        cy_px: f64,
        mount_pitch_rad: f64,
        roll_rad: f64,
        pitch_rad: f64,
    ) -> CameraModel {
        let body_from_camera_axes = DMat3::from_cols(
            DVec3::new(0.0, -1.0, 0.0),
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::X,
        );
        let world_from_camera = DMat3::from_rotation_y(pitch_rad)
            * DMat3::from_rotation_x(roll_rad)
            * DMat3::from_rotation_y(mount_pitch_rad)
            * body_from_camera_axes;
        CameraModel {
            fx_px,
            fy_px,
            cx_px,
            cy_px,
            world_from_camera,
        }
    }

    /// Projects a camera-frame point to pixels; `None` behind the camera.
    pub fn project_camera_point(&self, p_camera: DVec3) -> Option<(f64, f64)> {
        (p_camera.z > 0.0).then(|| {
            (
                self.fx_px * p_camera.x / p_camera.z + self.cx_px,
                self.fy_px * p_camera.y / p_camera.z + self.cy_px,
            )
        })
    }

    /// The camera's horizontal right vector `r_h` in world coordinates (the
    /// camera right axis projected onto the horizontal plane, normalised);
    /// `None` if the right axis is vertical.
    pub fn horizontal_right(&self) -> Option<DVec3> {
        let r = self.world_from_camera * DVec3::X;
        DVec3::new(r.x, r.y, 0.0).try_normalize()
    }

    /// The camera's horizontal forward and right unit vectors `(f_h, r_h)`,
    /// world frame (`f_h = up × r_h`); `None` as for
    /// [`CameraModel::horizontal_right`].
    pub fn horizontal_axes(&self) -> Option<(DVec3, DVec3)> {
        let r_h = self.horizontal_right()?;
        Some((DVec3::Z.cross(r_h), r_h))
    }

    /// The horizontal world direction `s(ψ) = cos ψ · f_h − sin ψ · r_h` of
    /// bands at azimuth `ψ = azimuth_rad` from the horizontal forward,
    /// counter-clockwise seen from above.
    pub fn band_direction(&self, azimuth_rad: f64) -> Option<DVec3> {
        let (f_h, r_h) = self.horizontal_axes()?;
        Some(azimuth_rad.cos() * f_h - azimuth_rad.sin() * r_h)
    }
}

/// Parameters of [`perspective_slope_rad`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PerspectiveParams {
    /// Slopes with |α| above this are rejected (`None`), radians.
    pub max_abs_slope_rad: f64,
    /// Relative size below which the equation's coefficients count as zero
    /// (degenerate geometry: every slope gives the same image line).
    pub degenerate_tol: f64,
    /// With a known band direction: smallest |cos| of the angle between the
    /// bands and the camera's horizontal right vector for which an estimate
    /// is made (bands seen nearly end-on say nothing about the slope).
    pub min_abs_stripe_cross: f64,
    /// With a known band direction: largest |dα/dθ| (slope error per unit of
    /// image-angle error) for which an estimate is made. Near the bands'
    /// vanishing point a small angle error means a large slope error.
    pub max_angle_gain: f64,
    /// With a known band direction: largest angle from the image horizontal
    /// at which a band on level ground would appear at the pixel, radians.
    pub max_level_band_angle_rad: f64,
}

impl Default for PerspectiveParams {
    /// ±60° search range, degeneracy tolerance 1e-9; with known bands, at
    /// most 75° off the right vector, an angle gain of at most 3, and level
    /// bands within 45° of the image horizontal.
    fn default() -> Self {
        PerspectiveParams {
            max_abs_slope_rad: 60f64.to_radians(),
            degenerate_tol: 1e-9,
            min_abs_stripe_cross: 75f64.to_radians().cos(),
            max_angle_gain: 3.0,
            max_level_band_angle_rad: 45f64.to_radians(),
        }
    }
}

/// Terrain slope (radians, + = rises to the right along the camera's
/// horizontal right vector) from the image angle of a striation measured at
/// pixel (u, v), assuming the striation runs along that right vector (the
/// paper's premise: a rover driving across the bands); see the module doc for
/// the derivation.
pub fn perspective_slope_rad(
    cam: &CameraModel,
    u_px: f64,
    v_px: f64,
    image_angle_rad: f64,
    params: &PerspectiveParams,
) -> Option<f64> {
    let r_h = cam.horizontal_right()?;
    solve_slope_rad(
        cam,
        u_px,
        v_px,
        image_angle_rad,
        r_h,
        DVec3::Z,
        None,
        params,
    )
}

/// Like [`perspective_slope_rad`], for striations whose horizontal direction
/// is known: `stripe_azimuth_rad` is the bands' azimuth counter-clockwise from
/// the camera's forward direction projected horizontally, i.e. the known
/// world azimuth of the bands (e.g. the prevailing wind that shapes
/// sastrugi) minus the measured heading. Bands are undirected, so the
/// azimuth is taken mod π.
///
/// The terrain is modelled, as in the module doc, as a plane rising only
/// along the horizontal right vector `r_h` with slope α, so a band with
/// horizontal direction `s` runs along `s + tan α (r_h·s) z`, i.e.
/// `d(α) ∝ cos α · s + sin α · (r_h·s) z`: the same closed form with
/// `a = Rᵀ s`, `b = (r_h·s) Rᵀ z`. When the bands run nearly along the view
/// (|r_h·s| below [`PerspectiveParams::min_abs_stripe_cross`]) a band's image
/// line carries almost no information about α, and any forward slope β leaks
/// in as `tan β · tan ψ`; those estimates are `None`.
pub fn perspective_slope_known_stripe_rad(
    cam: &CameraModel,
    u_px: f64,
    v_px: f64,
    image_angle_rad: f64,
    stripe_azimuth_rad: f64,
    params: &PerspectiveParams,
) -> Option<f64> {
    perspective_slope_known_stripe_forward_rad(
        cam,
        u_px,
        v_px,
        image_angle_rad,
        stripe_azimuth_rad,
        0.0,
        params,
    )
}

/// [`perspective_slope_known_stripe_rad`] on a plane that also rises by
/// `forward_slope_rad` (radians, + = rising ahead) along the horizontal
/// forward vector `f_h`, instead of being level along it.
///
/// A band's image line fixes one combination of the two slopes: with
/// `z = tan α (r_h·x) + tan β (f_h·x)`, a band along `s` runs along
/// `s + (tan α (r_h·s) + tan β (f_h·s)) z`, i.e. `d(α) ∝ cos α · a + sin α · b`
/// with `a = Rᵀ(s + tan β (f_h·s) z)`, `b = (r_h·s) Rᵀ z`. The slope along
/// the view cannot be read from the bands (it changes the line only through
/// `f_h·s`, the same way α does through `r_h·s`), so it must be assumed: `β = 0`
/// is the level-ahead premise, under which a rise ahead leaks into α as
/// `tan β · (f_h·s)/(r_h·s)`. A rover can assume instead that the ground
/// ahead slopes along its heading as the ground under it does, i.e. pass its
/// measured pitch (nose up = rising ahead); the leak is then the CHANGE of
/// forward slope between the rover and the cell. For bands square to the
/// view (`f_h·s = 0`) β has no effect.
pub fn perspective_slope_known_stripe_forward_rad(
    cam: &CameraModel,
    u_px: f64,
    v_px: f64,
    image_angle_rad: f64,
    stripe_azimuth_rad: f64,
    forward_slope_rad: f64,
    params: &PerspectiveParams,
) -> Option<f64> {
    if !stripe_azimuth_rad.is_finite() || !forward_slope_rad.is_finite() {
        return None;
    }
    let (f_h, r_h) = cam.horizontal_axes()?;
    let s = cam.band_direction(stripe_azimuth_rad)?;
    let cross = r_h.dot(s);
    if cross.abs() < params.min_abs_stripe_cross {
        return None;
    }
    let a_world = s + (forward_slope_rad.tan() * f_h.dot(s)) * DVec3::Z;
    solve_slope_rad(
        cam,
        u_px,
        v_px,
        image_angle_rad,
        a_world,
        cross * DVec3::Z,
        Some(params.max_angle_gain),
        params,
    )
}

/// A band line read as the trace of bands along a known direction `s`:
/// the terrain's slope along `s` (see [`perspective_slope_along_stripe`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlongStripe {
    /// The slope γ along `s`, radians, + = rising along `s` (within the
    /// search range [`PerspectiveParams::max_abs_slope_rad`]).
    pub slope_rad: f64,
    /// False where the reading is unreliable although it exists: near the
    /// bands' vanishing point, or where an image-angle error is amplified
    /// more than [`PerspectiveParams::max_angle_gain`] (the checks of
    /// [`perspective_slope_known_stripe_rad`]).
    pub reliable: bool,
}

/// The slope γ of the terrain ALONG the bands' own horizontal direction `s`
/// (azimuth `stripe_azimuth_rad` from the horizontal forward, as in
/// [`perspective_slope_known_stripe_rad`]), which is what a band's image
/// line fixes on its own: a band on terrain with horizontal gradient `g`
/// runs along `s + (g·s) z`, so with `tan γ = g·s`,
/// `d(γ) ∝ cos γ · s + sin γ · z`, the closed form of the module doc with
/// `a = Rᵀ s`, `b = Rᵀ z`. No assumption about the slope across the bands
/// is made, so nothing leaks in; the slope across the view needs a second
/// constraint (a second band family, see [`crate::crossed`], or an assumed
/// slope ahead). `None` when the geometry is degenerate or |γ| exceeds the
/// search range; bands along the view are not refused as such (their lines
/// still tell `g·s`).
pub fn perspective_slope_along_stripe(
    cam: &CameraModel,
    u_px: f64,
    v_px: f64,
    image_angle_rad: f64,
    stripe_azimuth_rad: f64,
    params: &PerspectiveParams,
) -> Option<AlongStripe> {
    if !stripe_azimuth_rad.is_finite() {
        return None;
    }
    let s = cam.band_direction(stripe_azimuth_rad)?;
    let solve = |gain| solve_slope_rad(cam, u_px, v_px, image_angle_rad, s, DVec3::Z, gain, params);
    let slope_rad = solve(None)?;
    Some(AlongStripe {
        slope_rad,
        reliable: solve(Some(params.max_angle_gain)).is_some(),
    })
}

/// Solves `p cos α + q sin α = 0` for a band running along
/// `cos α · a_world + sin α · b_world` seen at (u, v) with the given angle.
/// With `max_gain`, also rejects pixels where an image-angle error is
/// amplified more than that: `|dα/dθ| = |p′q − pq′| / (p² + q²)`.
#[allow(clippy::too_many_arguments)]
fn solve_slope_rad(
    cam: &CameraModel,
    u_px: f64,
    v_px: f64,
    image_angle_rad: f64,
    a_world: DVec3,
    b_world: DVec3,
    max_gain: Option<f64>,
    params: &PerspectiveParams,
) -> Option<f64> {
    let finite = [
        u_px,
        v_px,
        image_angle_rad,
        cam.fx_px,
        cam.fy_px,
        cam.cx_px,
        cam.cy_px,
    ]
    .iter()
    .all(|x| x.is_finite());
    if !finite || cam.fx_px <= 0.0 || cam.fy_px <= 0.0 {
        return None;
    }
    let camera_from_world = cam.world_from_camera.transpose();
    let a = camera_from_world * a_world;
    let b = camera_from_world * b_world;
    let x = (u_px - cam.cx_px) / cam.fx_px;
    let y = (v_px - cam.cy_px) / cam.fy_px;
    let a1 = cam.fx_px * (a.x - x * a.z);
    let b1 = cam.fx_px * (b.x - x * b.z);
    let a2 = cam.fy_px * (a.y - y * a.z);
    let b2 = cam.fy_px * (b.y - y * b.z);
    let (mu, mv) = (image_angle_rad.cos(), -image_angle_rad.sin());
    let p = a1 * mv - a2 * mu; // coefficient of cos α
    let q = b1 * mv - b2 * mu; // coefficient of sin α
    let scale = (a1.abs() + a2.abs() + b1.abs() + b2.abs()).max(f64::MIN_POSITIVE);
    if p.abs().max(q.abs()) <= params.degenerate_tol * scale {
        return None;
    }
    if let Some(max_gain) = max_gain {
        // The band at α = 0 runs along (a1, a2) in the image; far from
        // horizontal means close to the bands' vanishing point, where the
        // band direction changes fast across a cell.
        if a2.abs() > params.max_level_band_angle_rad.tan() * a1.abs() {
            return None;
        }
        // d(mu)/dθ = mv, d(mv)/dθ = −mu.
        let dp = -a1 * mu - a2 * mv;
        let dq = -b1 * mu - b2 * mv;
        let gain = (dp * q - p * dq).abs() / (p * p + q * q);
        if gain.is_nan() || gain > max_gain {
            return None;
        }
    }
    // Solve p cos α + q sin α = 0 for α in (-π/2, π/2].
    let alpha = if q == 0.0 {
        std::f64::consts::FRAC_PI_2
    } else {
        (-p / q).atan()
    };
    (alpha.abs() <= params.max_abs_slope_rad).then_some(alpha)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::slope::paper_slope_rad;
    use std::f64::consts::{FRAC_PI_2, PI};

    const W: f64 = 640.0;
    const H: f64 = 480.0;

    fn wrap_half_pi(a: f64) -> f64 {
        let mut s = (a + FRAC_PI_2).rem_euclid(PI) - FRAC_PI_2;
        if s <= -FRAC_PI_2 {
            s += PI;
        }
        s
    }

    /// Image angle of the stripe of slope `alpha` through the terrain point
    /// seen at pixel (u, v) at depth `depth_m`, found by projecting two 3-D
    /// points of the stripe with the pinhole (no use of the closed form).
    fn synth_angle(cam: &CameraModel, u: f64, v: f64, depth_m: f64, alpha: f64) -> Option<f64> {
        let r_h = cam.horizontal_right()?;
        synth_angle_along(
            cam,
            u,
            v,
            depth_m,
            alpha.cos() * r_h + alpha.sin() * DVec3::Z,
        )
    }

    /// Image angle at pixel (u, v), in (−π/2, π/2], of a 3-D line along
    /// `d_world` through the point seen there at depth `depth_m`, by
    /// projecting two of its points (also used by [`crate::crossed`]'s
    /// tests).
    pub(crate) fn synth_angle_along(
        cam: &CameraModel,
        u: f64,
        v: f64,
        depth_m: f64,
        d_world: DVec3,
    ) -> Option<f64> {
        let camera_from_world = cam.world_from_camera.transpose();
        let ray = DVec3::new(
            (u - cam.cx_px) / cam.fx_px,
            (v - cam.cy_px) / cam.fy_px,
            1.0,
        );
        let p = ray * depth_m;
        let d = camera_from_world * d_world;
        let (u1, v1) = cam.project_camera_point(p - 0.3 * d)?;
        let (u2, v2) = cam.project_camera_point(p + 0.3 * d)?;
        Some(wrap_half_pi((-(v2 - v1)).atan2(u2 - u1)))
    }

    /// Level camera model pitched 20° down with focal length `f_px`, principal
    /// point at the frame centre.
    fn level_cam(f_px: f64) -> CameraModel {
        CameraModel::from_attitude(f_px, f_px, W / 2.0, H / 2.0, 20f64.to_radians(), 0.0, 0.0)
    }

    fn cams() -> Vec<CameraModel> {
        let mut out = Vec::new();
        for roll_deg in [-10.0, -5.0, 0.0, 3.0, 10.0] {
            for pitch_deg in [-10.0, -4.0, 0.0, 6.0, 10.0] {
                for (fx, fy) in [(500.0, 500.0), (420.0, 460.0)] {
                    out.push(CameraModel::from_attitude(
                        fx,
                        fy,
                        W / 2.0 + 3.5,
                        H / 2.0 - 2.0,
                        20f64.to_radians(),
                        f64::to_radians(roll_deg),
                        f64::to_radians(pitch_deg),
                    ));
                }
            }
        }
        out
    }

    #[test]
    fn recovers_the_synthesized_slope() {
        let params = PerspectiveParams::default();
        let mut n = 0;
        for cam in cams() {
            for alpha_deg in [-45.0, -30.0, -15.0, -4.0, 0.0, 2.0, 10.0, 25.0, 40.0, 55.0] {
                let alpha = f64::to_radians(alpha_deg);
                for &(u, v) in &[
                    (40.0, 300.0),
                    (320.0, 250.0),
                    (600.0, 470.0),
                    (100.0, 440.0),
                    (500.0, 200.0),
                    (320.0, 400.0),
                ] {
                    for depth in [3.0, 12.0, 40.0] {
                        let theta = synth_angle(&cam, u, v, depth, alpha).expect("in front");
                        let est =
                            perspective_slope_rad(&cam, u, v, theta, &params).expect("solves");
                        assert!(
                            (est - alpha).abs() < 1e-6,
                            "alpha {alpha_deg} at ({u},{v}) depth {depth}: got {}",
                            est.to_degrees()
                        );
                        // The measured angle may come in either half-turn.
                        let flipped =
                            perspective_slope_rad(&cam, u, v, theta - PI, &params).expect("solves");
                        assert!((flipped - alpha).abs() < 1e-6);
                        n += 1;
                    }
                }
            }
        }
        assert_eq!(n, 50 * 10 * 6 * 3);
    }

    #[test]
    fn recovers_the_slope_under_bands_of_known_direction() {
        // The exactness check needs the reliability limits out of the way.
        let params = PerspectiveParams {
            max_angle_gain: f64::INFINITY,
            max_level_band_angle_rad: 89.9f64.to_radians(),
            ..PerspectiveParams::default()
        };
        let mut n = 0;
        for cam in cams() {
            let r_h = cam.horizontal_right().expect("right");
            let f_h = DVec3::Z.cross(r_h);
            // Bands from across the view (90°) to 70° off it, both sides.
            for az_deg in [90.0f64, 60.0, 125.0, 30.0, 160.0, -45.0, 270.0] {
                let az = az_deg.to_radians();
                let s = az.cos() * f_h - az.sin() * r_h;
                let k = r_h.dot(s);
                for alpha_deg in [-30.0, -8.0, 0.0, 5.0, 20.0] {
                    let alpha = f64::to_radians(alpha_deg);
                    let d_world = alpha.cos() * s + alpha.sin() * k * DVec3::Z;
                    for &(u, v) in &[(40.0, 300.0), (320.0, 250.0), (600.0, 470.0)] {
                        let theta = synth_angle_along(&cam, u, v, 10.0, d_world).expect("front");
                        let est =
                            perspective_slope_known_stripe_rad(&cam, u, v, theta, az, &params)
                                .expect("solves");
                        assert!(
                            (est - alpha).abs() < 1e-6,
                            "az {az_deg} alpha {alpha_deg} at ({u},{v}): got {}",
                            est.to_degrees()
                        );
                        n += 1;
                    }
                }
            }
        }
        assert_eq!(n, 50 * 7 * 5 * 3);
    }

    #[test]
    fn a_known_forward_slope_is_recovered_and_a_wrong_one_leaks_as_tan_beta_tan_psi() {
        // Bands on a plane that rises by β along the horizontal forward
        // vector and by α along the right vector, synthesised by projecting
        // two of the band's 3-D points (not with the closed form).
        let params = PerspectiveParams::default();
        let (mut exact, mut leaks, mut square) = (0, 0, 0);
        for cam in cams() {
            let r_h = cam.horizontal_right().expect("right");
            let f_h = DVec3::Z.cross(r_h);
            for az_deg in [90.0f64, 60.0, 125.0, 40.0] {
                let az = az_deg.to_radians();
                let s = az.cos() * f_h - az.sin() * r_h;
                for beta_deg in [-15.0f64, -5.0, 8.0, 20.0] {
                    let beta = beta_deg.to_radians();
                    for alpha_deg in [-12.0f64, 0.0, 6.0] {
                        let alpha = alpha_deg.to_radians();
                        let rise = alpha.tan() * r_h.dot(s) + beta.tan() * f_h.dot(s);
                        let d_world = s + rise * DVec3::Z;
                        let (u, v) = (320.0, 330.0);
                        let Some(theta) = synth_angle_along(&cam, u, v, 8.0, d_world) else {
                            continue;
                        };
                        let with = perspective_slope_known_stripe_forward_rad(
                            &cam, u, v, theta, az, beta, &params,
                        );
                        let level =
                            perspective_slope_known_stripe_rad(&cam, u, v, theta, az, &params);
                        let (Some(with), Some(level)) = (with, level) else {
                            continue;
                        };
                        assert!(
                            (with - alpha).abs() < 1e-9,
                            "az {az_deg} beta {beta_deg} alpha {alpha_deg}: {}",
                            with.to_degrees()
                        );
                        exact += 1;
                        // The level-ahead premise reads the rise ahead as
                        // lateral slope: tan α' = tan α + tan β (f_h·s)/(r_h·s).
                        let want = (alpha.tan() + beta.tan() * f_h.dot(s) / r_h.dot(s)).atan();
                        assert!((level - want).abs() < 1e-9, "leak {}", level.to_degrees());
                        if (az_deg - 90.0).abs() < 1e-9 {
                            assert!((level - alpha).abs() < 1e-9, "square bands: no leak");
                            square += 1;
                        } else if (level - alpha).abs() > 1f64.to_radians() {
                            leaks += 1;
                        }
                    }
                }
            }
        }
        assert!(exact >= 100, "only {exact} cases solved");
        assert!(
            square >= 20 && leaks >= 40,
            "square {square}, leaks {leaks}"
        );
        // A forward slope that is not finite gives no estimate.
        let cam = cams()[0];
        assert_eq!(
            perspective_slope_known_stripe_forward_rad(
                &cam,
                320.0,
                330.0,
                0.1,
                1.0,
                f64::NAN,
                &params
            ),
            None
        );
    }

    #[test]
    fn known_bands_across_the_view_match_the_default_and_end_on_bands_are_rejected() {
        let params = PerspectiveParams::default();
        for cam in cams() {
            for theta_deg in [-20.0f64, 0.0, 7.0, 30.0] {
                let theta = theta_deg.to_radians();
                let a = perspective_slope_rad(&cam, 200.0, 350.0, theta, &params);
                let b = perspective_slope_known_stripe_rad(
                    &cam, 200.0, 350.0, theta, FRAC_PI_2, &params,
                );
                match (a, b) {
                    (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9),
                    (None, None) => {}
                    other => panic!("{other:?}"),
                }
                for az_deg in [0.0f64, 10.0, 180.0, -170.0] {
                    assert_eq!(
                        perspective_slope_known_stripe_rad(
                            &cam,
                            200.0,
                            350.0,
                            theta,
                            az_deg.to_radians(),
                            &params
                        ),
                        None,
                        "bands {az_deg} deg off the view are end-on"
                    );
                }
            }
            assert_eq!(
                perspective_slope_known_stripe_rad(&cam, 200.0, 350.0, 0.1, f64::NAN, &params),
                None
            );
        }
    }

    #[test]
    fn bands_near_their_vanishing_point_are_rejected() {
        // Camera pitched 20° down, bands 30° off the view: their vanishing
        // point is near the left edge of a 60° HFOV frame, so at the left
        // edge below the horizon a band on level ground is nearly vertical.
        let cam = level_cam(554.3);
        let params = PerspectiveParams::default();
        let az = 30f64.to_radians();
        let level = |u: f64, v: f64| {
            let r_h = cam.horizontal_right().expect("right");
            let s = az.cos() * DVec3::Z.cross(r_h) - az.sin() * r_h;
            synth_angle_along(&cam, u, v, 10.0, s).expect("front")
        };
        let near_vp = level(5.0, 210.0);
        assert!(
            near_vp.abs() > 60f64.to_radians(),
            "{}",
            near_vp.to_degrees()
        );
        assert_eq!(
            perspective_slope_known_stripe_rad(&cam, 5.0, 210.0, near_vp, az, &params),
            None
        );
        // Far from it, on the right, the same bands give a level estimate.
        let right = level(600.0, 300.0);
        let est = perspective_slope_known_stripe_rad(&cam, 600.0, 300.0, right, az, &params)
            .expect("solves");
        assert!(est.abs() < 1e-6, "{}", est.to_degrees());
    }

    #[test]
    fn level_camera_at_the_centre_matches_the_paper_formula() {
        // No pitch at all: at the principal point angle − roll is exact.
        for roll_deg in [-8.0, 0.0, 6.0] {
            let roll = f64::to_radians(roll_deg);
            let cam = CameraModel::from_attitude(500.0, 500.0, W / 2.0, H / 2.0, 0.0, roll, 0.0);
            let alpha = 12f64.to_radians();
            let theta = synth_angle(&cam, W / 2.0, H / 2.0, 10.0, alpha).expect("front");
            assert!(
                (paper_slope_rad(theta, roll) - alpha).abs() < 1e-9,
                "roll {roll_deg}"
            );
            let est =
                perspective_slope_rad(&cam, W / 2.0, H / 2.0, theta, &PerspectiveParams::default());
            assert!((est.expect("solves") - alpha).abs() < 1e-9);
        }
    }

    #[test]
    fn paper_formula_under_estimates_low_in_the_image() {
        let params = PerspectiveParams::default();
        for roll_deg in [0.0, 4.0] {
            let roll = f64::to_radians(roll_deg);
            let cam = CameraModel::from_attitude(
                500.0,
                500.0,
                W / 2.0,
                H / 2.0,
                20f64.to_radians(),
                roll,
                0.0,
            );
            for alpha_deg in [-20.0, 10.0, 20.0] {
                let alpha = f64::to_radians(alpha_deg);
                let mut last_abs = f64::INFINITY;
                for v in [250.0, 300.0, 350.0, 400.0, 450.0] {
                    let theta = synth_angle(&cam, W / 2.0, v, 8.0, alpha).expect("front");
                    let paper = paper_slope_rad(theta, roll);
                    assert!(
                        paper.abs() < alpha.abs() - 0.5f64.to_radians(),
                        "v {v}: paper {} vs {alpha_deg}",
                        paper.to_degrees()
                    );
                    assert!(
                        paper.abs() < last_abs,
                        "the under-estimate grows lower in the image"
                    );
                    last_abs = paper.abs();
                    let est =
                        perspective_slope_rad(&cam, W / 2.0, v, theta, &params).expect("solves");
                    assert!((est - alpha).abs() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn rejects_out_of_range_and_bad_input() {
        let cam = level_cam(500.0);
        let params = PerspectiveParams::default();
        let theta = synth_angle(&cam, 320.0, 400.0, 6.0, 70f64.to_radians()).expect("front");
        assert_eq!(
            perspective_slope_rad(&cam, 320.0, 400.0, theta, &params),
            None
        );
        let wide = PerspectiveParams {
            max_abs_slope_rad: 80f64.to_radians(),
            ..params
        };
        let est = perspective_slope_rad(&cam, 320.0, 400.0, theta, &wide).expect("in range");
        assert!((est - 70f64.to_radians()).abs() < 1e-6);
        assert_eq!(
            perspective_slope_rad(&cam, f64::NAN, 400.0, 0.0, &params),
            None
        );
        let bad = CameraModel { fx_px: 0.0, ..cam };
        assert_eq!(
            perspective_slope_rad(&bad, 320.0, 400.0, 0.0, &params),
            None
        );
        // Rolled 90° (right side down): the right axis is vertical.
        let vertical_right =
            CameraModel::from_attitude(500.0, 500.0, 320.0, 240.0, 0.0, FRAC_PI_2, 0.0);
        assert_eq!(
            perspective_slope_rad(&vertical_right, 320.0, 240.0, 0.0, &params),
            None
        );
    }
}
