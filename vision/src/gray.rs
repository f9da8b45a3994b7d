//! Stage 1: grayscale conversion.
//!
//! Input: any decoded image (`image::DynamicImage`, gray or colour, 8 or 16
//! bit). Output: 8-bit luma (`image::GrayImage`, same size), using the `image`
//! crate's Rec. 709 luma weights; alpha is ignored. Does not normalise
//! contrast: the later stages are contrast-adaptive.

use image::{DynamicImage, GrayImage};

/// Converts any image to 8-bit grayscale (a copy if it already is one).
pub fn to_gray(img: &DynamicImage) -> GrayImage {
    match img {
        DynamicImage::ImageLuma8(g) => g.clone(),
        other => other.to_luma8(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_and_gray_agree_on_gray_pixels() {
        let rgb = image::RgbImage::from_pixel(3, 2, image::Rgb([90, 90, 90]));
        let g = to_gray(&DynamicImage::ImageRgb8(rgb));
        assert_eq!(g.dimensions(), (3, 2));
        assert!(g.pixels().all(|p| p.0[0] == 90));
        let white_red = image::RgbImage::from_fn(2, 1, |x, _| {
            if x == 0 {
                image::Rgb([255, 255, 255])
            } else {
                image::Rgb([255, 0, 0])
            }
        });
        let g = to_gray(&DynamicImage::ImageRgb8(white_red));
        assert!(g.get_pixel(0, 0).0[0] > g.get_pixel(1, 0).0[0]);
    }
}
