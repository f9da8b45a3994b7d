//! Rerun recording of a run: an [`Observer`] that logs the world, the rover,
//! its camera and the slope estimates over a `sim_time` timeline.
//!
//! What a user opening the recording sees (entity paths):
//! - `world/terrain`: the heightfield as a static mesh, coloured by height
//!   with viridis (dark purple = lowest, yellow = highest);
//!   `world/height_scale`: that colour map as a bar of boxes beside the
//!   terrain's origin corner, labelled with the lowest and highest heights;
//! - `world/rover`: the rover pose (world_from_rover) and a box for its body;
//!   `world/chase`: the rover's position and heading alone (no roll or
//!   pitch), the frame of the chase view, whose eye so follows the rover
//!   with the horizon level;
//! - `world/path`: the latest stretch of the path driven (up to
//!   [`PATH_CHUNK_POINTS`] points, logged every fifth step); the stretches
//!   before it, once full, as `world/path/<k>` (k = 0, 1, …), each logged
//!   once, so a recording grows linearly with the run;
//! - `world/camera`: the camera pose and pinhole, with each processed frame;
//!   `world/camera/slopes`: one line per cell estimate, with the class id of
//!   the fuzzy input set of its slope ([`SLOPE_CLASSES`]; an annotation
//!   context on `world` gives each class its label and colour, so hovering
//!   a line names its set);
//! - `plots/roll`, `plots/pitch`: true and measured attitude, degrees;
//!   `plots/command`: the yaw-rate command, deg/s; `plots/slope`: the
//!   frame's mean estimate (the one the controller used) and mean ground
//!   truth; `plots/error`: the frame's mean estimate − truth, for the used
//!   estimate and for each estimator of [`ESTIMATORS`]; `plots/estimators`:
//!   each estimator's frame mean beside the truth. Every series has a fixed
//!   name and colour ([`rerun::SeriesLines`]);
//! - `legend`: a text panel with the height scale and the slope classes.
//!
//! Recording properties: the recording's name (the scenario name),
//! `run` (scenario, and with [`Recorder::log_scenario`] seed, estimator and
//! scenario file) and, at the end of the run ([`Recorder::log_result`]),
//! `summary` and `accuracy/<estimator>` (the figures of the run's
//! `summary.json`) and `result` (its outcome and overrides).
//!
//! A default layout (blueprint) shows the 3-D world and the legend, the
//! camera view, and the plots over the whole run. The layout is written
//! directly as blueprint entities (the SDK's builder does not expose view
//! properties such as a plot's time range or the 3-D eye), with fixed ids,
//! so it does not vary from run to run. Nothing in the recording depends on
//! the wall clock (the SDK's `log_time` timeline and automatic start-time
//! property are off) or on the thread count. Sinks: an `.rrd` file, and optionally a live viewer
//! (spawned, or connected to over gRPC). The recorder only reads run data:
//! it cannot change a run. It does not log the figures written after the
//! run (`map.png`, `scatter.png`).

use std::sync::Arc;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use rerun::external::arrow::array::{ArrayRef, Float64Array, StringArray, UInt64Array};
use rerun::external::re_log_types::{BlueprintActivationCommand, LogMsg};
use rerun::external::re_sdk_types::blueprint::archetypes as bp;
use rerun::external::re_sdk_types::blueprint::components as bpc;
use rerun::external::re_sdk_types::datatypes as dt;
use rerun::RecordingStream;

use crate::closed_loop::{FrameRecord, Observer, RunStats, StepRow, ESTIMATORS};
use crate::scenario::Scenario;

/// Where a recording goes.
#[derive(Clone, Debug, Default)]
pub struct Sinks {
    /// Write an `.rrd` file here.
    pub rrd: Option<std::path::PathBuf>,
    /// Spawn a local viewer (bound to 127.0.0.1) and stream to it.
    pub spawn: bool,
    /// Stream to a running viewer at this gRPC proxy URL.
    pub connect: Option<String>,
}

/// The default gRPC URL of a local viewer.
pub const DEFAULT_CONNECT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// Checks that something listens at a `rerun+http://host:port/proxy` URL,
/// so `--connect` fails fast instead of hanging.
fn check_listening(url: &str) -> Result<()> {
    let rest = url
        .strip_prefix("rerun+http://")
        .or_else(|| url.strip_prefix("rerun+https://"))
        .or_else(|| url.strip_prefix("rerun://"))
        .with_context(|| format!("--connect {url}: expected a URL like {DEFAULT_CONNECT_URL}"))?;
    let hostport = rest.split('/').next().unwrap_or(rest);
    use std::net::ToSocketAddrs;
    let addrs: Vec<_> = hostport
        .to_socket_addrs()
        .with_context(|| format!("--connect {url}: cannot resolve {hostport}"))?
        .collect();
    // `rerun://` is Rerun's alias for `rerun+https://`: TLS, not checked.
    let plain = url.starts_with("rerun+http://");
    for a in &addrs {
        if let Ok(stream) = std::net::TcpStream::connect_timeout(a, Duration::from_secs(2)) {
            if plain && !answers_http2(stream) {
                bail!(
                    "--connect {url}: something listens at {hostport} but does not answer as a Rerun viewer (no gRPC answer within 2 s)"
                );
            }
            return Ok(());
        }
    }
    bail!("--connect {url}: no Rerun viewer is listening at {hostport} (start one with `rerun`, or use --spawn)")
}

/// Whether the server at `stream` speaks cleartext HTTP/2 (gRPC): it must
/// answer the client connection preface and an empty SETTINGS frame with a
/// SETTINGS frame of its own within 2 s (RFC 9113, Sec. 3.4). A port that
/// accepts and never answers, or an HTTP/1 server, does not.
fn answers_http2(mut stream: std::net::TcpStream) -> bool {
    use std::io::{Read, Write};
    const PREFACE: &[u8] = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n";
    const EMPTY_SETTINGS: [u8; 9] = [0, 0, 0, 4, 0, 0, 0, 0, 0];
    let timeout = Some(Duration::from_secs(2));
    if stream.set_read_timeout(timeout).is_err() || stream.set_write_timeout(timeout).is_err() {
        return false;
    }
    if stream
        .write_all(PREFACE)
        .and_then(|()| stream.write_all(&EMPTY_SETTINGS))
        .is_err()
    {
        return false;
    }
    // A frame header: 24-bit length, then the type (4 = SETTINGS).
    let mut header = [0u8; 9];
    stream.read_exact(&mut header).is_ok() && header[3] == 4
}

/// How the `.rrd` file sink batches rows into chunks: by size alone, 256
/// KiB (pending rows cost several times their size in memory, so larger
/// batches cost more memory than the smaller index saves).
const FILE_BATCHER: rerun::log::ChunkBatcherConfig = rerun::log::ChunkBatcherConfig {
    flush_tick: Duration::MAX,
    flush_num_bytes: 256 << 10,
    ..rerun::log::ChunkBatcherConfig::DEFAULT
};

/// Points in one logged stretch of the path.
pub const PATH_CHUNK_POINTS: usize = 500;

/// The slope classes of the lines on the camera frame: class id, label (the
/// fuzzy input set as the controller names it, spaced), and the set name
/// its colour is taken from ([`crate::report::figures::term_rgb`], as in
/// `frame.png`). Class 6 marks a cell without a slope.
pub const SLOPE_CLASSES: [(u16, &str, &str); 6] = [
    (1, "Positive Steep", "PositiveSteep"),
    (2, "Positive Sloped", "PositiveSloped"),
    (3, "Flat", "Flat"),
    (4, "Negative Sloped", "NegativeSloped"),
    (5, "Negative Steep", "NegativeSteep"),
    (6, "Missing", "Missing"),
];

/// The class id of a fuzzy input set's name (see [`SLOPE_CLASSES`]); names
/// are matched as [`crate::report::figures::term_rgb`] matches them, so a line's
/// class and its colour in `frame.png` agree.
pub fn slope_class(term: &str) -> u16 {
    let t = term.to_ascii_lowercase();
    match (
        t.contains("positive"),
        t.contains("negative"),
        t.contains("steep"),
    ) {
        (true, _, true) => 1,
        (true, _, false) => 2,
        (_, true, false) => 4,
        (_, true, true) => 5,
        _ if t.contains("missing") => 6,
        _ => 3,
    }
}

/// Colour of the height colour map at `t` in [0, 1] (viridis).
fn height_color(t: f64) -> rerun::Color {
    let c = crate::report::plot::viridis(t);
    rerun::Color::from_rgb(c.0, c.1, c.2)
}

/// One plotted series: entity path (under `plots/`), legend name, colour,
/// line width in UI points.
type Series = (&'static str, &'static str, [u8; 3], f32);

/// Colours of the estimators of [`ESTIMATORS`], in that order.
const ESTIMATOR_RGB: [[u8; 3]; 4] = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40]];

/// Colour of ground truth in the slope plots.
const TRUTH_RGB: [u8; 3] = [235, 235, 235];

/// Every series of the plots but the per-estimator ones.
const SERIES: [Series; 8] = [
    (
        "plots/roll/true_deg",
        "roll true (deg)",
        [31, 119, 180],
        2.0,
    ),
    (
        "plots/roll/measured_deg",
        "roll measured (deg)",
        [158, 218, 229],
        1.0,
    ),
    (
        "plots/pitch/true_deg",
        "pitch true (deg)",
        [214, 39, 40],
        2.0,
    ),
    (
        "plots/pitch/measured_deg",
        "pitch measured (deg)",
        [255, 152, 150],
        1.0,
    ),
    (
        "plots/command/yaw_rate_deg_s",
        "yaw-rate command (deg/s)",
        [44, 160, 44],
        1.5,
    ),
    (
        "plots/slope/estimate_deg",
        "estimate used (deg)",
        [255, 187, 0],
        2.0,
    ),
    (
        "plots/slope/truth_deg",
        "ground truth (deg)",
        TRUTH_RGB,
        2.0,
    ),
    (
        "plots/error/used_deg",
        "used − truth (deg)",
        [255, 187, 0],
        2.0,
    ),
];

/// Entity path of estimator `i`'s frame mean.
fn estimator_path(i: usize) -> String {
    format!("plots/estimators/{}_deg", ESTIMATORS[i].0)
}

/// Entity path of estimator `i`'s frame mean error.
fn estimator_error_path(i: usize) -> String {
    format!("plots/error/{}_deg", ESTIMATORS[i].0)
}

/// Heights of the terrain mesh, metres.
#[derive(Clone, Copy, Debug)]
struct HeightRange {
    min_m: f64,
    max_m: f64,
}

/// A recording file being written: under a hidden temporary name beside
/// its final path, renamed there by [`PendingFile::commit`] once complete
/// and deleted if dropped before. A run that fails or is killed therefore
/// leaves no truncated `.rrd` that looks whole, and no stale recording of
/// an earlier run beside its new outputs (the final path is cleared when
/// the file is opened).
struct PendingFile {
    tmp: std::path::PathBuf,
    path: std::path::PathBuf,
    committed: bool,
}

impl PendingFile {
    /// A recording written to a temporary file beside `path`; an earlier
    /// file at `path` is left for the caller to remove once the run may
    /// replace it.
    fn new(path: &std::path::Path) -> Result<PendingFile> {
        Ok(PendingFile {
            tmp: super::output::temp_path(path),
            path: path.to_path_buf(),
            committed: false,
        })
    }

    /// Gives the finished file its final name.
    fn commit(mut self) -> Result<()> {
        super::output::rename_into_place(&self.tmp, &self.path)?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// The recorder.
pub struct Recorder {
    streams: Vec<RecordingStream>,
    /// The file sink's temporary file, renamed to its final path when the
    /// recording is complete.
    file: Option<PendingFile>,
    /// The path's latest stretch.
    path: Vec<[f32; 3]>,
    /// Full stretches logged so far.
    path_chunks: usize,
    step: usize,
}

impl Recorder {
    /// Opens the sinks and logs the static scene (terrain, rover body,
    /// legend, layout) and the recording's name `app`. Returns `None` when
    /// no sink is requested.
    pub fn open(sinks: &Sinks, app: &str, world: &worlds::World) -> Result<Option<Recorder>> {
        let mut streams = Vec::new();
        let mut file = None;
        let id = app.to_owned();
        if let Some(url) = &sinks.connect {
            check_listening(url)?;
        }
        // No automatic properties: they carry the wall-clock start time.
        let builder = || {
            rerun::RecordingStreamBuilder::new("sim")
                .recording_id(id.clone())
                .send_properties(false)
        };
        // The viewers first: a viewer that cannot be reached fails the run
        // before the file sink replaces an earlier recording.
        if let Some(url) = &sinks.connect {
            let s = builder()
                .connect_grpc_opts(url.clone())
                .with_context(|| format!("--connect {url}"))?;
            streams.push(s);
        }
        if sinks.spawn {
            let opts = rerun::SpawnOptions {
                extra_args: vec!["--bind".into(), "127.0.0.1".into()],
                ..Default::default()
            };
            let s = builder().spawn_opts(&opts).context(
                "--spawn: cannot start the Rerun viewer (is `rerun` on PATH? see README)",
            )?;
            streams.push(s);
        }
        if let Some(p) = &sinks.rrd {
            if let Some(dir) = p.parent() {
                if !dir.as_os_str().is_empty() {
                    std::fs::create_dir_all(dir)
                        .with_context(|| format!("cannot create {}", dir.display()))?;
                }
            }
            // Chunks cut by size only: the file's index of chunks (kept in
            // memory until the file is closed) grows slowly, and chunking
            // does not depend on the wall clock.
            let pending = PendingFile::new(p)?;
            let s = builder()
                .batcher_config(FILE_BATCHER)
                .save(&pending.tmp)
                .with_context(|| format!("cannot open recording {}", pending.tmp.display()))?;
            streams.push(s);
            file = Some(pending);
        }
        if streams.is_empty() {
            return Ok(None);
        }
        // No wall-clock timeline: rows carry `sim_time` only.
        for s in &streams {
            s.set_log_time_enabled(false);
            s.set_log_tick_enabled(false);
        }
        let r = Recorder {
            streams,
            file,
            path: Vec::new(),
            path_chunks: 0,
            step: 0,
        };
        r.log_static(app, world)?;
        Ok(Some(r))
    }

    fn each(&self, f: impl Fn(&RecordingStream) -> rerun::RecordingStreamResult<()>) -> Result<()> {
        for s in &self.streams {
            f(s).context("rerun logging failed")?;
        }
        Ok(())
    }

    /// Logs the scenario's seed, estimator and file as the recording
    /// property `run` (beside its name, logged by [`Recorder::open`]).
    pub fn log_scenario(&self, sc: &Scenario) -> Result<()> {
        let run = Props::default()
            .text("scenario", &sc.name)
            .count("seed", sc.seed)
            .text("estimator", sc.vision.estimator.name())
            .text("scenario_file", &sc.path.display().to_string())
            .number("duration_s", sc.duration_s)
            .build();
        self.each(|s| s.send_property("run", &run))
    }

    /// Logs what a run ends with: the figures of its `summary.json` as the
    /// recording properties `summary` and `accuracy/<estimator>` (with the
    /// step and estimate counts of `stats`, and the final pose as
    /// `final_x_m`, `final_y_m`, `final_heading_deg`), its outcome and
    /// `--set` overrides as `result`, and its figures (the PNG bytes of
    /// `map.png` and `scatter.png`) as static images `figures/map` and
    /// `figures/scatter`, shown in the world's tabs.
    pub fn log_result(
        &self,
        summary: &crate::report::summary::Summary,
        stats: &RunStats,
        map_png: &[u8],
        scatter_png: Option<&[u8]>,
    ) -> Result<()> {
        let figures = Props::default()
            .number("sim_time_s", summary.sim_time_s)
            .number("distance_m", summary.distance_m)
            .count("frames", summary.frames as u64)
            .count("steps", stats.steps as u64)
            .count("estimates", stats.estimates as u64)
            .number("max_abs_roll_deg", summary.max_abs_roll_deg)
            .number("max_abs_pitch_deg", summary.max_abs_pitch_deg)
            .number("time_on_level_frac", summary.time_on_level_frac);
        let figures = match summary.final_pose {
            Some(p) => figures
                .number("final_x_m", p.x_m)
                .number("final_y_m", p.y_m)
                .number("final_heading_deg", p.heading_deg),
            None => figures,
        };
        let figures = accuracy_props(figures, &summary.accuracy).build();
        let by_estimator: Vec<(String, rerun::AnyValues)> = summary
            .accuracy_by_estimator
            .iter()
            .map(|(name, acc)| {
                (
                    format!("accuracy/{name}"),
                    accuracy_props(Props::default(), acc).build(),
                )
            })
            .collect();
        let overrides: Vec<String> = summary
            .overrides
            .iter()
            .map(|o| format!("{}={}", o.key, o.value))
            .collect();
        let result = Props::default()
            .text("outcome", &summary.outcome)
            .text("overrides", &overrides.join("; "))
            .build();
        let png = |b: &[u8]| {
            rerun::EncodedImage::from_file_contents(b.to_vec())
                .with_media_type(rerun::MediaType::PNG)
        };
        let map = png(map_png);
        let scatter = scatter_png.map(png);
        self.each(|s| {
            s.send_property("summary", &figures)?;
            for (name, props) in &by_estimator {
                s.send_property(name.as_str(), props)?;
            }
            s.send_property("result", &result)?;
            s.log_static("figures/map", &map)?;
            if let Some(img) = &scatter {
                s.log_static("figures/scatter", img)?;
            }
            Ok(())
        })
    }

    fn log_static(&self, app: &str, world: &worlds::World) -> Result<()> {
        let (mesh, heights) = terrain_mesh(world, 60_000);
        let (bar, bar_labels) = height_scale(world, heights);
        let classes = rerun::AnnotationContext::new(SLOPE_CLASSES.map(|(id, label, term)| {
            let [r, g, b] = crate::report::figures::term_rgb(term);
            (id, label, rerun::Rgba32::from_rgb(r, g, b))
        }));
        let legend = rerun::TextDocument::from_markdown(legend_markdown(heights));
        let run = Props::default().text("scenario", app).build();
        let (layout, activate) = layout_messages(app)?;
        for s in &self.streams {
            s.send_blueprint(layout.clone(), activate.clone());
        }
        self.each(|s| {
            s.send_recording_name(app)?;
            s.send_property("run", &run)?;
            s.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
            s.log_static("world", &classes)?;
            s.log_static("world/terrain", &mesh)?;
            s.log_static("world/height_scale", &bar)?;
            s.log_static("world/height_scale/labels", &bar_labels)?;
            s.log_static(
                "world/rover/body",
                &rerun::Boxes3D::from_centers_and_half_sizes([[0.0, 0.0, 0.35]], [[0.6, 0.4, 0.3]])
                    .with_colors([rerun::Color::from_rgb(230, 120, 20)]),
            )?;
            s.log_static("legend", &legend)?;
            for (path, name, [r, g, b], width) in SERIES {
                s.log_static(path, &series_style(name, [r, g, b], width))?;
            }
            for (i, (name, _)) in ESTIMATORS.iter().enumerate() {
                let rgb = ESTIMATOR_RGB[i];
                s.log_static(
                    estimator_path(i),
                    &series_style(&format!("{name} (deg)"), rgb, 1.5),
                )?;
                s.log_static(
                    estimator_error_path(i),
                    &series_style(&format!("{name} − truth (deg)"), rgb, 1.0),
                )?;
            }
            s.log_static(
                "plots/estimators/truth_deg",
                &series_style("ground truth (deg)", TRUTH_RGB, 2.0),
            )
        })
    }
}

/// The legend and colour of one plotted series.
fn series_style(name: &str, [r, g, b]: [u8; 3], width: f32) -> rerun::SeriesLines {
    rerun::SeriesLines::new()
        .with_names([name])
        .with_colors([rerun::Color::from_rgb(r, g, b)])
        .with_widths([width])
}

/// Named values for a recording property, in the order added.
#[derive(Default)]
struct Props(Vec<(&'static str, ArrayRef)>);

impl Props {
    fn text(mut self, name: &'static str, v: &str) -> Self {
        self.0
            .push((name, Arc::new(StringArray::from(vec![v.to_owned()]))));
        self
    }
    fn count(mut self, name: &'static str, v: u64) -> Self {
        self.0.push((name, Arc::new(UInt64Array::from(vec![v]))));
        self
    }
    /// A number; skipped when not finite (JSON `null` in `summary.json`).
    fn number(mut self, name: &'static str, v: f64) -> Self {
        if v.is_finite() {
            self.0.push((name, Arc::new(Float64Array::from(vec![v]))));
        }
        self
    }
    fn maybe(self, name: &'static str, v: Option<f64>) -> Self {
        self.number(name, v.unwrap_or(f64::NAN))
    }
    fn build(self) -> rerun::AnyValues {
        self.0
            .into_iter()
            .fold(rerun::AnyValues::default(), |a, (name, array)| {
                a.with_component_from_data(name, array)
            })
    }
}

/// The legend panel: the terrain's height scale and the slope classes.
fn legend_markdown(h: HeightRange) -> String {
    let mut md = String::from("### Terrain height\n\n");
    md.push_str(&format!(
        "Viridis: dark purple = {:.2} m, teal = {:.2} m, yellow = {:.2} m \
         (the bar beside the terrain's origin corner).\n\n",
        h.min_m,
        0.5 * (h.min_m + h.max_m),
        h.max_m
    ));
    md.push_str("### Slope lines on the camera frame\n\n");
    md.push_str("| class | fuzzy set of the slope used | colour (RGB) |\n|---|---|---|\n");
    for (id, label, term) in SLOPE_CLASSES {
        let [r, g, b] = crate::report::figures::term_rgb(term);
        md.push_str(&format!("| {id} | {label} | {r}, {g}, {b} |\n"));
    }
    md.push_str(
        "\nHover a line to see its class. Red path: the rover's track; \
         orange box: the rover.\n",
    );
    md
}

/// The terrain as a mesh with at most about `max_vertices` vertices,
/// coloured by height, and its height range.
fn terrain_mesh(world: &worlds::World, max_vertices: usize) -> (rerun::Mesh3D, HeightRange) {
    let (nx, ny) = world.vertex_counts();
    let mut stride = 1;
    while (nx.div_ceil(stride)) * (ny.div_ceil(stride)) > max_vertices {
        stride += 1;
    }
    let xs: Vec<usize> = (0..nx).step_by(stride).collect();
    let ys: Vec<usize> = (0..ny).step_by(stride).collect();
    let cell = world.cell_m();
    let mut pos = Vec::with_capacity(xs.len() * ys.len());
    let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for &iy in &ys {
        for &ix in &xs {
            let z = world.vertex_height_m(ix, iy);
            zmin = zmin.min(z);
            zmax = zmax.max(z);
            pos.push([
                (ix as f64 * cell) as f32,
                (iy as f64 * cell) as f32,
                z as f32,
            ]);
        }
    }
    if !(zmin.is_finite() && zmax.is_finite()) {
        (zmin, zmax) = (0.0, 0.0);
    }
    let span = (zmax - zmin).max(1e-6);
    let colors: Vec<rerun::Color> = pos
        .iter()
        .map(|p| height_color((f64::from(p[2]) - zmin) / span))
        .collect();
    let w = xs.len() as u32;
    let mut tris = Vec::new();
    for j in 0..ys.len().saturating_sub(1) as u32 {
        for i in 0..w.saturating_sub(1) {
            let a = j * w + i;
            tris.push([a, a + 1, a + w + 1]);
            tris.push([a, a + w + 1, a + w]);
        }
    }
    let mesh = rerun::Mesh3D::new(pos)
        .with_triangle_indices(tris)
        .with_vertex_colors(colors);
    (
        mesh,
        HeightRange {
            min_m: zmin,
            max_m: zmax,
        },
    )
}

/// Segments of the height colour bar.
const SCALE_SEGMENTS: usize = 12;

/// The height colour bar: a column of boxes just outside the terrain's
/// origin corner, from the lowest height to the highest, coloured as the
/// terrain; and labels for its ends and middle.
fn height_scale(world: &worlds::World, h: HeightRange) -> (rerun::Boxes3D, rerun::Points3D) {
    let (nx, ny) = world.vertex_counts();
    let size_m = (nx.max(ny).saturating_sub(1) as f64 * world.cell_m()).max(1.0);
    // A bar at least a fiftieth of the world tall, so a flat world shows one.
    let span = (h.max_m - h.min_m).max(size_m / 50.0);
    let side = (size_m / 100.0).clamp(0.2, 5.0);
    let (x, y) = (-2.0 * side, -2.0 * side);
    let seg = span / SCALE_SEGMENTS as f64;
    let mut centers = Vec::with_capacity(SCALE_SEGMENTS);
    let mut halves = Vec::with_capacity(SCALE_SEGMENTS);
    let mut colors = Vec::with_capacity(SCALE_SEGMENTS);
    for k in 0..SCALE_SEGMENTS {
        let t = (k as f64 + 0.5) / SCALE_SEGMENTS as f64;
        centers.push([x as f32, y as f32, (h.min_m + t * span) as f32]);
        halves.push([(0.5 * side) as f32, (0.5 * side) as f32, (0.5 * seg) as f32]);
        colors.push(height_color(t));
    }
    let bar = rerun::Boxes3D::from_centers_and_half_sizes(centers, halves).with_colors(colors);
    let ends = [
        (h.min_m, h.min_m),
        (0.5 * (h.min_m + h.max_m), h.min_m + 0.5 * span),
        (h.max_m, h.min_m + span),
    ];
    let labels = rerun::Points3D::new(ends.map(|(_, z)| [(x - side) as f32, y as f32, z as f32]))
        .with_labels(ends.map(|(v, _)| format!("{v:.2} m")))
        .with_show_labels(true)
        .with_colors([rerun::Color::from_rgb(255, 255, 255)])
        .with_radii([rerun::Radius::new_ui_points(2.0)]);
    (bar, labels)
}

/// Deterministic blueprint ids: a fixed prefix, version-4 and variant bits
/// set so the viewer parses them, and the 64-bit FNV-1a hash of `key` (a
/// view's class and name, or a container's name): the same in every
/// recording and every version of the layout, so a viewer's remembered
/// state for an id always belongs to a view of that class.
fn blueprint_uuid(key: &str) -> [u8; 16] {
    let mut id = [
        0x51, 0x6d, 0x72, 0x65, 0x63, 0x6f, 0x40, 0x72, 0, 0, 0, 0, 0, 0, 0, 0,
    ];
    id[8..].copy_from_slice(&crate::model::seeds::fnv1a(key.as_bytes()).to_be_bytes());
    // RFC 4122 variant bits, as the viewer's other ids have.
    id[8] = (id[8] & 0x3f) | 0x80;
    id
}

fn uuid_string(b: [u8; 16]) -> String {
    let h: Vec<String> = b.iter().map(|x| format!("{x:02x}")).collect();
    format!(
        "{}-{}-{}-{}-{}",
        h[..4].concat(),
        h[4..6].concat(),
        h[6..8].concat(),
        h[8..10].concat(),
        h[10..].concat()
    )
}

/// Writes blueprint entities to a blueprint stream, with ids from
/// [`blueprint_uuid`].
struct LayoutWriter {
    rec: RecordingStream,
}

impl LayoutWriter {
    /// A view of `class` ("3D", "2D", "TimeSeries", "TextDocument") on
    /// `origin` and everything under it, with view properties
    /// `(archetype name, archetype)`. Returns its blueprint path.
    fn view(
        &mut self,
        class: &str,
        name: &str,
        origin: &str,
        props: &[(&str, &dyn rerun::AsComponents)],
    ) -> rerun::RecordingStreamResult<String> {
        self.view_of(class, name, origin, "$origin/**", props)
    }

    /// [`LayoutWriter::view`] showing the entities `contents` (a query
    /// such as `/world/**`) in the frame of `origin`.
    fn view_of(
        &mut self,
        class: &str,
        name: &str,
        origin: &str,
        contents: &str,
        props: &[(&str, &dyn rerun::AsComponents)],
    ) -> rerun::RecordingStreamResult<String> {
        let path = format!(
            "view/{}",
            uuid_string(blueprint_uuid(&format!("{class}/{name}")))
        );
        self.rec.log(
            format!("{path}/ViewContents"),
            &bp::ViewContents::new([bpc::QueryExpression(contents.into())]),
        )?;
        self.rec.log(
            path.as_str(),
            &bp::ViewBlueprint::new(bpc::ViewClass(class.into()))
                .with_display_name(rerun::components::Name(name.into()))
                .with_space_origin(origin),
        )?;
        for (prop, arch) in props {
            self.rec.log(format!("{path}/{prop}"), *arch)?;
        }
        Ok(path)
    }

    /// A time-series view of `origin` over the whole run, its legend at the
    /// top left.
    fn plot(&mut self, name: &str, origin: &str) -> rerun::RecordingStreamResult<String> {
        let axis = bp::TimeAxis::new().with_view_range(bpc::TimeRange(dt::TimeRange::EVERYTHING));
        let everything = bp::VisibleTimeRanges::new([dt::VisibleTimeRange {
            timeline: "sim_time".into(),
            range: dt::TimeRange::EVERYTHING,
        }]);
        let legend = bp::PlotLegend::new().with_corner(bpc::Corner2D::LeftTop);
        self.view(
            "TimeSeries",
            name,
            origin,
            &[
                ("TimeAxis", &axis),
                ("VisibleTimeRanges", &everything),
                ("PlotLegend", &legend),
            ],
        )
    }

    /// A container of `kind` holding `children` (blueprint paths), with
    /// column or row shares. Returns its id.
    fn container(
        &mut self,
        kind: bpc::ContainerKind,
        name: &str,
        children: &[String],
        shares: &[f32],
    ) -> rerun::RecordingStreamResult<[u8; 16]> {
        let id = blueprint_uuid(&format!("container/{name}"));
        let mut c = bp::ContainerBlueprint::new(kind)
            .with_display_name(rerun::components::Name(name.into()))
            .with_contents(
                children
                    .iter()
                    .map(|p| bpc::IncludedContent(p.as_str().into())),
            );
        match kind {
            bpc::ContainerKind::Horizontal => {
                c = c.with_col_shares(shares.iter().copied().map(bpc::ColumnShare::from));
            }
            bpc::ContainerKind::Vertical => {
                c = c.with_row_shares(shares.iter().copied().map(bpc::RowShare::from));
            }
            bpc::ContainerKind::Grid => {
                c = c.with_grid_columns(bpc::GridColumns(dt::UInt32(2)));
            }
            _ => {}
        }
        self.rec.log(format!("container/{}", uuid_string(id)), &c)?;
        Ok(id)
    }
}

/// Where the chase view's eye sits in the `world/chase` frame (at the
/// rover, x along its heading, z up), and the point it looks at, metres.
const CHASE_EYE_M: [f32; 3] = [-12.0, 0.0, 5.0];
const CHASE_TARGET_M: [f32; 3] = [4.0, 0.0, 0.0];

/// The default layout as blueprint messages and the command activating it:
/// left, the 3-D world (tabs: a chase view in the `world/chase` frame, so
/// the eye follows the rover, and an overview of the whole world) over the
/// legend; right, the camera view over a grid of plots that show the
/// whole run; the time cursor at the latest data.
fn layout_messages(app: &str) -> Result<(Vec<LogMsg>, BlueprintActivationCommand)> {
    let (rec, storage) = rerun::RecordingStreamBuilder::new("sim")
        .recording_id(format!("{app}-layout"))
        .send_properties(false)
        .blueprint()
        .memory()
        .context("cannot build the Rerun layout")?;
    let write = || -> rerun::RecordingStreamResult<()> {
        rec.set_time_sequence("blueprint", 0);
        let mut w = LayoutWriter { rec: rec.clone() };
        let eye = bp::EyeControls3D::new()
            .with_kind(bpc::Eye3DKind::Orbital)
            .with_position(CHASE_EYE_M)
            .with_look_target(CHASE_TARGET_M)
            .with_eye_up([0.0f32, 0.0, 1.0]);
        let chase = w.view_of(
            "3D",
            "Chase (follows the rover)",
            "world/chase",
            "/world/**",
            &[("EyeControls3D", &eye)],
        )?;
        let overview = w.view("3D", "World overview", "world", &[])?;
        let map = w.view("2D", "Map (Fig. 4a)", "figures/map", &[])?;
        let scatter = w.view("2D", "Scatter (Fig. 5)", "figures/scatter", &[])?;
        let world = w.container(
            bpc::ContainerKind::Tabs,
            "World",
            &[chase, overview, map, scatter],
            &[],
        )?;
        let world = format!("container/{}", uuid_string(world));
        let legend = w.view("TextDocument", "Legend", "legend", &[])?;
        let camera = w.view("2D", "Camera and slope classes", "world/camera", &[])?;
        let plots = [
            w.plot("Roll: true and measured", "plots/roll")?,
            w.plot("Pitch: true and measured", "plots/pitch")?,
            w.plot("Yaw-rate command", "plots/command")?,
            w.plot("Slope: estimate used vs ground truth", "plots/slope")?,
            w.plot("Estimate − truth", "plots/error")?,
            w.plot("Estimators vs ground truth", "plots/estimators")?,
        ];
        let grid = w.container(bpc::ContainerKind::Grid, "Plots", &plots, &[])?;
        let left = w.container(
            bpc::ContainerKind::Vertical,
            "World and legend",
            &[world, legend],
            &[2.2, 1.0],
        )?;
        let right = w.container(
            bpc::ContainerKind::Vertical,
            "Camera and plots",
            &[camera, format!("container/{}", uuid_string(grid))],
            &[1.0, 2.0],
        )?;
        let root = w.container(
            bpc::ContainerKind::Horizontal,
            "Run",
            &[
                format!("container/{}", uuid_string(left)),
                format!("container/{}", uuid_string(right)),
            ],
            &[1.0, 1.2],
        )?;
        // The side panels start collapsed, leaving the room to the views
        // (the viewer's buttons at the top right open them).
        for panel in ["blueprint_panel", "selection_panel"] {
            rec.log(
                panel,
                &bp::PanelBlueprint::new().with_state(bpc::PanelState::Collapsed),
            )?;
        }
        // The time cursor follows the latest data: a finished recording
        // opens at its end (the whole path driven), a live one follows.
        rec.log(
            "time_panel",
            &bp::TimePanelBlueprint::new()
                .with_state(bpc::PanelState::Collapsed)
                .with_timeline(bpc::TimelineName("sim_time".into()))
                .with_play_state(bpc::PlayState::Following),
        )?;
        rec.log(
            "viewport",
            &bp::ViewportBlueprint::new()
                .with_root_container(bpc::RootContainer(dt::Uuid { bytes: root }))
                .with_auto_layout(false)
                .with_auto_views(false),
        )
    };
    write().context("cannot build the Rerun layout")?;
    let msgs = storage.take();
    let blueprint_id = msgs
        .iter()
        .find_map(|m| match m {
            LogMsg::SetStoreInfo(info) => Some(info.info.store_id.clone()),
            _ => None,
        })
        .context("the Rerun layout has no store id")?;
    let cmd = BlueprintActivationCommand {
        blueprint_id,
        make_active: true,
        make_default: true,
    };
    Ok((msgs, cmd))
}

fn f32x3(v: glam::DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Mean of the finite values, or None.
fn finite_mean(vals: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in vals {
        if v.is_finite() {
            sum += v;
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

impl Recorder {
    fn try_step(&mut self, row: &StepRow) -> Result<()> {
        let st = row.state;
        let t = row.t_s;
        let p = f32x3(st.position_in_world);
        self.path.push(p);
        // world_from_rover = Rz(heading) · Ry(pitch) · Rx(roll) (REP 103).
        let m = glam::DMat3::from_rotation_z(st.heading_rad)
            * glam::DMat3::from_rotation_y(st.pitch_rad)
            * glam::DMat3::from_rotation_x(st.roll_rad);
        let m32 = glam::Mat3::from_cols(m.x_axis.as_vec3(), m.y_axis.as_vec3(), m.z_axis.as_vec3());
        let yaw32 = glam::Mat3::from_rotation_z(st.heading_rad as f32);
        let every = 5;
        let log_path = self.step.is_multiple_of(every);
        self.step += 1;
        let full = (self.path.len() >= PATH_CHUNK_POINTS).then(|| {
            // The stretch is full: log it once under its own name and go on
            // from its last point.
            let done = std::mem::replace(&mut self.path, vec![p]);
            self.path_chunks += 1;
            (format!("world/path/{}", self.path_chunks - 1), done)
        });
        let path = &self.path;
        let scalars = [
            ("plots/roll/true_deg", st.roll_rad.to_degrees()),
            (
                "plots/roll/measured_deg",
                row.measured.roll_rad.to_degrees(),
            ),
            ("plots/pitch/true_deg", st.pitch_rad.to_degrees()),
            (
                "plots/pitch/measured_deg",
                row.measured.pitch_rad.to_degrees(),
            ),
            (
                "plots/command/yaw_rate_deg_s",
                row.yaw_rate_cmd_rad_s.to_degrees(),
            ),
        ];
        self.each(|s| {
            s.set_duration_secs("sim_time", t);
            s.log(
                "world/rover",
                &rerun::Transform3D::from_translation_mat3x3(p, m32),
            )?;
            s.log(
                "world/chase",
                &rerun::Transform3D::from_translation_mat3x3(p, yaw32),
            )?;
            for (name, v) in scalars {
                if v.is_finite() {
                    s.log(name, &rerun::Scalars::single(v))?;
                }
            }
            if let Some((name, done)) = &full {
                s.log(
                    name.as_str(),
                    &rerun::LineStrips3D::new([done.clone()])
                        .with_colors([rerun::Color::from_rgb(220, 30, 30)]),
                )?;
            }
            if log_path || full.is_some() {
                s.log(
                    "world/path",
                    &rerun::LineStrips3D::new([path.clone()])
                        .with_colors([rerun::Color::from_rgb(220, 30, 30)]),
                )?;
            }
            Ok(())
        })
    }

    fn try_frame(&mut self, fr: &FrameRecord<'_>) -> Result<()> {
        let cam = fr.camera;
        let k = &cam.intrinsics;
        let rot = cam.world_from_camera.matrix3;
        let m32 = glam::Mat3::from_cols(
            rot.x_axis.as_vec3(),
            rot.y_axis.as_vec3(),
            rot.z_axis.as_vec3(),
        );
        let tr = f32x3(cam.world_from_camera.translation);
        let pinhole = rerun::Pinhole::from_focal_length_and_resolution(
            [k.fx_px as f32, k.fy_px as f32],
            [k.width_px as f32, k.height_px as f32],
        )
        .with_image_plane_distance(1.0);
        // Frames are stored as JPEG (about a tenth of the raw size).
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 85)
            .encode_image(&fr.frame.gray)
            .context("cannot encode a camera frame")?;
        let img =
            rerun::EncodedImage::from_file_contents(jpeg).with_media_type(rerun::MediaType::JPEG);
        let mut strips = Vec::with_capacity(fr.rows.len());
        let mut classes = Vec::with_capacity(fr.rows.len());
        let cell_w = f64::from(k.width_px) / fr.grid_cols.max(1) as f64;
        for (r, term) in fr.rows.iter().zip(fr.terms) {
            let (s, c) = crate::report::figures::display_angle_rad(r).sin_cos();
            let half = crate::report::figures::SLOPE_LINE_HALF_CELLS * cell_w;
            let (du, dv) = (c * half, -s * half);
            strips.push(vec![
                [(r.u_px - du) as f32, (r.v_px - dv) as f32],
                [(r.u_px + du) as f32, (r.v_px + dv) as f32],
            ]);
            classes.push(rerun::components::ClassId::from(slope_class(term)));
        }
        // Frame means over the cells with a finite truth and a finite
        // estimate of the kind plotted.
        let deg = |v: f64| v.to_degrees();
        let used_rows = fr
            .rows
            .iter()
            .filter(|r| r.truth_rad.is_finite() && r.slope_rad.is_finite());
        let used = finite_mean(used_rows.clone().map(|r| deg(r.slope_rad)));
        let used_truth = finite_mean(used_rows.clone().map(|r| deg(r.truth_rad)));
        let used_err = finite_mean(used_rows.map(|r| deg(r.slope_rad - r.truth_rad)));
        let truth = finite_mean(fr.rows.iter().map(|r| deg(r.truth_rad)));
        let per_estimator: Vec<(Option<f64>, Option<f64>)> = ESTIMATORS
            .iter()
            .map(|(_, pick)| {
                let mean = finite_mean(fr.rows.iter().map(|r| deg(pick(r))));
                let err = finite_mean(
                    fr.rows
                        .iter()
                        .filter(|r| r.truth_rad.is_finite())
                        .map(|r| deg(pick(r) - r.truth_rad)),
                );
                (mean, err)
            })
            .collect();
        let t = fr.t_s;
        self.each(|s| {
            s.set_duration_secs("sim_time", t);
            s.log(
                "world/camera",
                &rerun::Transform3D::from_translation_mat3x3(tr, m32),
            )?;
            s.log("world/camera", &pinhole)?;
            s.log("world/camera", &img)?;
            s.log(
                "world/camera/slopes",
                &rerun::LineStrips2D::new(strips.clone())
                    .with_class_ids(classes.clone())
                    .with_radii([rerun::Radius::new_ui_points(2.0)]),
            )?;
            let scalar = |path: &str, v: Option<f64>| match v {
                Some(v) => s.log(path, &rerun::Scalars::single(v)),
                None => Ok(()),
            };
            scalar("plots/slope/estimate_deg", used)?;
            scalar("plots/slope/truth_deg", used_truth)?;
            scalar("plots/error/used_deg", used_err)?;
            scalar("plots/estimators/truth_deg", truth)?;
            for (i, (mean, err)) in per_estimator.iter().enumerate() {
                scalar(&estimator_path(i), *mean)?;
                scalar(&estimator_error_path(i), *err)?;
            }
            Ok(())
        })
    }

    /// Flushes every sink, closes them and gives the file its final name;
    /// errors name the problem.
    pub fn finish(self) -> Result<()> {
        let Recorder { streams, file, .. } = self;
        for s in &streams {
            s.flush_with_timeout(Duration::from_secs(10))
                .context("cannot flush the Rerun recording")?;
        }
        drop(streams);
        if let Some(f) = file {
            f.commit()?;
        }
        Ok(())
    }
}

/// The figures of an [`crate::closed_loop::stats::Accuracy`], named as in `summary.json`
/// (undefined ones left out).
fn accuracy_props(p: Props, a: &crate::closed_loop::stats::Accuracy) -> Props {
    p.count("n", a.n as u64)
        .maybe("error_mean_deg", a.error_mean_deg)
        .maybe("error_std_deg", a.error_std_deg)
        .maybe("correlation", a.correlation)
        .maybe("fit_slope", a.fit_slope)
        .maybe("fit_intercept_deg", a.fit_intercept_deg)
        .maybe("truth_min_deg", a.truth_min_deg)
        .maybe("truth_max_deg", a.truth_max_deg)
}

/// Logging errors are remembered, not allowed to change the run.
pub struct RecordingObserver {
    /// The recorder.
    pub recorder: Recorder,
    /// The first logging error, if any.
    pub error: Option<anyhow::Error>,
}

impl Observer for RecordingObserver {
    fn on_step(&mut self, row: &StepRow) {
        if self.error.is_none() {
            if let Err(e) = self.recorder.try_step(row) {
                self.error = Some(e);
            }
        }
    }
    fn on_frame(&mut self, frame: &FrameRecord<'_>) {
        if self.error.is_none() {
            if let Err(e) = self.recorder.try_frame(frame) {
                self.error = Some(e);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A local server that reads the client's first bytes and answers
    /// with `reply` (or, with `None`, says nothing and holds on).
    fn server(reply: Option<&'static [u8]>) -> std::net::SocketAddr {
        use std::io::{Read, Write};
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = l.local_addr().unwrap();
        std::thread::spawn(move || {
            if let Ok((mut c, _)) = l.accept() {
                let mut buf = [0u8; 33];
                let _ = c.read_exact(&mut buf);
                match reply {
                    Some(r) => {
                        let _ = c.write_all(r);
                    }
                    None => std::thread::sleep(Duration::from_secs(5)),
                }
            }
        });
        addr
    }

    #[test]
    fn only_a_server_that_answers_http2_counts_as_a_viewer() {
        let connect = |a| std::net::TcpStream::connect(a).unwrap();
        // A SETTINGS frame (type 4), as a gRPC server sends first.
        let h2 = server(Some(&[0, 0, 6, 4, 0, 0, 0, 0, 0, 0, 4, 0, 16, 0, 0]));
        assert!(answers_http2(connect(h2)));
        let h1 = server(Some(b"HTTP/1.0 400 Bad request\r\n\r\n"));
        assert!(!answers_http2(connect(h1)));
        let t = std::time::Instant::now();
        let silent = server(None);
        assert!(!answers_http2(connect(silent)));
        assert!(
            t.elapsed() < Duration::from_secs(4),
            "waited {:?}",
            t.elapsed()
        );
        // Nothing listening at all: refused by the connection itself.
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let e = check_listening(&format!("rerun+http://127.0.0.1:{port}/proxy")).unwrap_err();
        assert!(
            format!("{e:#}").contains("no Rerun viewer is listening"),
            "{e:#}"
        );
    }

    #[test]
    fn every_input_set_of_the_controller_has_its_own_class() {
        let c = nav::Controller::paper();
        let mut seen = Vec::new();
        for t in c.input_terms() {
            let id = slope_class(&t.name);
            let (_, label, term) = SLOPE_CLASSES
                .iter()
                .find(|(k, _, _)| *k == id)
                .expect("a class of SLOPE_CLASSES");
            // The label is the set's name, spaced; the colour is the set's.
            assert_eq!(label.replace(' ', ""), t.name, "class {id}");
            assert_eq!(
                crate::report::figures::term_rgb(term),
                crate::report::figures::term_rgb(&t.name)
            );
            seen.push(id);
        }
        seen.sort_unstable();
        assert_eq!(seen, [1, 2, 3, 4, 5], "the paper's five input sets");
        assert_eq!(slope_class(c.input_term(f64::NAN)), 6);
    }

    #[test]
    fn layout_ids_are_fixed_uuids() {
        let id = uuid_string(blueprint_uuid("2D/Legend"));
        assert!(id.starts_with("516d7265-636f-4072-"), "{id}");
        assert_eq!(id, uuid_string(blueprint_uuid("2D/Legend")));
        assert_ne!(id, uuid_string(blueprint_uuid("TextDocument/Legend")));
        // Variant bits 10xx in byte 8, as the viewer's parser wants.
        assert_eq!(blueprint_uuid("x")[8] & 0xc0, 0x80);
        let (a, cmd) = layout_messages("t").unwrap();
        let (b, _) = layout_messages("t").unwrap();
        assert!(cmd.make_active && cmd.make_default);
        // A viewport, three containers, nine views with their contents and
        // properties, the time panel: many messages, the same count twice.
        assert!(a.len() > 10, "{} messages", a.len());
        assert_eq!(a.len(), b.len());
    }
}
