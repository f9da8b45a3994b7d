//! The controller against fuzzylite itself.
//!
//! `data/paper_export.fll` is `Controller::paper().to_fll()`, committed so that
//! `tools/fuzzylite_golden.py` (pyfuzzylite 8) can load it; `export_is_up_to_date`
//! fails when it is stale (`UPDATE_GOLDEN=1 cargo test -p nav` rewrites it; then
//! rerun the script). `data/fuzzylite_golden.csv` holds fuzzylite's outputs on
//! a few hundred rows; nav must agree within 0.1% of the output range.
//! `data/fuzzylite_sequence.csv` is a sequence of frames fuzzylite evaluated
//! one after another, with blind rows (every input NaN) on which
//! `lock-previous: true` (switched on in the export for this check) holds
//! the previous output; nav with its `Memory` must give the same sequence.

use nav::{Controller, Memory, N_INPUTS};

const EXPORT: &str = include_str!("data/paper_export.fll");
const GOLDEN: &str = include_str!("data/fuzzylite_golden.csv");
const SEQUENCE: &str = include_str!("data/fuzzylite_sequence.csv");

#[test]
fn export_is_up_to_date() {
    let now = Controller::paper().to_fll();
    if std::env::var("UPDATE_GOLDEN").as_deref() == Ok("1") {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/paper_export.fll");
        std::fs::write(path, &now).expect("write export");
        return;
    }
    assert!(
        now == EXPORT,
        "tests/data/paper_export.fll is stale: run UPDATE_GOLDEN=1 cargo test -p nav, then tools/fuzzylite_golden.py"
    );
}

#[test]
fn fuzzylite_agrees() {
    let c = Controller::paper();
    let (lo, hi) = c.output_range_deg_s();
    let mut lines = GOLDEN.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header.len(), N_INPUTS + 1);
    assert_eq!(header[0], "s_r0_c0");
    assert_eq!(header[N_INPUTS], c.output_name());
    let mut n = 0;
    let mut worst = 0.0_f64;
    for (k, line) in lines.enumerate() {
        let v: Vec<f64> = line
            .split(',')
            .map(|s| s.parse().expect("number"))
            .collect();
        assert_eq!(v.len(), N_INPUTS + 1, "row {k}");
        let mut x = [None; N_INPUTS];
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = Some(v[i]);
        }
        let ours = c.evaluate(&x).yaw_rate_deg_s;
        let err = (ours - v[N_INPUTS]).abs() / (hi - lo);
        assert!(
            err <= 1e-3,
            "row {k}: nav {ours} vs fuzzylite {} ({:.3e} of range)",
            v[N_INPUTS],
            err
        );
        worst = worst.max(err);
        n += 1;
    }
    assert!(n >= 300, "only {n} golden rows");
    // Same midpoint rule and resolution: only rounding should differ.
    assert!(
        worst < 1e-9,
        "worst disagreement {worst:e} of the range: is the centroid resolution the same?"
    );
    println!(
        "{n} rows, worst |nav - fuzzylite| = {:.3e} of the output range",
        worst
    );
}

#[test]
fn fuzzylite_holds_on_blind_frames() {
    // The shipped rule base with lock-previous switched on (fuzzylite ran
    // the export with the same switch).
    let c = Controller::from_fll_expanded(
        &EXPORT.replace("lock-previous: false", "lock-previous: true"),
    )
    .expect("export loads");
    assert!(c.lock_previous());
    let (lo, hi) = c.output_range_deg_s();
    let mut lines = SEQUENCE.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header.len(), N_INPUTS + 1);
    let mut memory = Memory::default();
    let (mut n, mut blind, mut held) = (0, 0, 0);
    for (k, line) in lines.enumerate() {
        let v: Vec<f64> = line
            .split(',')
            .map(|s| s.parse().expect("number or nan"))
            .collect();
        assert_eq!(v.len(), N_INPUTS + 1, "row {k}");
        let mut x = [None; N_INPUTS];
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = v[i].is_finite().then_some(v[i]);
        }
        let d = c.evaluate_with(&x, &mut memory);
        if x.iter().all(Option::is_none) {
            blind += 1;
            held += usize::from(d.held);
        }
        let err = (d.yaw_rate_deg_s - v[N_INPUTS]).abs() / (hi - lo);
        assert!(
            err < 1e-9,
            "frame {k}: nav {} vs fuzzylite {}",
            d.yaw_rate_deg_s,
            v[N_INPUTS]
        );
        n += 1;
    }
    assert!(n >= 40 && blind >= 10, "{n} frames, {blind} blind");
    // All blind frames but the first (before any output) hold.
    assert_eq!(held, blind - 1, "{held} of {blind} blind frames held");
    println!("{n} frames, {blind} blind, all equal to fuzzylite");
}
