//! Rows stream out of the closed loop as it runs, so memory does not grow
//! with the run: the kept rows are an even thinning of all rows, the
//! running statistics equal statistics over every row, the summary does not
//! depend on how many rows were kept, and the CSV files `sim run` streams
//! hold every row and agree with its summary.

use std::path::{Path, PathBuf};

use sim::closed_loop::{self, EstimateRow, Keep, RowSink, StepRow};
use sim::scenario::Override;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// Trial 4 on a small camera and slow: many frames, little CPU.
fn scenario(duration_s: f64) -> (sim::scenario::Scenario, worlds::World) {
    let sets: Vec<Override> = [
        format!("duration_s={duration_s}"),
        "camera.width_px=160".into(),
        "camera.height_px=120".into(),
        "rover.speed_m_s=0.1".into(),
    ]
    .iter()
    .map(|s| Override::parse(s).unwrap())
    .collect();
    sim::scenario::load_with(&repo().join("scenarios/trial4.toml"), &sets).expect("scenario")
}

/// Rows compared bit for bit (NaN fields compare equal to themselves).
fn same<T: std::fmt::Debug>(a: &[T], b: &[T]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| format!("{x:?}") == format!("{y:?}"))
}

/// A sink that keeps every row, as an independent record of the run.
#[derive(Default)]
struct All {
    steps: Vec<StepRow>,
    estimates: Vec<EstimateRow>,
}

impl RowSink for All {
    fn step(&mut self, row: &StepRow) -> anyhow::Result<()> {
        self.steps.push(*row);
        Ok(())
    }
    fn estimates(&mut self, rows: &[EstimateRow]) -> anyhow::Result<()> {
        self.estimates.extend_from_slice(rows);
        Ok(())
    }
}

#[test]
fn thinned_runs_keep_an_even_sample_and_the_same_summary() {
    let (sc, world) = scenario(30.0);
    let full = closed_loop::simulate(&sc, &world, &mut closed_loop::NoObserver).expect("run");
    let keep = Keep {
        max_steps: 100,
        max_estimates: 150,
    };
    let mut all = All::default();
    let mut tracks = world.tracks().clone();
    let thin = closed_loop::simulate_into(
        &sc,
        &world,
        &mut tracks,
        &mut closed_loop::NoObserver,
        &mut all,
        keep,
    )
    .expect("run");
    assert!(
        full.steps.len() > 4 * keep.max_steps,
        "{} steps",
        full.steps.len()
    );
    assert!(
        full.estimates.len() > 4 * keep.max_estimates,
        "{} estimates",
        full.estimates.len()
    );
    // The sink saw every row, in order, identical to the unthinned run's.
    assert!(same(&all.steps, &full.steps), "steps differ");
    assert!(same(&all.estimates, &full.estimates), "estimates differ");
    // The kept rows: every stride-th row from the first (and the last step).
    assert!(thin.steps.len() <= keep.max_steps + 1 && thin.estimates.len() <= keep.max_estimates);
    let every = |v: &[StepRow], k: usize| v.iter().step_by(k).copied().collect::<Vec<_>>();
    let mut want_steps = every(&full.steps, thin.steps_stride);
    if !(full.steps.len() - 1).is_multiple_of(thin.steps_stride) {
        want_steps.push(*full.steps.last().unwrap());
    }
    assert!(
        same(&thin.steps, &want_steps),
        "stride {}",
        thin.steps_stride
    );
    let want_est: Vec<EstimateRow> = full
        .estimates
        .iter()
        .step_by(thin.estimates_stride)
        .copied()
        .collect();
    assert!(
        same(&thin.estimates, &want_est),
        "stride {}",
        thin.estimates_stride
    );
    assert!(thin.steps_stride > 1 && thin.estimates_stride > 1);
    // The summary comes from statistics over every row: the same bytes.
    assert_eq!(
        sim::report::summary::summary(&sc, &thin).to_pretty(),
        sim::report::summary::summary(&sc, &full).to_pretty()
    );
    // And those statistics match an independent computation over all rows.
    let acc = closed_loop::stats::accuracy(
        full.estimates
            .iter()
            .map(|r| (r.truth_rad.to_degrees(), r.slope_rad.to_degrees())),
    );
    let got = thin.stats.used.finish();
    assert_eq!(got.n, acc.n);
    let close = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
        (a, b) => a.is_none() && b.is_none(),
    };
    assert!(
        close(got.correlation, acc.correlation),
        "{got:?} vs {acc:?}"
    );
    assert!(
        close(got.error_std_deg, acc.error_std_deg),
        "{got:?} vs {acc:?}"
    );
    let max_roll = full
        .steps
        .iter()
        .map(|r| r.state.roll_rad.to_degrees().abs())
        .fold(0.0, f64::max);
    assert_eq!(thin.stats.max_abs_roll_deg, max_roll);
    eprintln!(
        "{} steps kept {} (stride {}), {} estimates kept {} (stride {})",
        full.steps.len(),
        thin.steps.len(),
        thin.steps_stride,
        full.estimates.len(),
        thin.estimates.len(),
        thin.estimates_stride
    );
}

/// Parses one CSV column by header name.
fn column(text: &str, name: &str) -> Vec<f64> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap().parse().unwrap_or(f64::NAN))
        .collect()
}

#[test]
fn streamed_csv_files_hold_every_row_and_agree_with_the_summary() {
    let (sc, world) = scenario(20.0);
    let dir = std::env::temp_dir().join(format!("sim-streaming-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (res, summary) = sim::report::run_into(
        &sc,
        &world,
        &dir,
        &Default::default(),
        sim::report::Show::Quiet,
    )
    .expect("run");
    let path = std::fs::read_to_string(dir.join("path.csv")).unwrap();
    let est = std::fs::read_to_string(dir.join("estimates.csv")).unwrap();
    assert_eq!(path.lines().count() - 1, res.stats.steps);
    assert_eq!(est.lines().count() - 1, res.stats.estimates);
    assert!(
        res.stats.estimates > 500,
        "{} estimates",
        res.stats.estimates
    );
    // No temporary file is left once the run has ended.
    for f in std::fs::read_dir(&dir).unwrap() {
        let name = f.unwrap().file_name();
        assert!(
            !name.to_string_lossy().ends_with(".tmp"),
            "{name:?} left behind"
        );
    }
    let (t, e) = (column(&est, "truth_deg"), column(&est, "slope_deg"));
    let acc = closed_loop::stats::accuracy(t.into_iter().zip(e));
    let s = &summary.accuracy;
    assert_eq!(s.n, acc.n);
    for (key, got, want) in [
        ("correlation", s.correlation, acc.correlation),
        ("fit_slope", s.fit_slope, acc.fit_slope),
        ("error_mean_deg", s.error_mean_deg, acc.error_mean_deg),
        ("error_std_deg", s.error_std_deg, acc.error_std_deg),
    ] {
        let (got, want) = (got.unwrap(), want.unwrap());
        assert!(
            (got - want).abs() <= 1e-9 * (1.0 + want.abs()),
            "{key}: {got} vs {want}"
        );
    }
    let roll = column(&path, "roll_deg")
        .into_iter()
        .map(f64::abs)
        .fold(0.0, f64::max);
    assert_eq!(summary.max_abs_roll_deg, roll);
}
