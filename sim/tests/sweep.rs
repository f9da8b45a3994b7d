//! `sim sweep` as a user drives it: one campaign run unsharded, in three
//! shards with different `--jobs`, killed mid-way and resumed, and through
//! GNU parallel, all merging into byte-identical results.csv, report.md and
//! plots; failed runs recorded as rows; bad specs and shards refused with
//! the file and key named and nothing written.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sim"))
}

fn run(args: &[&str]) -> Output {
    let o = sim().args(args).output().expect("run sim");
    assert_ne!(
        o.status.code(),
        Some(101),
        "sim panicked: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn ok(args: &[&str]) -> Output {
    let o = run(args);
    assert!(
        o.status.success(),
        "sim {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sim-sweep-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const WORLD: &str = "size_m = [30.0, 20.0]\ncell_m = 0.25\n[[hills]]\ncenter_m = [15.0, 14.0]\nsemi_axes_m = [4.0, 3.0]\nheight_m = 1.0\nrotation_deg = 0.0\n";
const SCENARIO: &str = "world = \"w.toml\"\nduration_s = 3\nseed = 1\n[start]\nx_m = 3\ny_m = 10\nheading_deg = 0\n[camera]\nwidth_px = 160\nheight_px = 120\n";
/// 3 × 2 points × 2 seeds = 12 runs; x = 40 m is outside the 30 m world,
/// so 4 runs fail and must be rows with their error.
const SPEC: &str = "scenario = \"s.toml\"\nseeds = [1, 2]\n[set]\n\"control.rate_hz\" = 2\n[grid]\n\"start.x_m\" = [3, 6, 40]\n\"vision.estimator\" = [\"paper\", \"perspective\"]\n[report]\nsuccess = [\"outcome == completed\", \"distance_m > 2\"]\nmetrics = [\"distance_m\", \"accuracy.error_std_deg\"]\nplot = [\"success\", \"distance_m\"]\n";

/// A folder with the world, the base scenario and the spec.
fn setup(tag: &str, spec: &str) -> PathBuf {
    let d = tmp(tag);
    std::fs::write(d.join("w.toml"), WORLD).unwrap();
    std::fs::write(d.join("s.toml"), SCENARIO).unwrap();
    std::fs::write(d.join("c.toml"), spec).unwrap();
    d
}

/// The merged outputs of a campaign folder: relative path -> bytes.
fn merged(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    for name in ["results.csv", "report.md"] {
        m.insert(
            name.to_owned(),
            std::fs::read(dir.join(name))
                .unwrap_or_else(|e| panic!("{}: {e}", dir.join(name).display())),
        );
    }
    for e in std::fs::read_dir(dir.join("plots")).unwrap() {
        let p = e.unwrap().path();
        m.insert(
            format!("plots/{}", p.file_name().unwrap().to_string_lossy()),
            std::fs::read(&p).unwrap(),
        );
    }
    m
}

fn same(a: &BTreeMap<String, Vec<u8>>, b: &BTreeMap<String, Vec<u8>>, what: &str) -> usize {
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "{what}: different files"
    );
    for (k, v) in a {
        assert!(v == &b[k], "{what}: {k} differs");
    }
    a.values().map(Vec::len).sum()
}

fn summaries(dir: &Path) -> usize {
    std::fs::read_dir(dir.join("runs"))
        .map(|rd| {
            rd.filter(|e| {
                e.as_ref()
                    .is_ok_and(|e| e.path().join("summary.json").exists())
            })
            .count()
        })
        .unwrap_or(0)
}

#[test]
fn shards_jobs_resume_and_gnu_parallel_merge_byte_identical() {
    let d = setup("campaign", SPEC);
    let spec = d.join("c.toml");
    let s = spec.to_str().unwrap();

    // A: the whole campaign at once (merged at the end).
    let a = d.join("a");
    ok(&["sweep", s, "--out", a.to_str().unwrap(), "--jobs", "2"]);
    let reference = merged(&a);
    let csv = String::from_utf8(reference["results.csv"].clone()).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 12, "{csv}");
    let errors = rows.iter().filter(|r| r.contains(",error,")).count();
    assert_eq!(errors, 4, "runs at x = 40 m fail: {csv}");
    assert!(
        rows.iter()
            .filter(|r| r.contains(",error,"))
            .all(|r| r.contains("outside the world")),
        "{csv}"
    );
    let done = rows.iter().filter(|r| r.contains(",completed,")).count();
    assert_eq!(done, 8, "{csv}");
    assert_eq!(summaries(&a), 8);
    let header = csv.lines().next().unwrap();
    for col in [
        "id",
        "start.x_m",
        "vision.estimator",
        "seed",
        "outcome",
        "success",
        "error",
        "distance_m",
        "accuracy.error_std_deg",
    ] {
        assert!(
            header.split(',').any(|h| h == col),
            "no column {col}: {header}"
        );
    }
    // Every run keeps only summary.json.
    for e in std::fs::read_dir(a.join("runs")).unwrap() {
        let p = e.unwrap().path();
        if p.join("summary.json").exists() {
            let files: Vec<String> = std::fs::read_dir(&p)
                .unwrap()
                .map(|f| f.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            assert_eq!(files, ["summary.json"], "{}", p.display());
        }
    }
    let report = String::from_utf8(reference["report.md"].clone()).unwrap();
    assert!(
        report.contains("## By point")
            && report.contains("## Failed runs")
            && report.contains("95 %"),
        "{report}"
    );
    let pngs = reference.keys().filter(|k| k.ends_with(".png")).count();
    assert!(pngs >= 4, "{pngs} plots");
    assert!(reference
        .iter()
        .filter(|(k, _)| k.ends_with(".png"))
        .all(|(_, v)| v.starts_with(b"\x89PNG")));
    // The shard-local table has every run of the (single) shard.
    let shard_csv = std::fs::read_to_string(a.join("results-1-of-1.csv")).unwrap();
    assert_eq!(shard_csv.lines().count(), 13, "{shard_csv}");

    // B: three shards, different --jobs, then merge.
    let b = d.join("b");
    for (k, j) in [("1/3", "1"), ("2/3", "2"), ("3/3", "1")] {
        ok(&[
            "sweep",
            s,
            "--out",
            b.to_str().unwrap(),
            "--shard",
            k,
            "--jobs",
            j,
        ]);
    }
    // Merging before all shards are done would have been refused; now it works.
    ok(&["sweep", "merge", b.to_str().unwrap()]);
    let bytes = same(&reference, &merged(&b), "3 shards vs unsharded");
    assert!(bytes > 10_000, "{bytes} bytes compared");

    // C: killed after its first runs, then restarted.
    let c = d.join("c");
    let mut child = sim()
        .args(["sweep", s, "--out", c.to_str().unwrap(), "--jobs", "1"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while summaries(&c) < 2 && t.elapsed() < Duration::from_secs(300) {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = summaries(&c);
    assert!(
        (2..8).contains(&before),
        "killed with {before} of 8 runs done"
    );
    assert!(
        !c.join("results.csv").exists(),
        "a killed campaign must not look merged"
    );
    let o = run(&["sweep", "merge", c.to_str().unwrap()]);
    assert!(
        !o.status.success(),
        "merging an incomplete campaign must fail"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("--partial"));
    let o = ok(&["sweep", s, "--out", c.to_str().unwrap(), "--jobs", "2"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("{before} already done")), "{err}");
    same(
        &reference,
        &merged(&c),
        "killed and resumed vs uninterrupted",
    );

    // D: GNU parallel, four shards, two at a time.
    if Command::new("parallel")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
    {
        let dd = d.join("d");
        let o = Command::new("parallel")
            .args([
                "--halt",
                "now,fail=1",
                "-j",
                "2",
                env!("CARGO_BIN_EXE_sim"),
                "sweep",
                s,
                "--out",
                dd.to_str().unwrap(),
                "--jobs",
                "1",
                "--shard",
                "{}/4",
                ":::",
                "1",
                "2",
                "3",
                "4",
            ])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "GNU parallel: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        ok(&["sweep", "merge", dd.to_str().unwrap()]);
        same(&reference, &merged(&dd), "GNU parallel shards vs unsharded");
        eprintln!("GNU parallel: 4 shards merged byte-identical");
    } else {
        eprintln!("SKIPPED the GNU parallel check: `parallel` is not installed (apt-get install parallel)");
    }

    // A spec whose plan changed cannot reuse the folder.
    std::fs::write(
        d.join("c2.toml"),
        SPEC.replace("seeds = [1, 2]", "seeds = [1, 3]"),
    )
    .unwrap();
    let o = run(&[
        "sweep",
        d.join("c2.toml").to_str().unwrap(),
        "--out",
        a.to_str().unwrap(),
    ]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("another campaign"));
}

#[test]
fn bad_specs_and_shards_are_refused_before_anything_is_written() {
    let cases: [(&str, String, &[&str], &[&str]); 19] = [
        ("unknown-top", format!("{SPEC}bogus = 1\n"), &[], &["c.toml", "bogus"]),
        ("unknown-key", SPEC.replace("\"vision.estimator\"", "\"vision.bogus\""), &[], &["c.toml", "vision.bogus"]),
        ("wrong-type", SPEC.replace("[3, 6, 40]", "[\"far\", 6]"), &[], &["c.toml", "start.x_m"]),
        ("empty-grid", SPEC.replace("[grid]\n\"start.x_m\" = [3, 6, 40]\n\"vision.estimator\" = [\"paper\", \"perspective\"]\n", "[grid]\n"), &[], &["c.toml", "grid"]),
        ("empty-list", SPEC.replace("[3, 6, 40]", "[]"), &[], &["c.toml", "grid.start.x_m"]),
        ("bad-dist", format!("{SPEC}[random]\nsamples = 2\nseed = 1\n\"camera.pixel_noise_std\" = {{ uniform = [5, 1] }}\n"), &[], &["c.toml", "random.camera.pixel_noise_std"]),
        ("shard-0", SPEC.to_owned(), &["--shard", "0/3"], &["--shard", "0/3"]),
        ("shard-4", SPEC.to_owned(), &["--shard", "4/3"], &["--shard", "4/3"]),
        ("bad-metric-field", SPEC.replace("plot = [\"success\", \"distance_m\"]", "plot = [\"success\", \"bad..name\"]"), &[], &["c.toml", "bad..name"]),
        ("success-typo", SPEC.replace("outcome == completed", "outcome == complted"), &[], &["c.toml", "report.success", "complted"]),
        ("success-operator", SPEC.replace("outcome == completed", "outcome === completed"), &[], &["c.toml", "report.success", "==="]),
        // Well-formed names that no summary.json has: refused before the runs.
        ("unknown-metric", SPEC.replace("\"accuracy.error_std_deg\"]", "\"accuracy.error_sdt_deg\"]"), &[], &["c.toml", "`report`", "accuracy.error_sdt_deg"]),
        ("unknown-plot", SPEC.replace("plot = [\"success\", \"distance_m\"]", "plot = [\"success\", \"distance\"]"), &[], &["c.toml", "`report`", "`distance`"]),
        ("unknown-success-field", SPEC.replace("distance_m > 2", "final_pose.z_m > 2"), &[], &["c.toml", "report.success", "final_pose.z_m"]),
        // Fields that are not numbers where numbers are needed, or tables.
        ("table-metric", SPEC.replace("\"accuracy.error_std_deg\"]", "\"accuracy\"]"), &[], &["c.toml", "`report`", "`accuracy`", "a table"]),
        ("text-plot", SPEC.replace("plot = [\"success\", \"distance_m\"]", "plot = [\"success\", \"estimator\"]"), &[], &["c.toml", "`estimator`", "text"]),
        ("table-success", SPEC.replace("distance_m > 2", "accuracy > 0"), &[], &["c.toml", "report.success", "`accuracy`"]),
        ("text-ordered", SPEC.replace("distance_m > 2", "estimator > 3"), &[], &["c.toml", "report.success", "`estimator`"]),
        ("list-success", SPEC.replace("distance_m > 2", "overrides == 1"), &[], &["c.toml", "report.success", "a list"]),
    ];
    for (tag, spec, extra, must) in &cases {
        let d = setup(tag, spec);
        let out = d.join("out");
        let mut args = vec![
            "sweep",
            d.join("c.toml").to_str().unwrap().to_owned().leak() as &str,
            "--out",
            out.to_str().unwrap().to_owned().leak(),
        ];
        args.extend_from_slice(extra);
        let o = run(&args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{tag}: succeeded");
        for m in *must {
            assert!(e.contains(m), "{tag}: error does not name {m}: {e}");
        }
        assert!(!out.exists(), "{tag}: wrote {}", out.display());
    }
    // An error of the base scenario itself is its own, with its line, not
    // the overrides'.
    let d = setup("bad-base", SPEC);
    std::fs::write(d.join("s.toml"), format!("{SCENARIO}bogus = 1\n")).unwrap();
    let out = d.join("out");
    let o = run(&[
        "sweep",
        d.join("c.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    for m in [
        "c.toml",
        "base scenario does not load",
        "s.toml",
        "bogus",
        "line",
    ] {
        assert!(e.contains(m), "bad base: error does not name {m}: {e}");
    }
    assert!(!e.contains("overrides of point"), "{e}");
    assert!(!out.exists(), "bad base: wrote {}", out.display());
    eprintln!("{} bad inputs refused", cases.len() + 1);
}

#[test]
fn slurm_array_campaign() {
    let have = |c: &str| {
        Command::new("sh")
            .args(["-c", &format!("command -v {c}")])
            .stdout(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    };
    let missing: Vec<&str> = ["slurmctld", "slurmd", "sbatch", "munged", "mungekey"]
        .into_iter()
        .filter(|c| !have(c))
        .collect();
    if !missing.is_empty() {
        eprintln!(
            "SKIPPED slurm_array_campaign: {} not installed (tools/slurm_smoke.sh installs slurm-wlm and munge)",
            missing.join(", ")
        );
        return;
    }
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let o = Command::new("bash")
        .arg(repo.join("tools/slurm_smoke.sh"))
        .arg("--no-install")
        .env("SIM", env!("CARGO_BIN_EXE_sim"))
        .output()
        .expect("run tools/slurm_smoke.sh");
    let out = String::from_utf8_lossy(&o.stdout);
    match o.status.code() {
        Some(0) => {
            assert!(out.contains("merged byte-identical"), "{out}");
            eprintln!("{}", out.lines().last().unwrap_or_default());
        }
        Some(77) => eprintln!("SKIPPED slurm_array_campaign: {out}"),
        _ => panic!(
            "tools/slurm_smoke.sh failed ({:?}):\n{out}\n{}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
        ),
    }
}

/// `--keep csv` and `--keep all` keep what they say, and the merged
/// results do not depend on what was kept.
#[test]
fn keep_modes_keep_their_files_and_the_same_results() {
    const SMALL: &str = "scenario = \"s.toml\"\nseeds = [1, 1]\n[set]\n\"control.rate_hz\" = 2\n[grid]\n\"start.x_m\" = [3, 6]\n";
    let d = setup("keep", SMALL);
    let spec = d.join("c.toml");
    let mut results = Vec::new();
    for (mode, want) in [
        ("summary", &["summary.json"][..]),
        ("csv", &["estimates.csv", "path.csv", "summary.json"][..]),
        (
            "all",
            &[
                "estimates.csv",
                "frame.png",
                "map.png",
                "path.csv",
                "scatter.png",
                "summary.json",
            ][..],
        ),
    ] {
        let out = d.join(mode);
        ok(&[
            "sweep",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--keep",
            mode,
        ]);
        let mut runs = 0;
        for e in std::fs::read_dir(out.join("runs")).unwrap() {
            let p = e.unwrap().path();
            let mut files: Vec<String> = std::fs::read_dir(&p)
                .unwrap()
                .map(|f| f.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            files.sort();
            assert_eq!(files, want, "--keep {mode}: {}", p.display());
            runs += 1;
        }
        assert_eq!(runs, 2, "--keep {mode}");
        results.push(std::fs::read(out.join("results.csv")).unwrap());
    }
    assert!(
        results.windows(2).all(|w| w[0] == w[1]),
        "results differ by --keep"
    );
}

/// A campaign in which every run fails exits non-zero (its table still
/// records each run's error), and so does its merge.
#[test]
fn a_campaign_of_failed_runs_exits_non_zero() {
    let d = setup(
        "all-failed",
        &SPEC
            .replace("[3, 6, 40]", "[40, 50]")
            .replace("seeds = [1, 2]", "seeds = [1, 1]"),
    );
    let out = d.join("out");
    let o = run(&[
        "sweep",
        d.join("c.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "1",
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("all 4 runs") && e.contains("failed"), "{e}");
    let table = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(table.lines().count(), 5, "{table}");
    let o = run(&["sweep", "merge", out.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Every number of every `summary.json` as `(dotted path, number text)`,
/// read by hand rather than by serde_json, so that the check below does
/// not share the parser of the code it checks. Arrays are skipped (no
/// results.csv column comes from one).
fn json_numbers(text: &str) -> Vec<(String, String)> {
    fn skip_ws(b: &[u8], i: &mut usize) {
        while *i < b.len() && b[*i].is_ascii_whitespace() {
            *i += 1;
        }
    }
    fn string(b: &[u8], i: &mut usize) -> String {
        assert_eq!(b[*i], b'"');
        *i += 1;
        let start = *i;
        while b[*i] != b'"' {
            *i += if b[*i] == b'\\' { 2 } else { 1 };
        }
        *i += 1;
        String::from_utf8_lossy(&b[start..*i - 1]).into_owned()
    }
    fn value(b: &[u8], i: &mut usize, path: &str, out: &mut Vec<(String, String)>) {
        skip_ws(b, i);
        match b[*i] {
            b'{' => {
                *i += 1;
                loop {
                    skip_ws(b, i);
                    if b[*i] == b'}' {
                        *i += 1;
                        return;
                    }
                    let key = string(b, i);
                    skip_ws(b, i);
                    assert_eq!(b[*i], b':');
                    *i += 1;
                    let p = if path.is_empty() {
                        key
                    } else {
                        format!("{path}.{key}")
                    };
                    value(b, i, &p, out);
                    skip_ws(b, i);
                    if b[*i] == b',' {
                        *i += 1;
                    }
                }
            }
            b'[' => {
                let mut depth = 0;
                loop {
                    match b[*i] {
                        b'[' => depth += 1,
                        b']' => {
                            depth -= 1;
                            if depth == 0 {
                                *i += 1;
                                return;
                            }
                        }
                        b'"' => {
                            string(b, i);
                            continue;
                        }
                        _ => {}
                    }
                    *i += 1;
                }
            }
            b'"' => {
                string(b, i);
            }
            c if c == b'-' || c.is_ascii_digit() => {
                let start = *i;
                while *i < b.len()
                    && matches!(b[*i], b'-' | b'+' | b'.' | b'e' | b'E' | b'0'..=b'9')
                {
                    *i += 1;
                }
                out.push((
                    path.to_owned(),
                    String::from_utf8_lossy(&b[start..*i]).into_owned(),
                ));
            }
            _ => {
                // true, false, null
                while *i < b.len() && b[*i].is_ascii_alphabetic() {
                    *i += 1;
                }
            }
        }
    }
    let mut out = Vec::new();
    let mut i = 0;
    value(text.as_bytes(), &mut i, "", &mut out);
    out
}

/// The merged table carries each run's numbers exactly: every number of
/// results.csv that comes from a summary is the same f64, bit for bit, as
/// the summary's own text (both read with Rust's correctly rounded parser).
/// A JSON reader that rounds the last bit differently from the writer
/// fails this on a few percent of values.
#[test]
fn merged_numbers_are_the_summaries_numbers_bit_for_bit() {
    const SMALL: &str = "scenario = \"s.toml\"\nseeds = [1, 3]\n[set]\n\"control.rate_hz\" = 2\n\"vision.estimator\" = \"perspective\"\n[grid]\n\"start.x_m\" = [3, 6]\n";
    let d = setup("exact", SMALL);
    let out = d.join("out");
    ok(&[
        "sweep",
        d.join("c.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "1",
    ]);
    let table = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let id_col = header.iter().position(|h| *h == "id").unwrap();
    let (mut compared, mut fractional, mut rows) = (0, 0, 0);
    for line in lines {
        // No field of this campaign holds a comma (no error messages).
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), header.len(), "{line}");
        let summary =
            std::fs::read_to_string(out.join("runs").join(fields[id_col]).join("summary.json"))
                .unwrap();
        for (path, text) in json_numbers(&summary) {
            let Some(col) = header.iter().position(|h| *h == path) else {
                continue;
            };
            let want: f64 = text.parse().unwrap();
            let got: f64 = fields[col]
                .parse()
                .unwrap_or_else(|e| panic!("{path} = {:?}: {e}", fields[col]));
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "{path}: summary.json has {text}, results.csv {}",
                fields[col]
            );
            compared += 1;
            fractional += usize::from(want.fract() != 0.0);
        }
        rows += 1;
    }
    assert_eq!(rows, 6);
    assert!(
        fractional >= 100,
        "only {fractional} fractional numbers compared ({compared} in all)"
    );
    eprintln!("{compared} numbers of {rows} runs compared, {fractional} fractional");
}
