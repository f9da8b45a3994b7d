//! The command line: `sim run`, `sim trials`, `sim render`, `sim vision`,
//! `sim fuzzy`, `sim study` and `sim bench` (the interfaces in README.md).
//!
//! Each subcommand parses its arguments with clap, calls library code and
//! reports errors with the file, key or line at fault. Progress bars appear
//! only when stderr is a terminal. Nothing here changes simulation results.

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use rayon::prelude::*;
use serde_json::json;

use crate::config::{load, load_with, Override, Scenario};
use crate::photo::{estimate_file, in_original_px, vision_json, FileEstimate, VisionOpts};
use crate::record::Sinks;
use crate::report::run_into;
use crate::run::{self, RunResult};
use crate::{output, render};

/// Single-camera terrain-slope estimation and fuzzy navigation, simulated.
#[derive(Parser)]
#[command(name = "sim", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scenario; writes path.csv, estimates.csv, summary.json,
    /// map.png, scatter.png and recording.rrd into DIR.
    Run(RunArgs),
    /// Run scenarios/trial1..6.toml in parallel, draw all paths on one map
    /// (Fig. 4a) and print a table of outcomes.
    Trials {
        /// Output directory (default runs/trials).
        dir: Option<PathBuf>,
        /// Folder holding trial1.toml ... trial6.toml.
        #[arg(long, default_value = "scenarios")]
        scenarios: PathBuf,
        /// Skip the Rerun recordings.
        #[arg(long)]
        no_rrd: bool,
        /// Override a scenario key in all six trials (repeatable): a dotted
        /// key and a TOML value, e.g. `--set vision.estimator=truth`.
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
        set: Vec<Override>,
        /// Run the six trials under every estimator (truth, paper,
        /// perspective, bands; no recordings) and write DIR/matrix.md,
        /// DIR/matrix.csv (one row per trial and behaviour, one column per
        /// estimator) and DIR/map_<estimator>.png.
        #[arg(long)]
        matrix: bool,
    },
    /// Render the rover camera frame at the scenario's start pose (or the
    /// pose given) to a PNG.
    Render {
        /// Scenario file.
        scenario: PathBuf,
        /// Output PNG.
        #[arg(short = 'o', long = "out")]
        out: PathBuf,
        /// East coordinate, metres (default: the scenario start).
        #[arg(long = "x-m")]
        x_m: Option<f64>,
        /// North coordinate, metres.
        #[arg(long = "y-m")]
        y_m: Option<f64>,
        /// Heading, degrees counter-clockwise from east.
        #[arg(long = "heading-deg", allow_hyphen_values = true)]
        heading_deg: Option<f64>,
        /// Colour picture instead of the gray frame vision sees.
        #[arg(long)]
        rgb: bool,
    },
    /// Run the slope estimator on image files (PNG, JPEG).
    Vision {
        /// Image files.
        #[arg(required = true)]
        images: Vec<PathBuf>,
        /// One JSON object per image per line on stdout.
        #[arg(long)]
        json: bool,
        /// Draw the estimates over the image (one image: this file; several:
        /// FILE gets the image's stem appended). Missing folders are created.
        #[arg(long)]
        overlay: Option<PathBuf>,
        /// Write the Fig. 2 panels (histogram, mask, band-pass, edges,
        /// overlay) and, with `--mask auto`, the mask cues into this
        /// directory (created if missing; one subfolder per image when
        /// several are given).
        #[arg(long)]
        stages: Option<PathBuf>,
        /// Region mask: `auto` (colour, texture, connectivity to the bottom
        /// of the frame) or `paper` (the paper's histogram peak).
        #[arg(long, default_value = "auto", value_parser = ["auto", "paper"])]
        mask: String,
        /// Cells below this confidence (0..1) have no estimate (default 0.3).
        #[arg(long)]
        min_confidence: Option<f64>,
        /// Estimation grid, ROWSxCOLS (default 8x8).
        #[arg(long, default_value = "8x8")]
        grid: String,
        /// Largest working resolution, pixels: larger images are reduced by
        /// the smallest integer factor that fits, with a box filter (cell
        /// coordinates in the output stay in the original image's pixels;
        /// overlays and stage panels are drawn at the working resolution).
        #[arg(long, default_value_t = crate::picture::DEFAULT_MAX_PIXELS,
              value_parser = clap::value_parser!(u64).range(4096..))]
        max_pixels: u64,
    },
    /// Evaluate or export the fuzzy controller.
    Fuzzy {
        /// Twelve comma-separated slopes in degrees (far row first, left to
        /// right), or `-` to read one row per line from stdin (successive
        /// frames: a row on which no rule fires holds the previous output).
        /// An empty field or `nan` is a missing input.
        #[arg(long, allow_hyphen_values = true)]
        inputs: Option<String>,
        /// Print the controller in this language (`fll`).
        #[arg(long)]
        export: Option<String>,
    },
    /// The accuracy study of the paper, perspective, known-bands and vanishing estimators, and the heading study: text and plots.
    Study {
        /// Output directory (default runs/study).
        dir: Option<PathBuf>,
        /// Base scenario (default scenarios/traverse.toml).
        #[arg(long, default_value = "scenarios/traverse.toml")]
        scenario: PathBuf,
        /// Winding drive of the heading study (default scenarios/winding.toml).
        #[arg(long, default_value = "scenarios/winding.toml")]
        winding: PathBuf,
    },
    /// Run a campaign (grid and random sweeps over scenario keys, sharded,
    /// resumable), or merge one: `sim sweep SPEC.toml`, `sim sweep merge DIR`.
    Sweep(crate::sweep::SweepArgs),
    /// Per-frame and per-step timings (medians), as JSON with --json.
    Bench {
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Scenario to time (default scenarios/trial1.toml).
        #[arg(long, default_value = "scenarios/trial1.toml")]
        scenario: PathBuf,
        /// Repetitions per timing.
        #[arg(long, default_value_t = 15)]
        reps: usize,
    },
}

#[derive(clap::Args)]
struct RunArgs {
    /// Scenario file.
    scenario: PathBuf,
    /// Output directory (default runs/<scenario name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Recording file (default DIR/recording.rrd).
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Do not write a recording.
    #[arg(long, conflicts_with = "rrd")]
    no_rrd: bool,
    /// Start the Rerun viewer (if installed) and stream to it.
    #[arg(long)]
    spawn: bool,
    /// Stream to a running viewer (default rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, num_args = 0..=1, default_missing_value = crate::record::DEFAULT_CONNECT_URL)]
    connect: Option<String>,
    /// Override a scenario key (repeatable): a dotted key and a TOML value
    /// (text that is not valid TOML is taken as a string), e.g.
    /// `--set vision.estimator=truth --set seed=7 --set start.heading_deg=-45`.
    /// Unknown keys and wrong types fail as they would in the file;
    /// summary.json lists the overrides.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
    set: Vec<Override>,
}

fn parse_override(s: &str) -> Result<Override, String> {
    Override::parse(s).map_err(|e| format!("{e:#}"))
}

/// Runs the command line; `Ok` carries the exit code.
pub fn run() -> Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Command::Run(a) => cmd_run(a),
        Command::Trials {
            dir,
            scenarios,
            no_rrd,
            set,
            matrix,
        } => cmd_trials(dir, &scenarios, no_rrd, &set, matrix),
        Command::Render {
            scenario,
            out,
            x_m,
            y_m,
            heading_deg,
            rgb,
        } => cmd_render(&scenario, &out, x_m, y_m, heading_deg, rgb),
        Command::Vision {
            images,
            json,
            overlay,
            stages,
            mask,
            min_confidence,
            grid,
            max_pixels,
        } => {
            let mut opts = VisionOpts::parse(&mask, min_confidence, &grid)?;
            opts.max_pixels = max_pixels;
            cmd_vision(&images, json, overlay.as_deref(), stages.as_deref(), &opts)
        }
        Command::Fuzzy { inputs, export } => cmd_fuzzy(inputs.as_deref(), export.as_deref()),
        Command::Study {
            dir,
            scenario,
            winding,
        } => {
            crate::study::run_study(
                &scenario,
                &winding,
                &dir.unwrap_or_else(|| PathBuf::from("runs/study")),
            )?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench {
            json,
            scenario,
            reps,
        } => cmd_bench(&scenario, json, reps.max(1)),
        Command::Sweep(a) => crate::sweep::run(a),
    }
}

fn cmd_run(a: RunArgs) -> Result<ExitCode> {
    let (sc, world) = load_with(&a.scenario, &a.set)?;
    let dir = a
        .out
        .unwrap_or_else(|| PathBuf::from("runs").join(&sc.name));
    let sinks = Sinks {
        rrd: if a.no_rrd {
            None
        } else {
            Some(a.rrd.unwrap_or_else(|| dir.join("recording.rrd")))
        },
        spawn: a.spawn,
        connect: a.connect,
    };
    let (_res, summary) = run_into(&sc, &world, &dir, &sinks, true)?;
    println!("{}", serde_json::to_string(&summary)?);
    eprintln!("outputs in {}", dir.display());
    Ok(ExitCode::SUCCESS)
}

/// The six trials of one estimator, run.
struct SixTrials {
    /// Per trial: name, result, summary.
    runs: Vec<(String, RunResult, serde_json::Value)>,
    /// The world of trial 1 (all six share it on the shipped course).
    world: worlds::World,
}

impl SixTrials {
    fn tracks(&self) -> Vec<crate::behaviour::Track> {
        self.runs
            .iter()
            .map(|(_, r, _)| {
                crate::behaviour::Track::from_steps(&r.steps, r.outcome == run::Outcome::TippedOver)
            })
            .collect()
    }
}

/// Loads trial1..6 with `overrides` (all before anything is written).
fn load_six(scenarios: &Path, overrides: &[Override]) -> Result<Vec<(Scenario, worlds::World)>> {
    (1..=6)
        .map(|i| load_with(&scenarios.join(format!("trial{i}.toml")), overrides))
        .collect()
}

/// Runs loaded trial sets in parallel, set `k` into `dirs[k]/<trial name>`.
fn run_sets(
    sets: Vec<Vec<(Scenario, worlds::World)>>,
    dirs: &[PathBuf],
    no_rrd: bool,
) -> Result<Vec<SixTrials>> {
    let jobs: Vec<(usize, &Scenario, &worlds::World)> = sets
        .iter()
        .enumerate()
        .flat_map(|(k, six)| six.iter().map(move |(sc, w)| (k, sc, w)))
        .collect();
    let results: Vec<Result<(RunResult, serde_json::Value)>> = jobs
        .par_iter()
        .map(|&(k, sc, world)| {
            let d = dirs[k].join(&sc.name);
            let sinks = Sinks {
                rrd: (!no_rrd).then(|| d.join("recording.rrd")),
                ..Default::default()
            };
            run_into(sc, world, &d, &sinks, false)
        })
        .collect();
    let mut out: Vec<SixTrials> = Vec::new();
    let mut results = results.into_iter();
    for six in sets {
        let mut runs = Vec::new();
        let mut world = None;
        for (sc, w) in six {
            let (r, s) = results.next().context("missing trial result")??;
            runs.push((sc.name.clone(), r, s));
            world.get_or_insert(w);
        }
        out.push(SixTrials {
            runs,
            world: world.context("no trials")?,
        });
    }
    Ok(out)
}

fn cmd_trials(
    dir: Option<PathBuf>,
    scenarios: &Path,
    no_rrd: bool,
    overrides: &[Override],
    matrix: bool,
) -> Result<ExitCode> {
    let dir = dir.unwrap_or_else(|| PathBuf::from("runs/trials"));
    if matrix {
        return cmd_matrix(&dir, scenarios, overrides);
    }
    let loaded = load_six(scenarios, overrides)?;
    let started = Instant::now();
    let six = run_sets(vec![loaded], std::slice::from_ref(&dir), no_rrd)?
        .pop()
        .context("no trials")?;
    let wall_s = started.elapsed().as_secs_f64();
    let runs: Vec<(&str, &RunResult)> = six.runs.iter().map(|(n, r, _)| (n.as_str(), r)).collect();
    let map = output::map_png(&six.world, &runs, "Trials 1-6 over the course (Fig. 4a)")?;
    output::write_atomic(&dir.join("map.png"), &map)?;
    let sim_total: f64 = six.runs.iter().map(|(_, r, _)| r.sim_time_s).sum();
    println!(
        "{:<8} {:<12} {:>8} {:>10} {:>10} {:>8} {:>9}",
        "trial", "outcome", "time_s", "distance_m", "max_roll", "level", "flips/10s"
    );
    let tracks = six.tracks();
    let mut table = Vec::new();
    for ((name, _, s), t) in six.runs.iter().zip(&tracks) {
        println!(
            "{:<8} {:<12} {:>8.1} {:>10.1} {:>10.1} {:>7.0}% {:>9.2}",
            name,
            s["outcome"].as_str().unwrap_or("?"),
            s["sim_time_s"].as_f64().unwrap_or(f64::NAN),
            s["distance_m"].as_f64().unwrap_or(f64::NAN),
            s["max_abs_roll_deg"].as_f64().unwrap_or(f64::NAN),
            100.0 * s["time_on_level_frac"].as_f64().unwrap_or(f64::NAN),
            crate::behaviour::chatter_per_10s(t),
        );
        table.push(s.clone());
    }
    let checks = crate::behaviour::evaluate(&tracks, &six.world);
    println!(
        "\n{:<6} {:<48} {:<6} {:>10}  unit",
        "trial", "behaviour", "", "value"
    );
    for c in &checks {
        println!(
            "{:<6} {:<48} {:<6} {:>10.3}  {} ({})",
            c.trial,
            c.behaviour,
            if c.pass { "pass" } else { "FAIL" },
            c.value,
            c.unit,
            c.threshold
        );
    }
    println!(
        "six trials: {sim_total:.0} s simulated in {wall_s:.1} s wall (real-time factor {:.1})",
        sim_total / wall_s
    );
    let checks_json: Vec<serde_json::Value> = checks.iter().map(check_json).collect();
    let text = serde_json::to_string_pretty(&json!({ "trials": table, "behaviours": checks_json }))
        .context("encode trials")?
        + "\n";
    output::write_atomic(&dir.join("trials.json"), text.as_bytes())?;
    eprintln!("map in {}", dir.join("map.png").display());
    Ok(ExitCode::SUCCESS)
}

fn check_json(c: &crate::behaviour::Check) -> serde_json::Value {
    json!({
        "trial": c.trial,
        "behaviour": c.behaviour,
        "pass": c.pass,
        "value": c.value,
        "unit": c.unit,
        "threshold": c.threshold,
        "n": c.n,
    })
}

/// `sim trials DIR --matrix`: the six trials under every estimator; writes
/// DIR/matrix.md, DIR/matrix.csv, DIR/map_<estimator>.png and each run in
/// DIR/<estimator>/<trial>/ (no recordings).
fn cmd_matrix(dir: &Path, scenarios: &Path, overrides: &[Override]) -> Result<ExitCode> {
    let estimators = crate::config::Estimator::ALL;
    let mut sets = Vec::new();
    for e in estimators {
        let mut ovs = overrides.to_vec();
        ovs.push(Override {
            key: "vision.estimator".into(),
            value: toml::Value::String(e.name().into()),
        });
        sets.push(load_six(scenarios, &ovs)?);
    }
    // Remove stale tables first: a directory with matrix.md holds a
    // complete matrix.
    output::begin(dir)?;
    for f in ["matrix.md", "matrix.csv"] {
        let p = dir.join(f);
        if p.exists() {
            std::fs::remove_file(&p).with_context(|| format!("cannot remove {}", p.display()))?;
        }
    }
    let dirs: Vec<PathBuf> = estimators.iter().map(|e| dir.join(e.name())).collect();
    let started = Instant::now();
    let all = run_sets(sets, &dirs, true)?;
    let wall_s = started.elapsed().as_secs_f64();
    let mut columns = Vec::new();
    for (e, six) in estimators.iter().zip(&all) {
        let runs: Vec<(&str, &RunResult)> =
            six.runs.iter().map(|(n, r, _)| (n.as_str(), r)).collect();
        let map = output::map_png(
            &six.world,
            &runs,
            &format!("Trials 1-6, estimator {}", e.name()),
        )?;
        output::write_atomic(&dir.join(format!("map_{}.png", e.name())), &map)?;
        let tracks = six.tracks();
        let chatter: Vec<f64> = tracks
            .iter()
            .map(crate::behaviour::chatter_per_10s)
            .collect();
        columns.push((crate::behaviour::evaluate(&tracks, &six.world), chatter));
    }
    let (md, csv) = output::matrix_tables(&estimators.map(|e| e.name()), &columns);
    output::write_atomic(&dir.join("matrix.csv"), csv.as_bytes())?;
    output::write_atomic(&dir.join("matrix.md"), md.as_bytes())?;
    print!("{md}");
    let sim_total: f64 = all
        .iter()
        .flat_map(|s| s.runs.iter().map(|(_, r, _)| r.sim_time_s))
        .sum();
    println!(
        "matrix: {} runs, {sim_total:.0} s simulated in {wall_s:.1} s wall",
        all.len() * 6
    );
    eprintln!("matrix in {}", dir.join("matrix.md").display());
    Ok(ExitCode::SUCCESS)
}

fn cmd_render(
    scenario: &Path,
    out: &Path,
    x_m: Option<f64>,
    y_m: Option<f64>,
    heading_deg: Option<f64>,
    rgb: bool,
) -> Result<ExitCode> {
    let (sc, world) = load(scenario)?;
    let x = x_m.unwrap_or(sc.start.x_m);
    let y = y_m.unwrap_or(sc.start.y_m);
    let h = heading_deg
        .map(f64::to_radians)
        .unwrap_or(sc.start.heading_rad);
    for (k, v) in [("--x-m", x), ("--y-m", y), ("--heading-deg", h)] {
        if !v.is_finite() {
            bail!("{k} must be a finite number");
        }
    }
    let state = crate::rover::place(&world, &sc.rover, glam::DVec2::new(x, y), h, 0.0)
        .with_context(|| {
            format!(
                "pose ({x}, {y}) m is not on the world (size {:?} m)",
                world.size_m()
            )
        })?;
    let camera = crate::camera::Camera::from_rover_pose(
        &sc.camera,
        state.position_in_world,
        h,
        state.roll_rad,
        state.pitch_rad,
    );
    let params = render::RenderParams::from_camera(&sc.camera);
    let img: image::DynamicImage = if rgb {
        render::render_rgb(&world, &camera, &params).into()
    } else {
        render::render(
            &world,
            &camera,
            &params,
            crate::seeds::stream_seed(sc.seed, "pixel_noise", 0),
        )
        .gray
        .into()
    };
    save_image(&img, out)?;
    eprintln!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// Encodes an image by the file's extension, through a temporary file.
fn save_image(img: &image::DynamicImage, out: &Path) -> Result<()> {
    let fmt = image::ImageFormat::from_path(out)
        .with_context(|| format!("{}: unknown image format (use .png or .jpg)", out.display()))?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, fmt)
        .with_context(|| format!("cannot encode {}", out.display()))?;
    if let Some(d) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    output::write_atomic(out, &bytes.into_inner())
}

fn cmd_vision(
    images: &[PathBuf],
    as_json: bool,
    overlay: Option<&Path>,
    stages: Option<&Path>,
    opts: &VisionOpts,
) -> Result<ExitCode> {
    let mut failed = 0usize;
    let stdout = std::io::stdout();
    for path in images {
        match vision_one(path, images.len(), overlay, stages, opts) {
            Ok((est, scale)) => {
                let mut out = stdout.lock();
                if as_json {
                    let mut j = vision_json(&path.display().to_string(), &est);
                    j["working_scale"] = json!(scale);
                    writeln!(out, "{j}")?;
                } else {
                    let reduced = if scale > 1 {
                        format!(" (worked on at 1/{scale})")
                    } else {
                        String::new()
                    };
                    writeln!(
                        out,
                        "{}: {}x{}{reduced}, mask [{}, {}] keeps {:.0} %, {} cells estimated",
                        path.display(),
                        est.width,
                        est.height,
                        est.mask_thresholds[0],
                        est.mask_thresholds[1],
                        100.0 * est.mask_fraction,
                        est.cells.len()
                    )?;
                }
            }
            Err(e) => {
                failed += 1;
                eprintln!("error: {e:#}");
            }
        }
    }
    if failed > 0 {
        eprintln!("{failed} of {} images failed", images.len());
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn vision_one(
    path: &Path,
    n: usize,
    overlay: Option<&Path>,
    stages: Option<&Path>,
    opts: &VisionOpts,
) -> Result<(vision::FrameEstimate, u32)> {
    let FileEstimate {
        picture,
        params,
        estimate: est,
        stages: st,
    } = estimate_file(path, opts)?;
    let img = &picture.image;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image".into());
    let draw = || {
        let mut rgb = img.to_rgb8();
        vision::draw_overlay(&mut rgb, &est, None, &params);
        rgb
    };
    if let Some(o) = overlay {
        let target = if n == 1 {
            o.to_path_buf()
        } else {
            let ext = o
                .extension()
                .map(|e| e.to_string_lossy().into_owned())
                .unwrap_or_else(|| "png".into());
            let base = o.with_extension("");
            PathBuf::from(format!("{}_{stem}.{ext}", base.display()))
        };
        save_image(&draw().into(), &target)?;
    }
    if let Some(d) = stages {
        let d = if n == 1 {
            d.to_path_buf()
        } else {
            d.join(&stem)
        };
        std::fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
        save_image(
            &vision::draw_histogram(&st.histogram, est.mask_thresholds, 512, 256).into(),
            &d.join("1_histogram.png"),
        )?;
        save_image(&st.mask.clone().into(), &d.join("2_mask.png"))?;
        save_image(&st.bandpass.clone().into(), &d.join("3_bandpass.png"))?;
        save_image(&st.edges.clone().into(), &d.join("4_edges.png"))?;
        save_image(&draw().into(), &d.join("5_overlay.png"))?;
        if let Some(c) = &st.cues {
            save_image(
                &c.colour.clone().into(),
                &d.join("2a_cue_brightness_colour.png"),
            )?;
            save_image(&c.texture.clone().into(), &d.join("2b_cue_texture.png"))?;
            save_image(&c.horizon.clone().into(), &d.join("2c_cue_horizon.png"))?;
            save_image(&c.connected.clone().into(), &d.join("2d_cue_connected.png"))?;
        }
    }
    Ok((in_original_px(&est, &picture), picture.scale))
}

/// Parses one row of twelve comma-separated inputs.
fn parse_inputs(line: &str, where_: &str) -> Result<[Option<f64>; 12]> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() != 12 {
        bail!(
            "{where_}: expected 12 comma-separated values, got {}",
            fields.len()
        );
    }
    let mut out = [None; 12];
    for (i, f) in fields.iter().enumerate() {
        if f.is_empty() || f.eq_ignore_ascii_case("nan") {
            continue;
        }
        let v: f64 = f
            .parse()
            .with_context(|| format!("{where_}: value {} ({f:?}) is not a number", i + 1))?;
        if !v.is_finite() {
            bail!("{where_}: value {} ({f:?}) is not finite", i + 1);
        }
        out[i] = Some(v);
    }
    Ok(out)
}

fn decision_json(d: &nav::Decision) -> serde_json::Value {
    json!({
        "output": d.yaw_rate_deg_s,
        "held": d.held,
        "fired": d.fired.iter().map(|f| json!({"rule": f.index, "text": f.text, "strength": f.strength})).collect::<Vec<_>>(),
    })
}

fn cmd_fuzzy(inputs: Option<&str>, export: Option<&str>) -> Result<ExitCode> {
    let c = nav::Controller::paper();
    match (inputs, export) {
        (None, None) => bail!("sim fuzzy: give --inputs v1,...,v12 (or -) or --export fll"),
        (Some(_), Some(_)) => bail!("sim fuzzy: --inputs and --export are separate uses; give one"),
        (None, Some(lang)) => {
            if !lang.eq_ignore_ascii_case("fll") {
                bail!("--export {lang}: unknown language (supported: fll)");
            }
            print!("{}", c.to_fll());
        }
        (Some("-"), None) => {
            let stdin = std::io::stdin();
            let mut out = std::io::stdout().lock();
            // Rows are successive frames: the controller's memory (its last
            // output, held on a row where no rule fires) carries over.
            let mut memory = nav::Memory::default();
            for (i, line) in stdin.lock().lines().enumerate() {
                let line = line.context("cannot read stdin")?;
                if line.trim().is_empty() {
                    continue;
                }
                let v = parse_inputs(&line, &format!("stdin line {}", i + 1))?;
                writeln!(out, "{}", decision_json(&c.evaluate_with(&v, &mut memory)))?;
            }
        }
        (Some(s), None) => {
            let v = parse_inputs(s, "--inputs")?;
            println!("{}", decision_json(&c.evaluate(&v)));
        }
    }
    Ok(ExitCode::SUCCESS)
}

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

fn cmd_bench(scenario: &Path, as_json: bool, reps: usize) -> Result<ExitCode> {
    let (sc, world) = load(scenario)?;
    let state = crate::rover::place(
        &world,
        &sc.rover,
        glam::DVec2::new(sc.start.x_m, sc.start.y_m),
        sc.start.heading_rad,
        0.0,
    )
    .context("start pose is off the world")?;
    let camera = crate::camera::Camera::from_rover_pose(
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
    let vparams = run::estimator_params(&sc);
    let vision_ms = median_ms(reps, || {
        std::hint::black_box(vision::estimate(&frame.gray, &vparams));
    });
    // A whole run of 20 s simulated time, no observers: the loop cost.
    let mut short = sc.clone();
    short.duration_s = 20.0_f64.min(sc.duration_s);
    let t = Instant::now();
    let (res, times) = run::simulate_timed(&short, &world, &mut run::NoObserver)?;
    let wall_s = t.elapsed().as_secs_f64();
    let per_frame_ms = 1e3 / res.frames.max(1) as f64;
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
        println!("{v}");
    } else {
        println!("{}", serde_json::to_string_pretty(&v)?);
    }
    Ok(ExitCode::SUCCESS)
}
