//! `sim vision` on images larger than its working resolution: they are
//! reduced by an integer box filter, the JSON keeps the original image's
//! size and pixel coordinates, PNGs too large to decode whole are read row
//! by row, and files whose header promises more than they hold are errors
//! that name the file, with no panic and no huge allocation.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(args)
        .output()
        .expect("run sim")
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sim-large-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Gray stripes rising at `angle_deg` to the right, period `period_px`, with
/// a little deterministic texture so the mask keeps the ground.
fn stripes(w: u32, h: u32, angle_deg: f64, period_px: f64) -> image::GrayImage {
    let (s, c) = angle_deg.to_radians().sin_cos();
    image::GrayImage::from_fn(w, h, |x, y| {
        // Distance across the stripes (v grows downwards).
        let d = -(x as f64) * s - (y as f64) * c;
        let wave = (std::f64::consts::TAU * d / period_px).sin();
        let jitter = ((x.wrapping_mul(2_654_435_761) ^ y.wrapping_mul(40_503)) % 7) as f64;
        image::Luma([(190.0 + 40.0 * wave + jitter) as u8])
    })
}

fn vision_json(path: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "vision",
        "--json",
        "--mask",
        "paper",
        path.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = sim(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{}: {err}", path.display());
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

/// Checks the JSON of a reduced image: original size, the scale, cell
/// coordinates inside the original frame, angles near the stripes'.
fn check_reduced(j: &serde_json::Value, w: u32, h: u32, scale: u64, angle_deg: f64) -> usize {
    assert_eq!(j["width"], w, "{j}");
    assert_eq!(j["height"], h, "{j}");
    assert_eq!(j["working_scale"], scale, "{j}");
    let cells = j["cells"].as_array().expect("cells");
    assert!(cells.len() >= 20, "only {} cells", cells.len());
    let mut near = 0;
    for c in cells {
        let (u, v) = (c["u_px"].as_f64().unwrap(), c["v_px"].as_f64().unwrap());
        assert!(
            (0.0..w as f64).contains(&u) && (0.0..h as f64).contains(&v),
            "{c}"
        );
        if (c["angle_deg"].as_f64().unwrap() - angle_deg).abs() < 3.0 {
            near += 1;
        }
    }
    assert!(
        4 * near >= 3 * cells.len(),
        "{near} of {} cells within 3 deg of {angle_deg}",
        cells.len()
    );
    // The cells span the original frame, not only its top-left corner.
    let max_u = cells
        .iter()
        .map(|c| c["u_px"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(max_u > 0.75 * w as f64, "cells end at u = {max_u} of {w}");
    cells.len()
}

#[test]
fn images_above_the_cap_are_reduced_and_report_original_pixels() {
    let d = tmp("reduce");
    // 12 MP: decoded whole, then reduced by 2 under the default 4 MP.
    let p = d.join("big.png");
    stripes(4000, 3000, 12.0, 48.0).save(&p).unwrap();
    let j = vision_json(&p, &[]);
    let n = check_reduced(&j, 4000, 3000, 2, 12.0);
    // The same image at a cap it fits: the original pixels, the same lines.
    let full = vision_json(&p, &["--max-pixels", "20000000"]);
    assert_eq!(full["working_scale"], 1);
    let n_full = check_reduced(&full, 4000, 3000, 1, 12.0);
    eprintln!("12 MP: {n} cells at 1/2, {n_full} at full size");
}

#[test]
fn a_png_too_large_to_decode_whole_is_read_row_by_row() {
    let d = tmp("rows");
    // 9000 x 4500 = 40.5 MP, above the whole-decode limit of 40 MP.
    let p = d.join("huge.png");
    stripes(9000, 4500, -8.0, 96.0).save(&p).unwrap();
    let j = vision_json(&p, &[]);
    let n = check_reduced(&j, 9000, 4500, 4, -8.0);
    eprintln!("40.5 MP PNG: {n} cells at 1/4");

    // The same file cut short: an error naming it, after decoding started.
    let bytes = std::fs::read(&p).unwrap();
    let cut = d.join("cut.png");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = sim(&["vision", cut.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("cut.png") && err.contains("rows"), "{err}");
    assert!(o.stdout.is_empty(), "printed a result for a cut file");
}

/// CRC-32 (IEEE) of a PNG chunk's type and data.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 == 1 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

#[test]
fn headers_that_promise_more_than_the_file_holds_are_named_errors() {
    let d = tmp("headers");
    let small = d.join("small.png");
    stripes(64, 64, 0.0, 8.0).save(&small).unwrap();
    let mut png = std::fs::read(&small).unwrap();
    // IHDR data starts at byte 16: width, height (big-endian).
    png[16..20].copy_from_slice(&100_000u32.to_be_bytes());
    png[20..24].copy_from_slice(&100_000u32.to_be_bytes());
    let crc = crc32(&png[12..29]);
    png[29..33].copy_from_slice(&crc.to_be_bytes());
    let liar = d.join("liar.png");
    std::fs::write(&liar, &png).unwrap();

    let jpg_small = d.join("small.jpg");
    image::DynamicImage::ImageLuma8(stripes(64, 64, 0.0, 8.0))
        .save(&jpg_small)
        .unwrap();
    let mut jpg = std::fs::read(&jpg_small).unwrap();
    // The SOF0 segment: FF C0, length (2), precision (1), height, width.
    let sof = jpg
        .windows(2)
        .position(|w| w == [0xFF, 0xC0])
        .expect("SOF0");
    jpg[sof + 5..sof + 7].copy_from_slice(&60_000u16.to_be_bytes());
    jpg[sof + 7..sof + 9].copy_from_slice(&60_000u16.to_be_bytes());
    let liar_jpg = d.join("liar.jpg");
    std::fs::write(&liar_jpg, &jpg).unwrap();

    let cases: [(&Path, &[&str]); 2] = [
        (&liar, &["liar.png", "100000x100000"]),
        (&liar_jpg, &["liar.jpg", "60000x60000", "PNG"]),
    ];
    for (path, words) in cases {
        let o = sim(&["vision", path.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{}: {err}", path.display());
        for w in words {
            assert!(err.contains(w), "{}: `{w}` not in: {err}", path.display());
        }
    }
}

/// A panorama is not a magnified frame: `K` copies of one rendered course
/// frame (sky, ridge and snow) side by side keep about the share of pixels
/// the frame alone keeps. The filters are sized by twice the height of an
/// image wider than 2:1, not by its width (sized by the width, the
/// texture cue's blocks and the band-pass grew with the copies, and the
/// mask kept 98 % at three copies and all of it, sky included, from four,
/// against 85 % for one frame).
#[test]
fn frames_side_by_side_keep_what_one_frame_keeps() {
    let world = sim::render::fixtures::course_world().expect("course");
    let cam = sim::render::fixtures::course_entrance_camera(&Default::default());
    let frame = sim::render::render(&world, &cam, &Default::default(), 1).gray;
    let kept = |img: &image::GrayImage| {
        let p = vision::EstimatorParams::for_size(img.width(), img.height());
        vision::estimate(img, &p).mask_fraction
    };
    let one = kept(&frame);
    assert!((0.3..0.9).contains(&one), "one frame keeps {one:.3}");
    for k in [2u32, 3, 4, 8] {
        let (w, h) = frame.dimensions();
        let tiled = image::GrayImage::from_fn(w * k, h, |x, y| *frame.get_pixel(x % w, y));
        let f = kept(&tiled);
        println!("{k} frames side by side: {f:.3} kept (one frame: {one:.3})");
        assert!(
            (f - one).abs() <= 0.08,
            "{k} frames side by side keep {f:.3} of the pixels, one frame {one:.3}"
        );
    }
}
