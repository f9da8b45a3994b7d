//! `sim bench SCENARIO`: per-frame and per-step timings (medians), the
//! renderer against its parry peer, and the control step's breakdown.

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::json;

use crate::closed_loop::{self};
use crate::render;
use crate::scenario::load;

fn median_ms(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut v: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

pub(super) fn cmd_bench(scenario: &Path, as_json: bool, reps: usize) -> Result<ExitCode> {
    let (sc, world) = load(scenario)?;
    let state = crate::model::rover::place(
        &world,
        &sc.rover,
        glam::DVec2::new(sc.start.x_m, sc.start.y_m),
        sc.start.heading_rad,
        0.0,
    )
    .context("start pose is off the world")?;
    let camera = crate::model::camera::Camera::from_rover_pose(
        &sc.camera,
        state.position_in_world,
        state.heading_rad,
        state.roll_rad,
        state.pitch_rad,
    );
    let params = render::RenderParams::from_camera(&sc.camera);
    let render_ms = median_ms(reps, || {
        std::hint::black_box(render::render(&world, &camera, &params, 1));
    });
    let hf = render::parry_heightfield(&world);
    let parry_render_ms = median_ms(reps.min(5), || {
        std::hint::black_box(render::render_parry(&world, &hf, &camera, &params));
    });
    let frame = render::render(&world, &camera, &params, 1);
    let vparams = closed_loop::estimator_params(&sc);
    let vision_ms = median_ms(reps, || {
        std::hint::black_box(vision::estimate(&frame.gray, &vparams));
    });
    // A whole run of 20 s simulated time, no observers: the loop cost.
    let mut short = sc.clone();
    short.duration_s = 20.0_f64.min(sc.duration_s);
    let t = Instant::now();
    let (res, times) = closed_loop::simulate_timed(&short, &world, &mut closed_loop::NoObserver)?;
    let wall_s = t.elapsed().as_secs_f64();
    if res.frames == 0 {
        anyhow::bail!(
            "{}: the closed loop ended ({}) before its first frame, so there is no control step to time",
            sc.path.display(),
            res.outcome.as_str()
        );
    }
    let per_frame_ms = 1e3 / res.frames as f64;
    let loop_ms = wall_s * per_frame_ms;
    let real_time_factor = res.sim_time_s / wall_s;
    // One control step, part by part (each measured on its own; the parts
    // should add up to `loop_ms`, and `unaccounted` says how far they miss).
    let parts = [
        ("setup", times.setup_s),
        ("render", times.render_s),
        ("vision", times.vision_s),
        ("slopes", times.slopes_s),
        ("ground_truth", times.truth_s),
        ("controller", times.controller_s),
        ("rover", times.rover_s),
        ("bookkeeping", times.bookkeeping_s),
    ];
    let mut breakdown = serde_json::Map::new();
    for (name, s) in parts {
        breakdown.insert(name.into(), json!(s * per_frame_ms));
    }
    let named_s: f64 = parts.iter().map(|(_, s)| s).sum();
    breakdown.insert(
        "unaccounted".into(),
        json!((wall_s - named_s) * per_frame_ms),
    );
    let v = json!({
        "scenario": sc.name,
        "threads": rayon::current_num_threads(),
        "width_px": sc.camera.width_px,
        "height_px": sc.camera.height_px,
        "render_ms": render_ms,
        "parry_render_ms": parry_render_ms,
        "render_speedup_vs_parry": parry_render_ms / render_ms,
        "vision_ms": vision_ms,
        "loop_ms": loop_ms,
        "loop_frames": res.frames,
        "step_breakdown_ms": breakdown,
        "real_time_factor": real_time_factor,
    });
    if as_json {
        outln!("{v}")?;
    } else {
        outln!("{}", serde_json::to_string_pretty(&v)?)?;
    }
    Ok(ExitCode::SUCCESS)
}
