//! Developer tool: the vanishing estimator's azimuth fit against the whole
//! pipeline, for instruction-counting profilers (`valgrind --tool=callgrind`)
//! when wall-clock timing is too noisy. Runs the pipeline on
//! `vision::bench_frame()` once per rep and then the fit (with the fusion
//! over frames and one slope per cell) on that frame's cells, as the closed
//! loop does: fitted under both premises, level ground and the rover's own
//! plane (`fit_band_azimuth_level_or_rover_plane`).
//! `cargo run -p vision --release --example vanishing_cost -- [REPS]`;
//! compare the inclusive counts of `vision::estimate` and
//! `vanishing_cost::vanishing_step`.

use vision::perspective::{perspective_slope_known_stripe_rad, CameraModel, PerspectiveParams};
use vision::vanishing::{
    fit_band_azimuth_level_or_rover_plane, AzimuthTracker, BandLine, VanishingParams,
};

#[inline(never)]
fn vanishing_step(
    cam: &CameraModel,
    ground: &CameraModel,
    lines: &[BandLine],
    tracker: &mut AzimuthTracker,
) -> usize {
    let fit =
        fit_band_azimuth_level_or_rover_plane(cam, ground, lines, &VanishingParams::default());
    let pparams = PerspectiveParams::default();
    tracker.update(fit.as_ref(), 0.3).map_or(0, |az| {
        lines
            .iter()
            .filter(|l| {
                perspective_slope_known_stripe_rad(cam, l.u_px, l.v_px, l.angle_rad, az, &pparams)
                    .is_some()
            })
            .count()
    })
}

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(5);
    let params = vision::EstimatorParams::default();
    let img = vision::bench_frame();
    let cam = CameraModel::from_attitude(554.3, 554.3, 320.0, 240.0, 0.35, 0.02, -0.01);
    let ground = CameraModel::from_attitude(554.3, 554.3, 320.0, 240.0, 0.35, 0.0, 0.0);
    let mut tracker = AzimuthTracker::new(Default::default());
    let (mut cells, mut slopes) = (0, 0);
    for _ in 0..reps {
        let est = vision::estimate(&img, &params);
        let lines: Vec<BandLine> = est
            .cells
            .iter()
            .map(|c| BandLine {
                u_px: c.u_px,
                v_px: c.v_px,
                angle_rad: c.angle_rad,
                weight: c.confidence,
            })
            .collect();
        cells += lines.len();
        slopes += vanishing_step(&cam, &ground, &lines, &mut tracker);
    }
    println!("{cells} lines, {slopes} slopes over {reps} runs");
}
