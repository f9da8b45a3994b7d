//! The project's source conventions, checked over every Rust file in the
//! workspace: each file opens with a `//!` module doc, and no comment points
//! outside the repository (to a design document kept elsewhere, or to an
//! issue number) -- comments speak of the code.
//!
//! Input: the files under the workspace root, skipping `target/` and hidden
//! folders. Output: one assertion per rule listing every offending file.

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with('.') || name == "target" || name == "runs" {
            continue;
        }
        if p.is_dir() {
            rust_files(&p, out);
        } else if name.ends_with(".rs") {
            out.push(p);
        }
    }
}

fn all_rust_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    rust_files(&tests::repo_root(), &mut files);
    files
}

#[test]
fn every_source_file_starts_with_a_module_doc() {
    let files = all_rust_files();
    assert!(files.len() > 40, "only {} Rust files found", files.len());
    let missing: Vec<String> = files
        .iter()
        .filter(|f| {
            let text = std::fs::read_to_string(f).unwrap_or_default();
            !text.trim_start().starts_with("//!")
        })
        .map(|f| f.display().to_string())
        .collect();
    assert!(
        missing.is_empty(),
        "{} of {} files do not start with a //! doc: {missing:?}",
        missing.len(),
        files.len()
    );
}

/// True when a comment names something outside the repository: the design
/// document that lives outside it, or an issue number.
fn points_outside(comment: &str) -> bool {
    let lower = comment.to_lowercase();
    if lower.contains("design.md") {
        return true;
    }
    let bytes = lower.as_bytes();
    for (i, _) in lower.match_indices("issue") {
        let rest = &lower[i + 5..];
        let rest = rest.trim_start_matches([' ', '#']);
        if rest.starts_with(|c: char| c.is_ascii_digit()) {
            return true;
        }
    }
    // "#12" style references: a '#' followed by digits, not inside a word.
    for (i, b) in bytes.iter().enumerate() {
        if *b == b'#'
            && bytes.get(i + 1).is_some_and(u8::is_ascii_digit)
            && (i == 0 || bytes[i - 1] == b' ' || bytes[i - 1] == b'(')
        {
            return true;
        }
    }
    false
}

#[test]
fn comments_do_not_point_outside_the_repository() {
    let files = all_rust_files();
    let mut offenders = Vec::new();
    let mut comments = 0usize;
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap_or_default();
        for (n, line) in text.lines().enumerate() {
            let t = line.trim_start();
            if t.starts_with("//") {
                comments += 1;
                if points_outside(t) {
                    offenders.push(format!("{}:{}: {}", f.display(), n + 1, t));
                }
            }
        }
    }
    assert!(comments > 1000, "only {comments} comment lines found");
    assert!(
        offenders.is_empty(),
        "{} comment lines point outside the repository:\n{}",
        offenders.len(),
        offenders.join("\n")
    );
}

#[test]
fn the_outside_reference_check_can_fail() {
    assert!(points_outside("//! the interfaces (DESIGN.md §5)"));
    assert!(points_outside("// see issue 12"));
    assert!(points_outside("// fixes #7"));
    assert!(!points_outside("// 8×8 cells, the paper's Sec. IV"));
    assert!(!points_outside(
        "// a [[tracks]] table; colour #fff is not a reference"
    ));
}

/// The rooms of `sim/src` and the rooms each may use: dependencies point one
/// way, `cli → sweep → report → closed_loop → render → model → scenario`,
/// with `photo` (photographs) beside them, used by `cli` alone.
const ROOMS: [(&str, &[&str]); 8] = [
    ("scenario", &[]),
    ("model", &["scenario"]),
    ("render", &["model", "scenario"]),
    ("closed_loop", &["render", "model", "scenario"]),
    ("photo", &[]),
    ("report", &["closed_loop", "render", "model", "scenario"]),
    (
        "sweep",
        &["report", "closed_loop", "render", "model", "scenario"],
    ),
    (
        "cli",
        &[
            "sweep",
            "report",
            "photo",
            "closed_loop",
            "render",
            "model",
            "scenario",
        ],
    ),
];

/// The rooms a line of code names through `crate::room` (comments skipped).
fn rooms_named(line: &str) -> Vec<&'static str> {
    let code = line.split("//").next().unwrap_or("");
    let mut out = Vec::new();
    for (room, _) in ROOMS {
        let pat = format!("crate::{room}");
        for (i, _) in code.match_indices(&pat) {
            let next = code[i + pat.len()..].chars().next();
            if !next.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                out.push(room);
            }
        }
    }
    out
}

#[test]
fn sim_rooms_depend_one_way() {
    let src = tests::repo_root().join("sim/src");
    let mut offenders = Vec::new();
    let mut uses = 0usize;
    for (room, allowed) in ROOMS {
        let mut files = Vec::new();
        rust_files(&src.join(room), &mut files);
        assert!(!files.is_empty(), "room sim/src/{room} has no files");
        for f in &files {
            let text = std::fs::read_to_string(f).unwrap_or_default();
            for (n, line) in text.lines().enumerate() {
                for used in rooms_named(line) {
                    uses += 1;
                    if used != room && !allowed.contains(&used) {
                        offenders.push(format!("{}:{}: {room} uses {used}", f.display(), n + 1));
                    }
                }
            }
        }
    }
    // Outside the rooms, only the binary's entry point may name the CLI.
    let mut outside = Vec::new();
    rust_files(&tests::repo_root(), &mut outside);
    for f in outside {
        let text = std::fs::read_to_string(&f).unwrap_or_default();
        let in_cli = f.starts_with(src.join("cli")) || f == src.join("main.rs");
        // Built at run time, so this file does not match itself.
        let names = [format!("sim::{}", "cli"), format!("crate::{}", "cli")];
        if !in_cli
            && text.lines().any(|l| {
                let code = l.split("//").next().unwrap_or("");
                names.iter().any(|n| code.contains(n.as_str()))
            })
        {
            offenders.push(format!("{}: imports the CLI", f.display()));
        }
    }
    assert!(uses > 100, "only {uses} uses between rooms found");
    assert!(
        offenders.is_empty(),
        "{} uses against the rooms' direction:\n{}",
        offenders.len(),
        offenders.join("\n")
    );
}

#[test]
fn the_room_check_can_fail() {
    assert_eq!(rooms_named("use crate::report::csv;"), ["report"]);
    assert_eq!(
        rooms_named("// crate::report in a comment"),
        Vec::<&str>::new()
    );
    assert_eq!(rooms_named("crate::reports::x"), Vec::<&str>::new());
}
