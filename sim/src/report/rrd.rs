//! Rerun recording of a run: an [`Observer`] that logs the world, the rover,
//! its camera and the slope estimates over a `sim_time` timeline.
//!
//! What a user opening the recording sees (entity paths):
//! - `world/terrain`: the heightfield as a static mesh, coloured by height;
//! - `world/rover`: the rover pose (world_from_rover) and a box for its body;
//! - `world/path`: the latest stretch of the path driven (up to
//!   [`PATH_CHUNK_POINTS`] points, logged every fifth step); the stretches
//!   before it, once full, as `world/path/<k>` (k = 0, 1, …), each logged
//!   once, so a recording grows linearly with the run;
//! - `world/camera`: the camera pose and pinhole, with each processed frame;
//!   `world/camera/slopes`: one line per cell estimate, coloured by the fuzzy
//!   set of its slope (red/orange = positive steep/sloped, grey = flat,
//!   light/dark blue = negative sloped/steep);
//! - `plots/...`: roll, pitch, yaw-rate command, and the frame's mean estimate
//!   against mean ground truth.
//!
//! A default layout (blueprint) shows the 3-D world, the camera view and the
//! plots side by side. Sinks: an `.rrd` file, and optionally a live viewer
//! (spawned, or connected to over gRPC). The recorder only reads run data: it
//! cannot change a run.

use std::time::Duration;

use anyhow::{bail, Context, Result};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, Horizontal, Spatial2DView, Spatial3DView, TimeSeriesView,
    Vertical,
};
use rerun::RecordingStream;

use crate::closed_loop::{FrameRecord, Observer, StepRow};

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
    for a in &addrs {
        if std::net::TcpStream::connect_timeout(a, Duration::from_secs(2)).is_ok() {
            return Ok(());
        }
    }
    bail!("--connect {url}: no Rerun viewer is listening at {hostport} (start one with `rerun`, or use --spawn)")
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

/// The recorder.
pub struct Recorder {
    streams: Vec<RecordingStream>,
    /// The path's latest stretch.
    path: Vec<[f32; 3]>,
    /// Full stretches logged so far.
    path_chunks: usize,
    step: usize,
}

impl Recorder {
    /// Opens the sinks and logs the static scene (terrain, rover body,
    /// layout). Returns `None` when no sink is requested.
    pub fn open(sinks: &Sinks, app: &str, world: &worlds::World) -> Result<Option<Recorder>> {
        let mut streams = Vec::new();
        let id = app.to_owned();
        if let Some(url) = &sinks.connect {
            check_listening(url)?;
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
            let s = rerun::RecordingStreamBuilder::new("sim")
                .recording_id(id.clone())
                .batcher_config(FILE_BATCHER)
                .save(p)
                .with_context(|| format!("cannot open recording {}", p.display()))?;
            streams.push(s);
        }
        if let Some(url) = &sinks.connect {
            let s = rerun::RecordingStreamBuilder::new("sim")
                .recording_id(id.clone())
                .connect_grpc_opts(url.clone())
                .with_context(|| format!("--connect {url}"))?;
            streams.push(s);
        }
        if sinks.spawn {
            let opts = rerun::SpawnOptions {
                extra_args: vec!["--bind".into(), "127.0.0.1".into()],
                ..Default::default()
            };
            let s = rerun::RecordingStreamBuilder::new("sim")
                .recording_id(id.clone())
                .spawn_opts(&opts)
                .context(
                    "--spawn: cannot start the Rerun viewer (is `rerun` on PATH? see README)",
                )?;
            streams.push(s);
        }
        if streams.is_empty() {
            return Ok(None);
        }
        let r = Recorder {
            streams,
            path: Vec::new(),
            path_chunks: 0,
            step: 0,
        };
        r.log_static(world)?;
        Ok(Some(r))
    }

    fn each(&self, f: impl Fn(&RecordingStream) -> rerun::RecordingStreamResult<()>) -> Result<()> {
        for s in &self.streams {
            f(s).context("rerun logging failed")?;
        }
        Ok(())
    }

    fn log_static(&self, world: &worlds::World) -> Result<()> {
        let blueprint = Blueprint::new(Horizontal::new([
            Spatial3DView::new("World").with_origin("world").into(),
            Vertical::new([
                Spatial2DView::new("Camera")
                    .with_origin("world/camera")
                    .into(),
                TimeSeriesView::new("Attitude and command")
                    .with_origin("plots/attitude")
                    .into(),
                TimeSeriesView::new("Estimate vs ground truth")
                    .with_origin("plots/slope")
                    .into(),
            ])
            .into(),
        ]));
        for s in &self.streams {
            blueprint
                .send(s, BlueprintActivation::default())
                .context("cannot send the Rerun layout")?;
        }
        let mesh = terrain_mesh(world, 60_000);
        self.each(|s| {
            s.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
            s.log_static("world/terrain", &mesh)?;
            s.log_static(
                "world/rover/body",
                &rerun::Boxes3D::from_centers_and_half_sizes([[0.0, 0.0, 0.35]], [[0.6, 0.4, 0.3]])
                    .with_colors([rerun::Color::from_rgb(230, 120, 20)]),
            )
        })
    }
}

/// The terrain as a mesh with at most about `max_vertices` vertices.
fn terrain_mesh(world: &worlds::World, max_vertices: usize) -> rerun::Mesh3D {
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
    let span = (zmax - zmin).max(1e-6);
    let colors: Vec<rerun::Color> = pos
        .iter()
        .map(|p| {
            let t = ((f64::from(p[2]) - zmin) / span) as f32;
            let c = |a: f32, b: f32| (a + (b - a) * t) as u8;
            rerun::Color::from_rgb(c(235.0, 150.0), c(240.0, 160.0), c(250.0, 200.0))
        })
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
    rerun::Mesh3D::new(pos)
        .with_triangle_indices(tris)
        .with_vertex_colors(colors)
}

/// Colour of a fuzzy input set, for slope lines (see [`crate::report::figures::term_rgb`]).
pub fn term_color(term: &str) -> rerun::Color {
    let [r, g, b] = crate::report::figures::term_rgb(term);
    rerun::Color::from_rgb(r, g, b)
}

fn f32x3(v: glam::DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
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
        self.each(|s| {
            s.set_duration_secs("sim_time", t);
            s.log(
                "world/rover",
                &rerun::Transform3D::from_translation_mat3x3(p, m32),
            )?;
            s.log(
                "plots/attitude/roll_deg",
                &rerun::Scalars::single(st.roll_rad.to_degrees()),
            )?;
            s.log(
                "plots/attitude/pitch_deg",
                &rerun::Scalars::single(st.pitch_rad.to_degrees()),
            )?;
            s.log(
                "plots/attitude/yaw_rate_cmd_deg_s",
                &rerun::Scalars::single(row.yaw_rate_cmd_rad_s.to_degrees()),
            )?;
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
        let mut colors = Vec::with_capacity(fr.rows.len());
        let cell_w = f64::from(k.width_px) / fr.grid_cols.max(1) as f64;
        for (r, term) in fr.rows.iter().zip(fr.terms) {
            let (s, c) = crate::report::figures::display_angle_rad(r).sin_cos();
            let half = crate::report::figures::SLOPE_LINE_HALF_CELLS * cell_w;
            let (du, dv) = (c * half, -s * half);
            strips.push(vec![
                [(r.u_px - du) as f32, (r.v_px - dv) as f32],
                [(r.u_px + du) as f32, (r.v_px + dv) as f32],
            ]);
            colors.push(term_color(term));
        }
        let (mut se, mut st, mut n) = (0.0, 0.0, 0usize);
        for r in fr.rows {
            if r.truth_rad.is_finite() && r.slope_rad.is_finite() {
                se += r.slope_rad.to_degrees();
                st += r.truth_rad.to_degrees();
                n += 1;
            }
        }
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
                    .with_colors(colors.clone())
                    .with_radii([rerun::Radius::new_ui_points(2.0)]),
            )?;
            if n > 0 {
                s.log(
                    "plots/slope/estimate_deg",
                    &rerun::Scalars::single(se / n as f64),
                )?;
                s.log(
                    "plots/slope/truth_deg",
                    &rerun::Scalars::single(st / n as f64),
                )?;
            }
            Ok(())
        })
    }

    /// Flushes every sink; errors name the problem.
    pub fn finish(self) -> Result<()> {
        for s in &self.streams {
            s.flush_with_timeout(Duration::from_secs(10))
                .context("cannot flush the Rerun recording")?;
        }
        Ok(())
    }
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
