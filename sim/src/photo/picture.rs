//! Reading photographs for `sim vision`: decoding with the checks for bad
//! files, and a capped working resolution so that memory stays bounded for
//! any image.
//!
//! Input: a PNG or JPEG file and the most pixels the pipeline may work on
//! (`max_pixels`). Output: a [`Picture`]: the image at its working
//! resolution and the integer factor `scale` by which it was reduced (1 when
//! the image fits). Images above the cap are reduced by the smallest integer
//! factor k that brings them under it, with a k×k box (area) filter: working
//! pixel (i, j) is the mean of original pixels [k·i, k·i + k) × [k·j, k·j + k).
//! With the project's pixel convention (pixel i covers [i, i + 1)), a
//! working-resolution coordinate x is the original coordinate k·x
//! ([`Picture::to_original_px`]).
//! The last `width mod k` columns and `height mod k` rows are not used.
//!
//! Memory: images up to [`MAX_DECODE_PIXELS`] are decoded whole (at most a
//! few hundred MiB for 16-bit RGBA), then reduced. Larger PNGs are decoded
//! one row at a time into the reduction, so only one row and the working
//! image are ever held; larger JPEGs, and interlaced PNGs that large, are
//! refused with an error naming the file and its size.
//!
//! Bad files: a file that cannot be read or decoded, a JPEG cut off before
//! its end-of-image marker (the decoder would fill the missing part with
//! grey and report no error), a sequential JPEG whose scan data holds fewer
//! blocks than its header promises or breaks its Huffman code
//! ([`super::jpeg_scan`]; a cut file closed with a new end-of-image marker,
//! a raised height), a PNG whose rows or checksums run short, and an
//! image of zero pixels are all errors that name the file. An image decoded
//! whole is turned upright by its EXIF orientation tag (a camera held on
//! its side); the coordinates then refer to the upright image. PNGs decoded
//! row by row (above [`MAX_DECODE_PIXELS`]) are taken as stored. Nothing here
//! draws or estimates.

use std::io::{BufReader, Read as _};
use std::path::Path;

use anyhow::{bail, Context, Result};
use image::ImageDecoder as _;

/// Default for `sim vision --max-pixels`: about 4 megapixels.
pub const DEFAULT_MAX_PIXELS: u64 = 4_000_000;

/// Largest `sim vision --max-pixels`: working planes of about 4 GB.
pub const MAX_MAX_PIXELS: u64 = 64_000_000;

/// Largest image decoded whole before it is reduced, pixels.
pub const MAX_DECODE_PIXELS: u64 = 40_000_000;

/// Largest file read into memory to be decoded whole, bytes.
const MAX_WHOLE_FILE_BYTES: u64 = 512 << 20;

/// An image at its working resolution.
#[derive(Clone, Debug)]
pub struct Picture {
    /// The pixels the pipeline works on.
    pub image: image::DynamicImage,
    /// Original width, pixels (of the image turned upright).
    pub width_px: u32,
    /// Original height, pixels (of the image turned upright).
    pub height_px: u32,
    /// Reduction factor k (1: the original pixels).
    pub scale: u32,
}

impl Picture {
    /// A working-resolution coordinate (pixel i covering [i, i + 1)) in
    /// original pixels.
    pub fn to_original_px(&self, working_px: f64) -> f64 {
        f64::from(self.scale) * working_px
    }
}

/// The smallest integer factor k with ⌊w/k⌋·⌊h/k⌋ ≤ `max_pixels`.
pub fn reduction_factor(width_px: u32, height_px: u32, max_pixels: u64) -> u32 {
    let (w, h) = (u64::from(width_px), u64::from(height_px));
    if w * h <= max_pixels {
        return 1;
    }
    // ⌊w/k⌋·⌊h/k⌋ never grows with k: bisect for the first k that fits
    // (k = max(w, h) always does: at most one pixel).
    let fits = |k: u64| (w / k) * (h / k) <= max_pixels;
    let (mut lo, mut hi) = (1u64, w.max(h));
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if fits(mid) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    lo as u32
}

/// Reads `path` and brings it under `max_pixels` (see the module doc).
pub fn read(path: &Path, max_pixels: u64) -> Result<Picture> {
    let shown = path.display();
    let reader = image::ImageReader::open(path)
        .with_context(|| format!("{shown}: cannot open"))?
        .with_guessed_format()
        .with_context(|| format!("{shown}: cannot read"))?;
    let format = reader.format();
    let (w, h) = reader
        .into_dimensions()
        .with_context(|| format!("{shown}: not a readable PNG or JPEG image"))?;
    if w == 0 || h == 0 {
        bail!("{shown}: the image is empty (0 pixels)");
    }
    let k = reduction_factor(w, h, max_pixels);
    if w / k == 0 || h / k == 0 {
        bail!(
            "{shown}: {w}x{h} pixels cannot be brought under --max-pixels {max_pixels} \
             without losing a whole dimension"
        );
    }
    let pixels = u64::from(w) * u64::from(h);
    let (mut w, mut h) = (w, h);
    let image = if pixels <= MAX_DECODE_PIXELS {
        let img = decode_whole(path, format)?;
        // Upright: a quarter turn swaps the sides.
        (w, h) = (img.width(), img.height());
        if k == 1 {
            img
        } else {
            let rgb = img.to_rgb8();
            drop(img);
            let mut red = BoxReducer::new(w, h, k);
            for row in rgb.rows() {
                red.push_rgb_row(row.flat_map(|p| p.0));
            }
            image::DynamicImage::ImageRgb8(red.finish())
        }
    } else if format == Some(image::ImageFormat::Png) {
        image::DynamicImage::ImageRgb8(reduce_png_by_rows(path, w, h, k)?)
    } else {
        bail!(
            "{shown}: {w}x{h} pixels ({:.0} megapixels) is more than `sim vision` decodes \
             whole ({} megapixels), and only PNG files are read row by row; \
             scale the image down first",
            pixels as f64 / 1e6,
            MAX_DECODE_PIXELS / 1_000_000
        );
    };
    Ok(Picture {
        image,
        width_px: w,
        height_px: h,
        scale: k,
    })
}

/// Decodes a file of at most [`MAX_DECODE_PIXELS`] whole.
fn decode_whole(path: &Path, format: Option<image::ImageFormat>) -> Result<image::DynamicImage> {
    let shown = path.display();
    let mut f = std::fs::File::open(path).with_context(|| format!("{shown}: cannot open"))?;
    let len = f
        .metadata()
        .with_context(|| format!("{shown}: cannot open"))?
        .len();
    if len > MAX_WHOLE_FILE_BYTES {
        bail!(
            "{shown}: {len} bytes is more than an image of at most {} megapixels needs \
             (limit {MAX_WHOLE_FILE_BYTES} bytes)",
            MAX_DECODE_PIXELS / 1_000_000
        );
    }
    let mut bytes = Vec::with_capacity(len as usize);
    f.read_to_end(&mut bytes)
        .with_context(|| format!("{shown}: cannot read"))?;
    if format == Some(image::ImageFormat::Jpeg) {
        if !jpeg_is_complete(&bytes) {
            bail!("{shown}: truncated JPEG (no end-of-image marker after the last scan)");
        }
        super::jpeg_scan::check(&bytes)
            .map_err(|e| anyhow::anyhow!("{shown}: truncated or corrupt JPEG: {e}"))?;
    }
    let mut reader = image::ImageReader::new(std::io::Cursor::new(&bytes))
        .with_guessed_format()
        .with_context(|| format!("{shown}: cannot read"))?;
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(1 << 30);
    reader.limits(limits);
    let bad = || format!("{shown}: not a readable PNG or JPEG image");
    let mut decoder = reader.into_decoder().with_context(bad)?;
    // A camera that was held on its side says so in the EXIF orientation
    // tag; the estimator needs the scene upright (the horizon across).
    let orientation = decoder.orientation().with_context(bad)?;
    let mut img = image::DynamicImage::from_decoder(decoder).with_context(bad)?;
    img.apply_orientation(orientation);
    Ok(img)
}

/// Whether a JPEG stream has an end-of-image marker (FF D9) after its last
/// start-of-scan marker (FF DA). Inside entropy-coded data an FF byte is
/// always followed by 00 or a restart marker, so FF D9 there is the real end.
pub fn jpeg_is_complete(bytes: &[u8]) -> bool {
    let last_sos = bytes.windows(2).rposition(|w| w == [0xFF, 0xDA]);
    let Some(sos) = last_sos else {
        return false;
    };
    bytes[sos..].windows(2).any(|w| w == [0xFF, 0xD9])
}

/// Decodes a PNG one row at a time into a k×k box reduction. Every row is
/// decoded, used or not, so a corrupt tail is still an error.
fn reduce_png_by_rows(path: &Path, w: u32, h: u32, k: u32) -> Result<image::RgbImage> {
    let shown = path.display();
    let f = std::fs::File::open(path).with_context(|| format!("{shown}: cannot open"))?;
    let mut dec =
        png::Decoder::new_with_limits(BufReader::new(f), png::Limits { bytes: 256 << 20 });
    dec.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = dec
        .read_info()
        .with_context(|| format!("{shown}: {w}x{h} PNG: not readable"))?;
    if reader.info().interlaced {
        bail!(
            "{shown}: an interlaced PNG of {w}x{h} pixels is more than `sim vision` decodes \
             whole ({} megapixels); save it without interlacing or scale it down first",
            MAX_DECODE_PIXELS / 1_000_000
        );
    }
    let (colour, _) = reader.output_color_type();
    let channels = colour.samples();
    let mut red = BoxReducer::new(w, h, k);
    let mut rows = 0u32;
    while let Some(row) = reader
        .next_row()
        .with_context(|| format!("{shown}: {w}x{h} PNG: corrupt data after {rows} of {h} rows"))?
    {
        let data = row.data();
        match channels {
            1 | 2 => red.push_rgb_row(data.chunks_exact(channels).flat_map(|p| [p[0], p[0], p[0]])),
            _ => red.push_rgb_row(data.chunks_exact(channels).flat_map(|p| [p[0], p[1], p[2]])),
        }
        rows += 1;
    }
    if rows != h {
        bail!("{shown}: {w}x{h} PNG: the data ends after {rows} of {h} rows");
    }
    reader
        .finish()
        .with_context(|| format!("{shown}: {w}x{h} PNG: corrupt data after the last row"))?;
    Ok(red.finish())
}

/// A k×k box reduction fed one RGB row at a time.
struct BoxReducer {
    k: u32,
    out_w: u32,
    out_h: u32,
    /// Sums of the block row being filled, three channels per output pixel.
    sums: Vec<u32>,
    /// Input rows seen.
    rows_in: u32,
    out: Vec<u8>,
}

impl BoxReducer {
    fn new(w: u32, h: u32, k: u32) -> Self {
        let (out_w, out_h) = (w / k, h / k);
        Self {
            k,
            out_w,
            out_h,
            sums: vec![0; 3 * out_w as usize],
            rows_in: 0,
            out: Vec::with_capacity(3 * out_w as usize * out_h as usize),
        }
    }

    /// One input row as R, G, B bytes, left to right.
    fn push_rgb_row(&mut self, rgb: impl Iterator<Item = u8>) {
        let block_row = self.rows_in / self.k;
        self.rows_in += 1;
        if block_row >= self.out_h {
            return;
        }
        let used = 3 * (self.out_w * self.k) as usize;
        let k = self.k as usize;
        for (i, v) in rgb.take(used).enumerate() {
            let (px, c) = (i / 3, i % 3);
            self.sums[3 * (px / k) + c] += u32::from(v);
        }
        if self.rows_in.is_multiple_of(self.k) {
            let n = self.k * self.k;
            for s in &mut self.sums {
                self.out.push(((*s + n / 2) / n) as u8);
                *s = 0;
            }
        }
    }

    fn finish(self) -> image::RgbImage {
        image::RgbImage::from_raw(self.out_w, self.out_h, self.out)
            .expect("the reducer emits out_h rows of out_w pixels")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduction_factor_is_the_smallest_that_fits() {
        let mut checked = 0;
        for (w, h) in [
            (640u32, 480u32),
            (4000, 3000),
            (20000, 20000),
            (1, 100_000),
            (7, 3),
        ] {
            for max in [1u64, 100, 300_000, 4_000_000] {
                let k = reduction_factor(w, h, max);
                let fits = |k: u32| u64::from(w / k) * u64::from(h / k) <= max;
                assert!(fits(k), "{w}x{h} max {max}: k {k}");
                assert!(
                    k == 1 || !fits(k - 1),
                    "{w}x{h} max {max}: k {k} not smallest"
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 20);
    }

    #[test]
    fn box_reduction_averages_blocks_and_drops_the_remainder() {
        // 5x4 pixels, k = 2: two 2x2 output pixels; column 4 is unused.
        let w = 5u32;
        let rows: Vec<Vec<u8>> = (0..4u8)
            .map(|y| (0..w as u8).flat_map(|x| [10 * x + y, 0, 255]).collect())
            .collect();
        let mut r = BoxReducer::new(w, 4, 2);
        for row in &rows {
            r.push_rgb_row(row.iter().copied());
        }
        let out = r.finish();
        assert_eq!(out.dimensions(), (2, 2));
        // Block (0, 0): values 0, 10, 1, 11 → mean 5.5 → rounds to 6.
        assert_eq!(out.get_pixel(0, 0).0, [6, 0, 255]);
        // Block (1, 1): 22, 32, 23, 33 → 27.5 → 28.
        assert_eq!(out.get_pixel(1, 1).0, [28, 0, 255]);
        let p = Picture {
            image: image::DynamicImage::ImageRgb8(out),
            width_px: 5,
            height_px: 4,
            scale: 2,
        };
        // The centre of working pixel 0 is the centre of original block [0, 2).
        assert_eq!(p.to_original_px(0.5), 1.0);
        assert_eq!(p.to_original_px(1.5), 3.0);
    }
}
