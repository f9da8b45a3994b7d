//! `sim run` under hostile conditions, as an outside program sees it: killed
//! mid-run (SIGKILL, SIGTERM), writing into a path that is a file, into a
//! folder that cannot be written, and onto a full disk (a file-size limit).
//!
//! What must hold: a run that did not finish leaves no `summary.json` (it is
//! written last, so it marks a complete run); a later run into the same
//! folder gives the same bytes as a clean run; an output that cannot be
//! written is an error that names the file, with a non-zero exit.
//! Unix only (signals, `ulimit`).

#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sim"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn fresh_dir(tag: &str) -> PathBuf {
    let d = repo()
        .join("target")
        .join("hostile")
        .join(format!("{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 20 s closed-loop scenario on the course, written into `dir`.
fn scenario(dir: &Path) -> PathBuf {
    let world = repo().join("worlds/presets/course.toml");
    let p = dir.join("kill.toml");
    std::fs::write(
        &p,
        format!(
            "world = {:?}\nduration_s = 20\nseed = 4\n[start]\nx_m = 6.0\ny_m = 30.0\nheading_deg = 0\n",
            world.display().to_string()
        ),
    )
    .unwrap();
    p
}

/// The files of a finished run that must be reproducible (the recording
/// carries its own random ids and is left out).
const OUTPUTS: [&str; 6] = [
    "path.csv",
    "estimates.csv",
    "summary.json",
    "map.png",
    "scatter.png",
    "frame.png",
];

fn run_ok(sc: &Path, out: &Path) {
    let o = sim()
        .args(["run", sc.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "sim run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn kill_mid_run(sc: &Path, out: &Path, signal: &str) {
    let mut child = sim()
        .args(["run", sc.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // The recording is opened (under a temporary name) when the loop
    // starts; give the loop a moment.
    let recording_open = || {
        std::fs::read_dir(out).is_ok_and(|d| {
            d.flatten()
                .any(|e| e.file_name().to_string_lossy().contains("recording.rrd"))
        })
    };
    let t0 = Instant::now();
    while !recording_open() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run finished before it could be killed; the test checked nothing"
    );
    let st = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let status = child.wait().unwrap();
    assert!(!status.success(), "{signal}: the killed run exited 0");
    assert!(
        !out.join("summary.json").exists(),
        "{signal}: a killed run left summary.json"
    );
    assert!(
        !out.join("recording.rrd").exists(),
        "{signal}: a killed run left a truncated recording.rrd under its final name"
    );
}

#[test]
fn a_killed_run_leaves_no_summary_and_a_rerun_matches_a_clean_run() {
    let d = fresh_dir("kill");
    let sc = scenario(&d);
    let clean = d.join("clean");
    run_ok(&sc, &clean);
    for signal in ["-KILL", "-TERM"] {
        let out = d.join(format!("killed{signal}"));
        kill_mid_run(&sc, &out, signal);
        run_ok(&sc, &out);
        for f in OUTPUTS {
            let a = std::fs::read(clean.join(f)).unwrap();
            let b = std::fs::read(out.join(f)).unwrap();
            assert!(!a.is_empty(), "{f} is empty");
            assert!(a == b, "{signal}: {f} differs from a clean run's");
        }
    }
}

fn assert_fails_naming(o: &std::process::Output, needle: &str, what: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{what}: exit 0");
    assert!(!err.contains("panicked"), "{what}: panic: {err}");
    assert!(err.contains(needle), "{what}: `{needle}` not in: {err}");
}

#[test]
fn an_output_path_that_is_a_file_is_an_error() {
    let d = fresh_dir("isfile");
    let sc = scenario(&d);
    let file = d.join("not_a_dir");
    std::fs::write(&file, "x").unwrap();
    let o = sim()
        .args(["run", sc.to_str().unwrap(), "--no-rrd", "--out"])
        .arg(&file)
        .output()
        .unwrap();
    assert_fails_naming(&o, "not_a_dir", "output path is a file");
    assert_eq!(std::fs::read(&file).unwrap(), b"x", "the file was touched");
}

#[test]
fn an_unwritable_folder_is_an_error() {
    // /proc refuses new entries even to root, unlike a chmod-ed folder.
    let d = fresh_dir("unwritable");
    let sc = scenario(&d);
    let o = sim()
        .args([
            "run",
            sc.to_str().unwrap(),
            "--no-rrd",
            "--out",
            "/proc/sim-cannot-write-here",
        ])
        .output()
        .unwrap();
    assert_fails_naming(&o, "/proc/sim-cannot-write-here", "unwritable folder");
}

#[test]
fn a_full_disk_is_an_error_that_names_the_file_and_leaves_no_summary() {
    let d = fresh_dir("full");
    let sc = scenario(&d);
    let out = d.join("out");
    // 16 KiB per file: path.csv of a 20 s run is several times that. With
    // SIGXFSZ ignored, a write past the limit fails with EFBIG.
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "ulimit -f 16; trap '' XFSZ; exec {:?} run {:?} --no-rrd --out {:?}",
            env!("CARGO_BIN_EXE_sim"),
            sc,
            out
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "exit 0 on a full disk: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(
        OUTPUTS.iter().any(|f| err.contains(f)),
        "the error names no output file: {err}"
    );
    assert!(
        !out.join("summary.json").exists(),
        "a failed run left summary.json"
    );
}
