//! Developer tool: runs the pipeline on two synthetic frames (the bench frame
//! and one with grey clouds; or on PNG/JPEG files given as arguments) and writes the Fig. 2 panels to a directory.
//!
//! `cargo run -p vision --release --example stages -- OUT_DIR [IMAGE...]`.
//! Writes `<name>_{hist,mask,bandpass,edges,overlay}.png` and prints the
//! estimate. Not part of the library (the library does no file IO).

use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().ok_or("usage: stages OUT_DIR [IMAGE...]")?);
    std::fs::create_dir_all(&out)?;
    let files: Vec<String> = args.collect();
    let mut inputs: Vec<(String, image::DynamicImage)> = Vec::new();
    if files.is_empty() {
        inputs.push((
            "synth".into(),
            image::DynamicImage::ImageLuma8(vision::bench_frame()),
        ));
        let clouds = vision::synth::SynthParams {
            sky_frac: 0.35,
            cloud_contrast: 35.0,
            ..Default::default()
        };
        inputs.push((
            "synth_clouds".into(),
            image::DynamicImage::ImageLuma8(vision::synth::striated(&clouds).image),
        ));
    }
    for f in files {
        let name = PathBuf::from(&f)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        inputs.push((name, image::open(&f)?));
    }
    for (name, img) in inputs {
        let gray = vision::to_gray(&img);
        let params = vision::EstimatorParams::for_size(gray.width(), gray.height());
        let (est, st) = vision::estimate_with_stages(&gray, &params);
        vision::draw_histogram(&st.histogram, est.mask_thresholds, 512, 200)
            .save(out.join(format!("{name}_hist.png")))?;
        st.mask.save(out.join(format!("{name}_mask.png")))?;
        st.bandpass.save(out.join(format!("{name}_bandpass.png")))?;
        st.edges.save(out.join(format!("{name}_edges.png")))?;
        let mut rgb = img.to_rgb8();
        vision::draw_overlay(&mut rgb, &est, None, &params);
        rgb.save(out.join(format!("{name}_overlay.png")))?;
        println!(
            "{name}: {}x{} thresholds {:?}, {} cells",
            est.width,
            est.height,
            est.mask_thresholds,
            est.cells.len()
        );
        for c in &est.cells {
            println!(
                "  r{} c{} angle {:7.2} deg conf {:.2} inliers {:4} at ({:.1}, {:.1})",
                c.row,
                c.col,
                c.angle_rad.to_degrees(),
                c.confidence,
                c.inliers,
                c.u_px,
                c.v_px
            );
        }
    }
    Ok(())
}
