//! The neighbour test on slopes (`vision::consistency`, `[vision]
//! neighbour_threshold`) in the closed loop, on the straight traverse
//! (`scenarios/traverse.toml`, bands across the view, their azimuth given so
//! that every estimator's column is filled), run twice: with the test (the
//! default) and with `--set vision.neighbour_threshold=0` (off). Checked from
//! both runs' `estimates.csv`:
//! - the test only drops estimates: every value it keeps is bit-identical to
//!   the same cell's value without it, for `perspective`, `bands` and
//!   `vanishing`, and the `paper` column is untouched;
//! - it drops at most 15 % of the `bands` estimates, and of the estimates on
//!   ground steeper than 10° it keeps at least half (real changes of slope
//!   stay);
//! - the `bands` error std with the test is at most 0.7× that without.
//!
//! The drive is scripted, so both runs follow the same path and see the same
//! frames; only the columns differ.

use std::collections::HashMap;

use tests::{out_dir, pair_stats, run_scenario_with, Csv};

type Key = (u64, u64, u64);

/// (frame, row, col) → the named columns, per estimates.csv row.
fn by_cell(csv: &Csv, cols: &[&str]) -> HashMap<Key, Vec<f64>> {
    let (f, r, c) = (csv.col("frame"), csv.col("row"), csv.col("col"));
    (0..csv.len)
        .map(|i| {
            (
                (f[i] as u64, r[i] as u64, c[i] as u64),
                cols.iter().map(|k| csv.col(k)[i]).collect(),
            )
        })
        .collect()
}

#[test]
fn the_neighbour_test_drops_outliers_keeps_steep_ground_and_changes_no_value() {
    let base = ["vision.striation_azimuth_deg=90.0"];
    let on_dir = out_dir("neighbour_on");
    run_scenario_with("scenarios/traverse.toml", &on_dir, false, &base);
    let off_dir = out_dir("neighbour_off");
    run_scenario_with(
        "scenarios/traverse.toml",
        &off_dir,
        false,
        &[base[0], "vision.neighbour_threshold=0"],
    );
    let cols = [
        "truth_deg",
        "paper_slope_deg",
        "perspective_slope_deg",
        "bands_slope_deg",
        "vanishing_slope_deg",
    ];
    let on = by_cell(&Csv::read(&on_dir.join("estimates.csv")), &cols);
    let off = by_cell(&Csv::read(&off_dir.join("estimates.csv")), &cols);
    assert_eq!(on.len(), off.len(), "the two runs saw different cells");
    assert!(on.len() > 1500, "only {} estimate rows", on.len());

    let (mut kept, mut dropped, mut steep_all, mut steep_kept) = (0usize, 0usize, 0usize, 0usize);
    let (mut pairs_on, mut pairs_off) = (Vec::new(), Vec::new());
    for (key, a) in &on {
        let b = off
            .get(key)
            .unwrap_or_else(|| panic!("cell {key:?} only with the test"));
        assert_eq!(a[0].to_bits(), b[0].to_bits(), "truth differs at {key:?}");
        assert_eq!(a[1].to_bits(), b[1].to_bits(), "paper differs at {key:?}");
        for k in 2..cols.len() {
            assert!(
                a[k].is_nan() || a[k].to_bits() == b[k].to_bits(),
                "{} at {key:?}: {} with the test, {} without",
                cols[k],
                a[k],
                b[k]
            );
        }
        let (truth, bands_on, bands_off) = (a[0], a[3], b[3]);
        if !(truth.is_finite() && bands_off.is_finite()) {
            continue;
        }
        pairs_off.push((truth, bands_off));
        let steep = truth.abs() > 10.0;
        steep_all += usize::from(steep);
        if bands_on.is_finite() {
            kept += 1;
            steep_kept += usize::from(steep);
            pairs_on.push((truth, bands_on));
        } else {
            dropped += 1;
        }
    }
    let (std_on, std_off) = (pair_stats(&pairs_on).4, pair_stats(&pairs_off).4);
    let msg = format!(
        "bands: {kept} kept, {dropped} dropped; steeper than 10 deg: {steep_kept} of {steep_all} \
         kept; error std {std_on:.3} deg with the test, {std_off:.3} without"
    );
    eprintln!("{msg}");
    assert!(kept + dropped > 1500, "{msg}");
    assert!(dropped > 0, "the test dropped nothing: {msg}");
    assert!(dropped as f64 <= 0.15 * (kept + dropped) as f64, "{msg}");
    assert!(steep_all >= 50, "{msg}");
    assert!(2 * steep_kept >= steep_all, "{msg}");
    assert!(std_on <= 0.7 * std_off, "{msg}");
}
