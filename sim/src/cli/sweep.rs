//! `sim sweep SPEC.toml` and `sim sweep merge DIR`: a campaign run (all of
//! it, or one shard), listed, or merged into `results.csv`, `report.md` and
//! plots (the campaign machinery is [`crate::sweep`]'s).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};

use crate::sweep::{exec, merge, spec, table, Keep, Shard};

/// `sim sweep`: run a campaign, or merge one.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub(super) struct SweepArgs {
    #[command(subcommand)]
    action: Option<SweepAction>,
    /// Campaign spec (TOML; keys in docs/sweeps.md).
    #[arg(required = true)]
    spec: Option<PathBuf>,
    /// Campaign folder (default `runs/sweeps/<campaign name>`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Runs at a time on this machine (default: the number of cores).
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
    jobs: Option<u16>,
    /// Run only shard K of N, 1-based (with Slurm:
    /// --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT and --array=1-N).
    /// Without it the whole campaign runs and is merged at the end.
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    shard: Option<Shard>,
    /// Files kept per run: summary.json only, also path.csv and
    /// estimates.csv, or everything `sim run` writes.
    #[arg(long, value_enum, default_value = "summary")]
    keep: Keep,
    /// Also write a Rerun recording per run (off by default).
    #[arg(long)]
    rrd: bool,
    /// Print the plan (id, point, parameters, seed; one run per line) and
    /// exit without running or writing anything.
    #[arg(long)]
    list: bool,
}

#[derive(clap::Subcommand)]
enum SweepAction {
    /// Merge a campaign folder's runs into results.csv, report.md and plots/.
    Merge {
        /// Campaign folder.
        dir: PathBuf,
        /// Merge even when runs are missing (they appear as `missing`).
        #[arg(long)]
        partial: bool,
    },
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    Shard::parse(s).map_err(|e| format!("{e:#}"))
}

/// Runs `sim sweep`.
pub(super) fn cmd_sweep(a: SweepArgs) -> Result<ExitCode> {
    if let Some(SweepAction::Merge { dir, partial }) = a.action {
        let r = merge::merge(&dir, partial)?;
        eprintln!(
            "merged {} runs ({} completed, {} failed, {} missing) into {}",
            r.runs,
            r.done,
            r.failed,
            r.missing,
            dir.display()
        );
        if r.done == 0 && r.failed > 0 {
            eprintln!("error: every run that ran failed; the table holds only their errors");
            return Ok(ExitCode::from(1));
        }
        return Ok(ExitCode::SUCCESS);
    }
    let spec_path = a
        .spec
        .context("give a campaign spec (sim sweep SPEC.toml) or `sim sweep merge DIR`")?;
    let prep = exec::prepare(&spec_path)?;
    if a.list {
        let c = &prep.campaign;
        outln!(
            "id,point,{}seed",
            c.axes
                .iter()
                .map(|x| format!("{},", table::csv_field(&x.key)))
                .collect::<String>()
        )?;
        for (i, r) in c.runs.iter().enumerate() {
            if a.shard.is_none_or(|s| s.holds(i)) {
                let vals: String = r
                    .values
                    .iter()
                    .map(|v| {
                        format!(
                            "{},",
                            table::csv_field(&spec::display_value(&spec::parse_value(v)))
                        )
                    })
                    .collect();
                outln!("{},{},{vals}{}", r.id, r.point, r.seed)?;
            }
        }
        return Ok(ExitCode::SUCCESS);
    }
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("runs/sweeps").join(&prep.spec.name));
    let jobs = a
        .jobs
        .map(usize::from)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let opts = exec::Options {
        out: out.clone(),
        jobs,
        shard: a.shard.unwrap_or(Shard::ALL),
        keep: a.keep,
        rrd: a.rrd,
    };
    let r = exec::execute(&prep, &opts)?;
    eprintln!(
        "shard {}/{}: {} runs: {} already done, {} completed, {} failed{}; {:.1} s wall, runs {:.1} s in all (--jobs {jobs}){}",
        opts.shard.k,
        opts.shard.n,
        r.runs,
        r.skipped,
        r.completed,
        r.failed,
        if r.busy > 0 {
            format!(", {} left to another process", r.busy)
        } else {
            String::new()
        },
        r.wall_s,
        r.runs_wall_s,
        exec::peak_rss_mib().map(|m| format!(", peak RSS {m:.0} MiB")).unwrap_or_default()
    );
    if a.shard.is_none() {
        let m = merge::merge(&out, false)?;
        eprintln!(
            "merged {} runs into {} (results.csv, report.md, plots/)",
            m.runs,
            out.display()
        );
    } else {
        eprintln!(
            "when every shard is done: sim sweep merge {}",
            out.display()
        );
    }
    if r.completed == 0 && r.failed > 0 {
        eprintln!(
            "error: all {} runs of this shard failed (their errors are in {}/results.csv and the runs' folders)",
            r.failed,
            out.display()
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
