//! The command line: `sim run`, `sim trials`, `sim render`, `sim vision`,
//! `sim fuzzy`, `sim study` and `sim bench` (the interfaces in README.md).
//!
//! Each subcommand parses its arguments with clap, calls library code and
//! reports errors with the file, key or line at fault. One file per
//! command; this one holds the argument definitions and the dispatch. Progress bars appear
//! only when stderr is a terminal. Nothing here changes simulation results.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context as _, Result};
use clap::{Parser, Subcommand};

/// Writes to standard output and flushes. A closed pipe (`sim trials | head`)
/// comes back as an error for the command to return, where `println!`
/// would panic.
fn out(args: std::fmt::Arguments) -> Result<()> {
    use std::io::Write as _;
    let mut o = std::io::stdout().lock();
    o.write_fmt(args)
        .and_then(|()| o.flush())
        .context("cannot write to standard output")
}

/// An error and its causes on one line, `context: cause: cause`, as
/// `{:#}` prints them, but with each line break and run of spaces made one
/// space, and without a cause whose text the part before it already holds
/// (image decoders repeat their source in their own message).
pub fn error_text(err: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for cause in err.chain() {
        let text = cause
            .to_string()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        let text = text.trim_end_matches(':').trim_end().to_owned();
        if text.is_empty() || parts.last().is_some_and(|p| p.contains(&text)) {
            continue;
        }
        parts.push(text);
    }
    parts.join(": ")
}

/// `println!` through [`out`]: evaluates to `anyhow::Result<()>`.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::out(format_args!("{}\n", format_args!($($arg)*)))
    };
}

mod bench;
mod fuzzy;
mod render;
mod run;
mod sweep;
mod trials;
mod vision;

use crate::photo::VisionOpts;
use crate::scenario::Override;

use bench::cmd_bench;
use fuzzy::cmd_fuzzy;
use render::cmd_render;
use run::cmd_run;
use sweep::cmd_sweep;
use trials::cmd_trials;
use vision::cmd_vision;

/// Single-camera terrain-slope estimation and fuzzy navigation, simulated.
#[derive(Parser)]
#[command(name = "sim", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scenario; writes path.csv, estimates.csv, summary.json,
    /// map.png, scatter.png and recording.rrd into DIR.
    Run(RunArgs),
    /// Run scenarios/trial1..6.toml in parallel, draw all paths on one map
    /// (Fig. 4a) and print a table of outcomes.
    Trials {
        /// Output directory (default runs/trials).
        dir: Option<PathBuf>,
        /// Folder holding trial1.toml ... trial6.toml.
        #[arg(long, default_value = "scenarios")]
        scenarios: PathBuf,
        /// Skip the Rerun recordings.
        #[arg(long)]
        no_rrd: bool,
        /// Override a scenario key in all six trials (repeatable): a dotted
        /// key and a TOML value, e.g. `--set vision.estimator=truth`.
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
        set: Vec<Override>,
        /// Run the six trials under every estimator (truth, paper,
        /// perspective, bands, vanishing; any --set vision.estimator is
        /// replaced; no recordings) and write DIR/matrix.md,
        /// DIR/matrix.csv (one row per trial and behaviour, one column per
        /// estimator) and DIR/map_<estimator>.png.
        #[arg(long)]
        matrix: bool,
    },
    /// Render the rover camera frame at the scenario's start pose (or the
    /// pose given) to a PNG.
    Render {
        /// Scenario file.
        scenario: PathBuf,
        /// Output PNG.
        #[arg(short = 'o', long = "out")]
        out: PathBuf,
        /// East coordinate, metres (default: the scenario start).
        #[arg(long = "x-m", allow_hyphen_values = true)]
        x_m: Option<f64>,
        /// North coordinate, metres.
        #[arg(long = "y-m", allow_hyphen_values = true)]
        y_m: Option<f64>,
        /// Heading, degrees counter-clockwise from east.
        #[arg(long = "heading-deg", allow_hyphen_values = true)]
        heading_deg: Option<f64>,
        /// Colour picture instead of the gray frame vision sees.
        #[arg(long)]
        rgb: bool,
    },
    /// Run the slope estimator on image files (PNG, JPEG).
    Vision {
        /// Image files.
        #[arg(required = true)]
        images: Vec<PathBuf>,
        /// One JSON object per image per line on stdout.
        #[arg(long)]
        json: bool,
        /// Draw the estimates over the image (one image: this file; several:
        /// FILE gets the image's stem appended). Missing folders are created;
        /// an overlay that would overwrite an input image, or two images of
        /// the same name, is refused before anything is written.
        #[arg(long)]
        overlay: Option<PathBuf>,
        /// Write the Fig. 2 panels (histogram, mask, band-pass, edges,
        /// overlay) and, with `--mask auto`, the mask cues into this
        /// directory (created if missing; one subfolder per image when
        /// several are given).
        #[arg(long)]
        stages: Option<PathBuf>,
        /// Region mask: `auto` (colour, texture, connectivity to the bottom
        /// of the frame) or `paper` (the paper's histogram peak).
        #[arg(long, value_enum, default_value_t = MaskArg::Auto)]
        mask: MaskArg,
        /// Cells below this confidence (0..1) have no estimate (default 0.3).
        #[arg(long)]
        min_confidence: Option<f64>,
        /// Estimation grid, ROWSxCOLS (default 8x8).
        #[arg(long, default_value = "8x8")]
        grid: String,
        /// Largest working resolution, pixels: larger images are reduced by
        /// the smallest integer factor that fits, with a box filter (cell
        /// coordinates in the output stay in the original image's pixels;
        /// overlays and stage panels are drawn at the working resolution).
        /// At most 64 000 000 (about 4 GB of working planes).
        #[arg(long, default_value_t = crate::photo::picture::DEFAULT_MAX_PIXELS,
              value_parser = clap::value_parser!(u64).range(4096..=crate::photo::picture::MAX_MAX_PIXELS))]
        max_pixels: u64,
    },
    /// Evaluate or export the fuzzy controller.
    #[command(group = clap::ArgGroup::new("use").required(true).args(["inputs", "export"]))]
    Fuzzy {
        /// Twelve comma-separated slopes in degrees (far row first, left to
        /// right), or `-` to read one row per line from stdin, one output
        /// line per non-blank row (successive frames: on a row where no rule
        /// fires the output is the rule base's default, 0, since
        /// `nav/rules/paper.fll` has `lock-previous: false`; the output
        /// carries over only in a closed loop with `control.lock_previous`).
        /// An empty field or `nan` (either sign) is a missing input: it has
        /// membership 0 in every term, so a rule that needs it through AND
        /// does not fire and an OR ignores it. fuzzylite, given the FLL
        /// export, agrees on complete inputs only (it gives a rule with a
        /// NaN input no activation at all).
        #[arg(long, allow_hyphen_values = true, conflicts_with = "export")]
        inputs: Option<String>,
        /// Print the controller in this language.
        #[arg(long, value_enum, ignore_case = true)]
        export: Option<ExportLang>,
    },
    /// The accuracy study of the paper, perspective, known-bands and vanishing estimators, the heading study and the two-band-family drive: text and plots.
    Study {
        /// Output directory (default runs/study).
        dir: Option<PathBuf>,
        /// Base scenario (default scenarios/traverse.toml).
        #[arg(long, default_value = "scenarios/traverse.toml")]
        scenario: PathBuf,
        /// Winding drive of the heading study (default scenarios/winding.toml).
        #[arg(long, default_value = "scenarios/winding.toml")]
        winding: PathBuf,
        /// Drive over two band families (its world sets
        /// `texture.second_stripe_direction_deg`), run told one family and
        /// told both (default scenarios/winding_crossed.toml).
        #[arg(long, default_value = "scenarios/winding_crossed.toml")]
        crossed: PathBuf,
    },
    /// Run a campaign (grid and random sweeps over scenario keys, sharded,
    /// resumable), or merge one: `sim sweep SPEC.toml`, `sim sweep merge DIR`.
    Sweep(sweep::SweepArgs),
    /// Per-frame and per-step timings (medians) as indented JSON; one line
    /// of JSON with --json.
    Bench {
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Scenario to time (default scenarios/trial1.toml).
        #[arg(long, default_value = "scenarios/trial1.toml")]
        scenario: PathBuf,
        /// Repetitions per timing (at least 1).
        #[arg(long, default_value_t = 15, value_parser = clap::value_parser!(u32).range(1..))]
        reps: u32,
    },
}

/// `sim vision --mask`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum MaskArg {
    /// Colour, texture, connectivity to the bottom of the frame.
    Auto,
    /// The paper's histogram peak.
    Paper,
}

impl MaskArg {
    fn name(self) -> &'static str {
        match self {
            MaskArg::Auto => "auto",
            MaskArg::Paper => "paper",
        }
    }
}

/// `sim fuzzy --export`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum ExportLang {
    /// FuzzyLite Language.
    Fll,
}

#[derive(clap::Args)]
struct RunArgs {
    /// Scenario file.
    scenario: PathBuf,
    /// Output directory (default runs/<scenario name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Recording file (default DIR/recording.rrd); its name must end in `.rrd`.
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Do not write a recording.
    #[arg(long, conflicts_with = "rrd")]
    no_rrd: bool,
    /// Start the Rerun viewer (if installed) and stream to it.
    #[arg(long)]
    spawn: bool,
    /// Stream to a running viewer (default rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, num_args = 0..=1, default_missing_value = crate::report::rrd::DEFAULT_CONNECT_URL)]
    connect: Option<String>,
    /// Override a scenario key (repeatable): a dotted key and a TOML value
    /// (text that is not valid TOML is taken as a string), e.g.
    /// `--set vision.estimator=truth --set seed=7 --set start.heading_deg=-45`.
    /// Unknown keys and wrong types fail as they would in the file;
    /// summary.json lists the overrides.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
    set: Vec<Override>,
}

fn parse_override(s: &str) -> Result<Override, String> {
    Override::parse(s).map_err(|e| format!("{e:#}"))
}

/// Runs the command line; `Ok` carries the exit code.
pub fn run() -> Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Command::Run(a) => cmd_run(a),
        Command::Trials {
            dir,
            scenarios,
            no_rrd,
            set,
            matrix,
        } => cmd_trials(dir, &scenarios, no_rrd, &set, matrix),
        Command::Render {
            scenario,
            out,
            x_m,
            y_m,
            heading_deg,
            rgb,
        } => cmd_render(&scenario, &out, x_m, y_m, heading_deg, rgb),
        Command::Vision {
            images,
            json,
            overlay,
            stages,
            mask,
            min_confidence,
            grid,
            max_pixels,
        } => {
            let mut opts = VisionOpts::parse(mask.name(), min_confidence, &grid)?;
            opts.max_pixels = max_pixels;
            cmd_vision(&images, json, overlay.as_deref(), stages.as_deref(), &opts)
        }
        Command::Fuzzy { inputs, export } => cmd_fuzzy(inputs.as_deref(), export),
        Command::Study {
            dir,
            scenario,
            winding,
            crossed,
        } => {
            crate::report::study::run_study(
                &scenario,
                &winding,
                &crossed,
                &dir.unwrap_or_else(|| PathBuf::from("runs/study")),
            )?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench {
            json,
            scenario,
            reps,
        } => cmd_bench(&scenario, json, reps as usize),
        Command::Sweep(a) => cmd_sweep(a),
    }
}

#[cfg(test)]
mod tests {
    use super::error_text;

    /// An error whose message repeats its source's, as image's decoder
    /// errors do.
    #[derive(Debug)]
    struct Repeats(std::io::Error);
    impl std::fmt::Display for Repeats {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            writeln!(f, "Format error decoding Jpeg: {}", self.0)
        }
    }
    impl std::error::Error for Repeats {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.0)
        }
    }

    #[test]
    fn error_text_is_one_line_without_repeated_causes() {
        let io = std::io::Error::other("Not enough bytes, expected 3144 but found 62");
        let err =
            anyhow::Error::new(Repeats(io)).context("a.jpg: not a readable PNG or JPEG image");
        assert_eq!(
            error_text(&err),
            "a.jpg: not a readable PNG or JPEG image: Format error decoding Jpeg: \
             Not enough bytes, expected 3144 but found 62"
        );
        // Distinct causes all stay, in order.
        let err = anyhow::anyhow!("inner").context("middle").context("outer");
        assert_eq!(error_text(&err), "outer: middle: inner");
    }
}
