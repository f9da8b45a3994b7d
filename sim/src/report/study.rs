//! The accuracy study: how the paper's estimator (image angle minus roll),
//! the perspective estimator (bands assumed across the view), the
//! known-bands estimator (perspective with the bands' known azimuth and the
//! measured heading; every variant gets the true azimuth of its texture) and
//! the vanishing estimator (the bands' azimuth found in the frame) err
//! against ground truth, and where each breaks.
//!
//! Input: a base scenario (the scripted traverse) and a winding scripted
//! drive. The study runs the base as is and under sweeps of one factor at a
//! time: roll-sensor noise, pixel noise, and the striation direction
//! relative to the rover's heading; and the winding drive with its bands
//! turned by 0-75° (the heading study), whose estimates it also pools by the
//! rover's true heading offset from across the bands; and a drive over two
//! band families, told one family and told both (the second azimuth for
//! `bands`, two vanishing points for `vanishing`). From the
//! estimates it tabulates error by slope magnitude, by image row (distance)
//! and by each swept factor. Output, in `dir`: `study.md` (tables and
//! findings) and PNG plots. Runs are independent and go in parallel; each is
//! deterministic, so the study regenerates bit for bit.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Context, Result};
use rayon::prelude::*;

use crate::closed_loop::stats::Accuracy;
use crate::closed_loop::{self, EstimateRow, RunResult};
use crate::closed_loop::{Pick, ESTIMATORS};
use crate::report::plot::{self, Series, Style, PALETTE};
use crate::scenario::Scenario;

/// Number of estimators compared.
const N_EST: usize = ESTIMATORS.len();

fn acc(rows: &[&EstimateRow], pick: Pick) -> Accuracy {
    crate::report::summary::accuracy_of(rows.iter().copied(), pick)
}

/// Accuracy of every estimator on the same rows.
fn accs(rows: &[&EstimateRow]) -> [Accuracy; N_EST] {
    ESTIMATORS.map(|(_, pick)| acc(rows, pick))
}

fn fmt(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into())
}

/// One variant of the base scenario.
struct Variant {
    factor: &'static str,
    value: f64,
    scenario: Scenario,
}

fn run_variant(v: &Variant, bar: Option<&indicatif::ProgressBar>) -> Result<RunResult> {
    let world = worlds::World::new(v.scenario.world.clone()).context("study world")?;
    let run = match bar {
        Some(b) => closed_loop::simulate(&v.scenario, &world, &mut super::Progress::into_shared(b)),
        None => closed_loop::simulate(&v.scenario, &world, &mut closed_loop::NoObserver),
    };
    run.with_context(|| format!("study run {}={}", v.factor, v.value))
}

/// Rows of a result that have ground truth.
fn truthful(res: &RunResult) -> Vec<&EstimateRow> {
    res.estimates
        .iter()
        .filter(|r| r.truth_rad.is_finite())
        .collect()
}

/// Error std (and mean) per estimator for rows grouped by `key`.
fn by_bins(
    rows: &[&EstimateRow],
    key: impl Fn(&EstimateRow) -> Option<f64>,
    edges: &[f64],
) -> Vec<(f64, [Accuracy; N_EST])> {
    let mut out = Vec::new();
    for w in edges.windows(2) {
        let sel: Vec<&EstimateRow> = rows
            .iter()
            .copied()
            .filter(|r| key(r).is_some_and(|k| k >= w[0] && k < w[1]))
            .collect();
        if sel.len() < 5 {
            continue;
        }
        out.push((0.5 * (w[0] + w[1]), accs(&sel)));
    }
    out
}

fn table(md: &mut String, title: &str, unit: &str, rows: &[(f64, [Accuracy; N_EST])]) {
    let _ = writeln!(md, "\n### {title}\n");
    let mut head = format!("| {} |", unit.replace('|', "\\|"));
    let mut rule = String::from("| --- |");
    for (name, _) in ESTIMATORS {
        let _ = write!(head, " {name} n | {name} mean | {name} std | {name} fit |");
        rule.push_str(" --- | --- | --- | --- |");
    }
    let _ = writeln!(md, "{head}\n{rule}");
    for (x, accs) in rows {
        let _ = write!(md, "| {x:.2} |");
        for a in accs {
            let _ = write!(
                md,
                " {} | {} | {} | {} |",
                a.n,
                fmt(a.error_mean_deg),
                fmt(a.error_std_deg),
                fmt(a.fit_slope)
            );
        }
        md.push('\n');
    }
}

/// The fewest estimates in a bin for its error std to be plotted (the
/// tables give every bin).
const MIN_PLOTTED_N: usize = 5;

fn plot_std(
    dir: &Path,
    file: &str,
    title: &str,
    x_label: &str,
    rows: &[(f64, [Accuracy; N_EST])],
) -> Result<()> {
    let series: Vec<Series> = (0..N_EST)
        .map(|i| Series {
            label: format!("{} estimator", ESTIMATORS[i].0),
            color: PALETTE[i],
            points: rows
                .iter()
                // A spread needs a few samples: bins with fewer are left out.
                .filter(|(_, a)| a[i].n >= MIN_PLOTTED_N)
                .filter_map(|(x, a)| a[i].error_std_deg.map(|s| [*x, s]))
                .collect(),
            style: Style::LinePoints,
        })
        .collect();
    let png = plot::xy_png(
        &series,
        title,
        x_label,
        "error std (deg)",
        None,
        None,
        (800, 500),
    )
    .with_context(|| file.to_owned())?;
    crate::report::output::write_atomic(&dir.join(file), &png)
}

/// The bands' direction across which a rover heading counts as offset 0.
fn across_bands_rad(sc: &Scenario) -> f64 {
    (sc.world.texture.stripe_direction_deg - 90.0).to_radians()
}

/// The true heading of the rover relative to across-the-bands, folded into
/// [0°, 90°] (bands are undirected), for each estimate row of a run.
fn heading_offsets_deg(res: &RunResult, across_rad: f64) -> Vec<f64> {
    res.estimates
        .iter()
        .map(|r| {
            let step = res
                .steps
                .binary_search_by(|s| s.t_s.total_cmp(&r.t_s))
                .map(|i| res.steps[i].state.heading_rad)
                .unwrap_or(f64::NAN);
            let d = (step - across_rad).rem_euclid(std::f64::consts::PI);
            d.min(std::f64::consts::PI - d).to_degrees()
        })
        .collect()
}

/// Error of the vanishing estimator's world band azimuth, degrees, one value
/// per frame that had one.
fn azimuth_errors_deg(res: &RunResult, stripe_rad: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut last_frame = usize::MAX;
    for r in &res.estimates {
        if r.frame == last_frame || !r.vanishing_azimuth_rad.is_finite() {
            continue;
        }
        last_frame = r.frame;
        let d = (r.vanishing_azimuth_rad - stripe_rad + std::f64::consts::FRAC_PI_2)
            .rem_euclid(std::f64::consts::PI)
            - std::f64::consts::FRAC_PI_2;
        out.push(d.to_degrees());
    }
    out
}

/// Mean and standard deviation (population) of a sample; NaN when empty.
fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
    (m, var.sqrt())
}

/// The header and rule of a table whose leading columns are `lead` (e.g.
/// `"| turn deg |"`, rule `"| --- |"`) followed by n, r, fit, mean and std
/// of every estimator.
fn accuracy_head(lead: &str, lead_rule: &str) -> (String, String) {
    let (mut head, mut rule) = (lead.to_owned(), lead_rule.to_owned());
    for (name, _) in ESTIMATORS {
        let _ = write!(head, " {name} n | r | fit | mean | std |");
        rule.push_str(" --- | --- | --- | --- | --- |");
    }
    (head, rule)
}

/// The n, r, fit, mean and std cells of every estimator on `rows`.
fn accuracy_cells(md: &mut String, rows: &[&EstimateRow]) {
    for (_, pick) in ESTIMATORS {
        let a = acc(rows, pick);
        let _ = write!(
            md,
            " {} | {} | {} | {} | {} |",
            a.n,
            fmt(a.correlation),
            fmt(a.fit_slope),
            fmt(a.error_mean_deg),
            fmt(a.error_std_deg)
        );
    }
}

/// A run's estimate rows with ground truth, each with its heading offset
/// (`offsets_deg`, one per estimate row, from [`heading_offsets_deg`]).
fn rows_with_offsets<'a>(res: &'a RunResult, offsets_deg: &[f64]) -> Vec<(f64, &'a EstimateRow)> {
    offsets_deg
        .iter()
        .copied()
        .zip(&res.estimates)
        .filter(|(o, r)| o.is_finite() && r.truth_rad.is_finite())
        .collect()
}

/// Accuracy per heading-offset bin with at least 5 rows: bins 15° wide,
/// centred on 0, 15, ..., 90 degrees (the first and last halved).
fn offset_bins(rows: &[(f64, &EstimateRow)]) -> Vec<(f64, [Accuracy; N_EST])> {
    let edges = [0.0, 7.5, 22.5, 37.5, 52.5, 67.5, 82.5, 90.01];
    let mut bins = Vec::new();
    for w in edges.windows(2) {
        let sel: Vec<&EstimateRow> = rows
            .iter()
            .filter(|(o, _)| *o >= w[0] && *o < w[1])
            .map(|(_, r)| *r)
            .collect();
        if sel.len() >= 5 {
            let centre = if w[0] == 0.0 {
                0.0
            } else {
                (0.5 * (w[0] + w[1])).min(90.0)
            };
            bins.push((centre, accs(&sel)));
        }
    }
    bins
}

/// The heading study: the winding drive with the bands turned by 0-75°, so
/// that the drive's headings sweep across the bands' direction; tables per
/// turn and, pooled over all runs, error against the true heading offset.
fn heading_study(
    md: &mut String,
    dir: &Path,
    winding: &Path,
    variants: &[Variant],
    results: &[RunResult],
) -> Result<()> {
    let _ = writeln!(
        md,
        "\n## Heading study: the winding drive with the bands turned\n\n\
         Scenario `{}` (the drive's own heading range from across the bands is \
         the `heading` column of the row with `turn` 0). Each run \
         turns the bands by `turn`; `heading` is the range of the rover's true \
         heading offset from across the bands (folded into 0-90°). `az err` is the \
         vanishing estimator's fitted world band azimuth minus the true one, per \
         frame with a fit (mean ± std, and the fraction of frames with an azimuth).\n",
        winding.display()
    );
    let (head, rule) = accuracy_head("| turn deg | heading deg |", "| --- | --- |");
    let _ = writeln!(md, "{head} az err deg | az frames |\n{rule} --- | --- |");
    let mut pooled: Vec<(f64, &EstimateRow)> = Vec::new();
    for (v, res) in variants.iter().zip(results) {
        if v.factor != "heading_turn_deg" {
            continue;
        }
        let offs = heading_offsets_deg(res, across_bands_rad(&v.scenario));
        let (lo, hi) = offs
            .iter()
            .filter(|o| o.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &o| {
                (a.min(o), b.max(o))
            });
        let _ = write!(md, "| {:.0} | {lo:.0}-{hi:.0} |", v.value);
        accuracy_cells(md, &truthful(res));
        let az = azimuth_errors_deg(
            res,
            v.scenario.world.texture.stripe_direction_deg.to_radians(),
        );
        let (m, sd) = mean_std(&az);
        let _ = writeln!(
            md,
            " {m:.2} ± {sd:.2} | {:.2} |",
            az.len() as f64 / res.frames.max(1) as f64
        );
        pooled.extend(rows_with_offsets(res, &offs));
    }
    let bins = offset_bins(&pooled);
    let _ = writeln!(
        md,
        "\nPooled over the turned runs, by the true heading offset from across \
         the bands (bins 15° wide; 0 = across, 90 = along the bands):"
    );
    table(md, "Error by true heading offset", "offset deg", &bins);
    for (file, what, get) in [
        (
            "heading_error_mean.png",
            "error mean (deg)",
            (|a: &Accuracy| a.error_mean_deg) as fn(&Accuracy) -> Option<f64>,
        ),
        (
            "heading_error_std.png",
            "error std (deg)",
            |a: &Accuracy| a.error_std_deg,
        ),
    ] {
        let series: Vec<Series> = (0..N_EST)
            .map(|i| Series {
                label: format!("{} estimator", ESTIMATORS[i].0),
                color: PALETTE[i],
                points: bins
                    .iter()
                    .filter_map(|(x, a)| get(&a[i]).map(|s| [*x, s]))
                    .collect(),
                style: Style::LinePoints,
            })
            .collect();
        let png = plot::xy_png(
            &series,
            &format!("Winding drive: {what} vs true heading offset from across the bands"),
            "true heading offset from across the bands (deg)",
            what,
            Some((0.0, 90.0)),
            None,
            (800, 500),
        )
        .with_context(|| file.to_owned())?;
        crate::report::output::write_atomic(&dir.join(file), &png)?;
    }
    Ok(())
}

/// The two-band-family drive, told one family and told both: accuracy of
/// every estimator, and of each run by the true heading offset from across
/// the first family.
fn crossed_study(md: &mut String, crossed: &Path, variants: &[Variant], results: &[RunResult]) {
    let runs: Vec<(&Variant, &RunResult)> = variants
        .iter()
        .zip(results)
        .filter(|(v, _)| v.factor == "band_families")
        .collect();
    let Some((first, _)) = runs.first() else {
        return;
    };
    let tex = &first.scenario.world.texture;
    let _ = writeln!(
        md,
        "\n## Two band families\n\n\
         Scenario `{}`: a drive over two band families (first \
         family {:.0}°, second {:.0}°). `families` is what the estimators are told \
         or look for: 1, the first family's azimuth (`bands`) and one vanishing \
         point (`vanishing`); 2, both azimuths (`vision.second_striation_azimuth_deg`) \
         and two vanishing points (`vision.vanishing_families = 2`). `paper` and \
         `perspective` assume one family either way.\n",
        crossed.display(),
        tex.stripe_direction_deg,
        tex.second_stripe_direction_deg.unwrap_or(f64::NAN),
    );
    let (head, rule) = accuracy_head("| families |", "| --- |");
    let _ = writeln!(md, "{head}\n{rule}");
    for (v, res) in &runs {
        let _ = write!(md, "| {:.0} |", v.value);
        accuracy_cells(md, &truthful(res));
        md.push('\n');
    }
    for (v, res) in &runs {
        let offs = heading_offsets_deg(res, across_bands_rad(&v.scenario));
        let bins = offset_bins(&rows_with_offsets(res, &offs));
        table(
            md,
            &format!(
                "Told {} famil{}: error by true heading offset from across the first family (bins as in the heading study)",
                v.value,
                if v.value == 1.0 { "y" } else { "ies" }
            ),
            "offset deg",
            &bins,
        );
    }
}

/// Runs the whole study from `scenario` (the heading study from `winding`,
/// the two-band-family drive from `crossed`) into `dir`.
pub fn run_study(scenario: &Path, winding: &Path, crossed: &Path, dir: &Path) -> Result<()> {
    let (base, _) = crate::scenario::load(scenario)?;
    let (wind, _) = crate::scenario::load(winding)?;
    let (cross, _) = crate::scenario::load(crossed)?;
    let tex = &cross.world.texture;
    let Some(second_deg) = tex.second_stripe_direction_deg else {
        bail!(
            "{}: the two-band-family drive needs a world with a second band family \
             (`texture.second_stripe_direction_deg`; world `{}`)",
            crossed.display(),
            cross.world_path.display()
        );
    };
    // Told both families, `bands` needs them as far apart as a scenario's
    // `vision.second_striation_azimuth_deg` must be.
    let apart = (second_deg - tex.stripe_direction_deg).rem_euclid(180.0);
    let min_deg = vision::crossed::CrossedParams::default()
        .min_family_angle_rad
        .to_degrees();
    if apart.min(180.0 - apart) < min_deg {
        bail!(
            "{}: the two band families of world `{}` are {:.1} degrees apart (mod 180); \
             told both, the estimators need at least {min_deg:.0}",
            crossed.display(),
            cross.world_path.display(),
            apart.min(180.0 - apart)
        );
    }
    let existed = dir.exists();
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let written = write_study(&base, &wind, &cross, (scenario, winding, crossed), dir);
    if written.is_err() && !existed {
        // Leave no empty folder behind a study that wrote nothing.
        let _ = std::fs::remove_dir(dir);
    }
    written
}

/// [`run_study`] into an existing `dir`.
fn write_study(
    base: &Scenario,
    wind: &Scenario,
    cross: &Scenario,
    (scenario, winding, crossed): (&Path, &Path, &Path),
    dir: &Path,
) -> Result<()> {
    let mut variants = vec![Variant {
        factor: "base",
        value: 0.0,
        scenario: base.clone(),
    }];
    for s in [0.0, 0.5, 1.0, 2.0, 4.0] {
        let mut sc = base.clone();
        sc.sensor.roll_noise_std_deg = s;
        sc.sensor.pitch_noise_std_deg = s;
        variants.push(Variant {
            factor: "attitude_noise_std_deg",
            value: s,
            scenario: sc,
        });
    }
    for s in [0.0, 4.0, 8.0, 16.0, 32.0] {
        let mut sc = base.clone();
        sc.camera.pixel_noise_std = s;
        variants.push(Variant {
            factor: "pixel_noise_std",
            value: s,
            scenario: sc,
        });
    }
    for d in [0.0, 10.0, 20.0, 30.0, 45.0, 60.0] {
        let mut sc = base.clone();
        sc.world.texture.stripe_direction_deg = base.world.texture.stripe_direction_deg + d;
        variants.push(Variant {
            factor: "stripe_rotation_deg",
            value: d,
            scenario: sc,
        });
    }
    for d in [0.0, 15.0, 30.0, 45.0, 60.0, 75.0] {
        let mut sc = wind.clone();
        sc.world.texture.stripe_direction_deg = wind.world.texture.stripe_direction_deg + d;
        variants.push(Variant {
            factor: "heading_turn_deg",
            value: d,
            scenario: sc,
        });
    }
    for families in [1, 2] {
        let mut sc = cross.clone();
        sc.vision.vanishing_families = families;
        sc.vision.second_striation_azimuth_deg = if families == 2 {
            sc.world.texture.second_stripe_direction_deg
        } else {
            None
        };
        variants.push(Variant {
            factor: "band_families",
            value: families as f64,
            scenario: sc,
        });
    }
    // The operator knows the bands' azimuth (the prevailing wind), also
    // where the sweep turns the bands away from the traverse's heading.
    for v in &mut variants {
        v.scenario.vision.striation_azimuth_deg =
            Some(v.scenario.world.texture.stripe_direction_deg);
    }
    let total_s: f64 = variants.iter().map(|v| v.scenario.duration_s.ceil()).sum();
    let bar = super::shared_bar("study", total_s);
    let results: Vec<RunResult> = variants
        .par_iter()
        .map(|v| run_variant(v, bar.as_ref()))
        .collect::<Result<_>>()?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    // Every table and plot needs estimates with ground truth; a base that
    // gives none (the `truth` estimator, a rover that tips at once, an
    // untextured world) would fail at the first plot with no reason given.
    for (v, res) in variants.iter().zip(&results) {
        if accs(&truthful(res)).iter().all(|a| a.n == 0) {
            bail!(
                "{}: study run {} = {} gave no slope estimates with ground truth \
                 (estimator `{}`, outcome `{}`, {} frames): the study needs a vision \
                 estimator on a run that sees textured ground",
                v.scenario.path.display(),
                v.factor,
                v.value,
                v.scenario.vision.estimator.name(),
                res.outcome.as_str(),
                res.frames
            );
        }
    }

    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Accuracy study: paper, perspective, known-bands and vanishing estimators\n"
    );
    let _ = writeln!(
        md,
        "Regenerate with `cargo run --release -- study {} --scenario {} --winding {} --crossed {}`. \
         Errors are estimate minus ground truth in degrees; `fit` is the least-squares \
         slope of estimate on truth (1 = no systematic under-estimate).",
        dir.display(),
        scenario.display(),
        winding.display(),
        crossed.display()
    );
    let base_rows = truthful(&results[0]);
    let _ = writeln!(md, "\n## Base traverse\n");
    let _ = writeln!(
        md,
        "| estimator | n | r | fit slope | error mean | error std | truth range |"
    );
    let _ = writeln!(md, "| --- | --- | --- | --- | --- | --- | --- |");
    for (name, pick) in ESTIMATORS {
        let a = acc(&base_rows, pick);
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {} | {} | {} | {} to {} |",
            a.n,
            fmt(a.correlation),
            fmt(a.fit_slope),
            fmt(a.error_mean_deg),
            fmt(a.error_std_deg),
            fmt(a.truth_min_deg),
            fmt(a.truth_max_deg)
        );
    }
    // Fig. 5 for every estimator on the base traverse.
    for (name, pick) in ESTIMATORS {
        let mut rows: Vec<EstimateRow> = base_rows.iter().map(|r| **r).collect();
        for r in &mut rows {
            r.slope_rad = pick(r);
        }
        if let Some(png) = crate::report::figures::scatter_png(
            &rows,
            &format!("{name} estimator vs ground truth"),
        )? {
            crate::report::output::write_atomic(&dir.join(format!("scatter_{name}.png")), &png)?;
        } else {
            // No spread to plot: an earlier study's figure must not stay.
            crate::report::output::remove_if_present(&dir.join(format!("scatter_{name}.png")))?;
        }
    }

    let mag = by_bins(
        &base_rows,
        |r| Some(r.truth_rad.to_degrees().abs()),
        &[0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 13.0, 16.0, 20.0, 25.0, 30.0],
    );
    table(
        &mut md,
        "Error by slope magnitude |truth|",
        "|truth| deg",
        &mag,
    );
    plot_std(
        dir,
        "error_by_slope.png",
        "Error by slope magnitude",
        "|ground truth slope| (deg)",
        &mag,
    )?;
    let edges: Vec<f64> = (0..=base.vision.grid_rows)
        .map(|r| r as f64 - 0.5)
        .collect();
    let rows_ = by_bins(&base_rows, |r| Some(r.row as f64), &edges);
    table(&mut md, "Error by grid row (0 = top, far)", "row", &rows_);
    plot_std(
        dir,
        "error_by_row.png",
        "Error by image row (0 = far)",
        "grid row",
        &rows_,
    )?;
    let range = by_bins(
        &base_rows,
        |r| Some(r.range_m),
        &[0.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 20.0, 40.0],
    );
    table(
        &mut md,
        "Error by distance to the ground point",
        "range m",
        &range,
    );

    for factor in [
        "attitude_noise_std_deg",
        "pixel_noise_std",
        "stripe_rotation_deg",
    ] {
        let mut pts = Vec::new();
        for (v, res) in variants.iter().zip(&results) {
            if v.factor == factor {
                let rows = truthful(res);
                pts.push((v.value, accs(&rows)));
            }
        }
        table(&mut md, &format!("Sweep: {factor}"), factor, &pts);
        plot_std(
            dir,
            &format!("sweep_{factor}.png"),
            &format!("Error std vs {factor}"),
            factor,
            &pts,
        )?;
    }
    heading_study(&mut md, dir, winding, &variants, &results)?;
    crossed_study(&mut md, crossed, &variants, &results);
    let _ = writeln!(
        md,
        "\n## Findings\n\n{}",
        findings(&mag, &variants, &results)
    );
    crate::report::output::write_atomic(&dir.join("study.md"), md.as_bytes())?;
    eprintln!("study written to {}", dir.join("study.md").display());
    Ok(())
}

/// Plain-language findings computed from the numbers (where each breaks).
fn findings(
    mag: &[(f64, [Accuracy; N_EST])],
    variants: &[Variant],
    results: &[RunResult],
) -> String {
    let mut s = String::new();
    let worst = |i: usize| {
        mag.iter()
            .filter_map(|(x, a)| a[i].error_std_deg.map(|e| (*x, e)))
            .fold((f64::NAN, 0.0), |acc, p| if p.1 > acc.1 { p } else { acc })
    };
    for (i, (name, _)) in ESTIMATORS.iter().enumerate() {
        let (x, e) = worst(i);
        let _ = writeln!(
            s,
            "- {name}: largest error spread {e:.2} deg in the |slope| bin around {x:.1} deg."
        );
    }
    for factor in [
        "attitude_noise_std_deg",
        "pixel_noise_std",
        "stripe_rotation_deg",
        "heading_turn_deg",
    ] {
        for (i, (name, pick)) in ESTIMATORS.iter().enumerate() {
            let _ = i;
            let first_bad = variants
                .iter()
                .zip(results)
                .filter(|(v, _)| v.factor == factor)
                .find_map(|(v, r)| {
                    let a = acc(&truthful(r), *pick);
                    a.error_std_deg.filter(|e| *e > 3.0).map(|e| (v.value, e))
                });
            match first_bad {
                Some((v, e)) => {
                    let _ = writeln!(
                        s,
                        "- {name}: error std passes 3 deg at {factor} = {v} ({e:.2} deg)."
                    );
                }
                None => {
                    let _ = writeln!(
                        s,
                        "- {name}: error std stays within 3 deg over the {factor} sweep."
                    );
                }
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_unit_with_pipes_keeps_the_table_columns() {
        let mut md = String::new();
        let acc = accs(&[]);
        table(
            &mut md,
            "Error by slope magnitude |truth|",
            "|truth| deg",
            &[(1.0, acc)],
        );
        let lines: Vec<&str> = md.lines().filter(|l| l.starts_with('|')).collect();
        assert_eq!(lines.len(), 3, "{md}");
        // Cells are split at pipes that are not escaped.
        let cells = |l: &str| l.replace("\\|", "").matches('|').count();
        assert_eq!(cells(lines[0]), 1 + 4 * N_EST + 1, "{}", lines[0]);
        assert!(lines.iter().all(|l| cells(l) == cells(lines[0])), "{md}");
    }
}
