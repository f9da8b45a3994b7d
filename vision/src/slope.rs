//! Image line angle to terrain slope, paper mode (Sec. IV / VI): the slope is
//! the image angle minus the camera roll.
//!
//! Input: image line angle (radians, counter-clockwise from the image
//! horizontal, positive rising to the right) and the measured roll (radians,
//! REP 103: positive = right side down, see ARCHITECTURE.md). Rolling the
//! camera right side down by r turns a level world line in the image by +r,
//! so the terrain slope (positive rising to the right of the view) is
//! `image_angle - roll`. Output wrapped into (-π/2, π/2].
//!
//! Does not: correct perspective (a tilted stripe seen obliquely appears
//! flatter; that is the perspective estimator's job).

use std::f64::consts::{FRAC_PI_2, PI};

/// Paper-mode slope: image angle minus roll, wrapped into (-π/2, π/2].
pub fn paper_slope_rad(image_angle_rad: f64, roll_rad: f64) -> f64 {
    let mut s = image_angle_rad - roll_rad;
    if !s.is_finite() {
        return s;
    }
    s = (s + FRAC_PI_2).rem_euclid(PI) - FRAC_PI_2;
    if s <= -FRAC_PI_2 {
        s += PI;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subtracts_roll_and_wraps() {
        let d = f64::to_radians;
        assert!((paper_slope_rad(d(10.0), d(4.0)) - d(6.0)).abs() < 1e-12);
        assert!((paper_slope_rad(d(-10.0), d(-15.0)) - d(5.0)).abs() < 1e-12);
        assert!((paper_slope_rad(d(80.0), d(-20.0)) - d(-80.0)).abs() < 1e-12);
        assert!((paper_slope_rad(d(-90.0) + 1e-9, d(10.0)) - (d(80.0) + 1e-9)).abs() < 1e-9);
        assert!((paper_slope_rad(FRAC_PI_2, 0.0) - FRAC_PI_2).abs() < 1e-12);
    }
}
