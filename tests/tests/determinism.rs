//! Determinism: the same scenario and seed give bit-identical `path.csv` and
//! `estimates.csv` with 1 and 2 threads, and with the Rerun recording on and
//! off (after rapier's `issue_868_same_machine_determinism.rs`: run twice,
//! compare the bits).

use std::path::Path;

use tests::{out_dir, repo_root};

fn run(dir: &Path, threads: usize, record: bool) -> (Vec<u8>, Vec<u8>) {
    run_with(dir, threads, record, &[])
}

fn run_with(dir: &Path, threads: usize, record: bool, sets: &[&str]) -> (Vec<u8>, Vec<u8>) {
    let ovs: Vec<sim::scenario::Override> = sets
        .iter()
        .map(|s| sim::scenario::Override::parse(s).unwrap())
        .collect();
    let (mut sc, world) =
        sim::scenario::load_with(&repo_root().join("scenarios/trial4.toml"), &ovs).unwrap();
    sc.duration_s = 15.0;
    let sinks = sim::report::rrd::Sinks {
        rrd: record.then(|| dir.join("recording.rrd")),
        ..Default::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| sim::report::run_into(&sc, &world, dir, &sinks, sim::report::Show::Quiet))
        .unwrap();
    (
        std::fs::read(dir.join("path.csv")).unwrap(),
        std::fs::read(dir.join("estimates.csv")).unwrap(),
    )
}

#[test]
fn same_bits_across_threads_and_logging() {
    let base = out_dir("determinism");
    let a = run(&base.join("t1_log"), 1, true);
    let b = run(&base.join("t2_nolog"), 2, false);
    let c = run(&base.join("t2_log"), 2, true);
    assert!(
        a.1.len() > 1000,
        "too few estimates to be a meaningful check"
    );
    assert!(a.0 == b.0 && a.0 == c.0, "path.csv differs between runs");
    assert!(
        a.1 == b.1 && a.1 == c.1,
        "estimates.csv differs between runs"
    );
    assert!(base.join("t1_log/recording.rrd").metadata().unwrap().len() > 0);
}

/// The truth oracle renders frames only for observers: with the recording
/// (every frame rendered) and without (almost none), the run is the same.
#[test]
fn truth_runs_do_not_depend_on_observers() {
    let base = out_dir("determinism-truth");
    let sets = ["vision.estimator=truth"];
    let a = run_with(&base.join("log"), 2, true, &sets);
    let b = run_with(&base.join("nolog"), 1, false, &sets);
    let rows = a.1.iter().filter(|&&c| c == b'\n').count();
    assert!(rows > 1000, "only {rows} truth estimates");
    assert!(
        a.0 == b.0,
        "path.csv differs with and without the recording"
    );
    assert!(
        a.1 == b.1,
        "estimates.csv differs with and without the recording"
    );
    let text = std::fs::read_to_string(base.join("nolog/summary.json")).unwrap();
    let s: sim::report::summary::Summary =
        serde_json::from_str(&text).expect("summary.json parses");
    assert_eq!(s.estimator, "truth");
    assert_eq!(s.overrides.len(), 1);
    assert_eq!(s.overrides[0].key, "vision.estimator");
    // The typed summary holds every key of the file, with the same values
    // (both sides parsed by serde_json, so they round the same way).
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(s.to_json(), v);
}
