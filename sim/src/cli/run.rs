//! `sim run SCENARIO`: one scenario into an output folder (CSV rows,
//! `summary.json`, figures, a Rerun recording); prints the summary.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Result};

use crate::report::rrd::Sinks;
use crate::report::run_into;
use crate::scenario::load_with;

use super::RunArgs;

pub(super) fn cmd_run(a: RunArgs) -> Result<ExitCode> {
    // A recording only ever goes to a `.rrd` file: a mistyped `--rrd` must
    // not overwrite the scenario, its world or another output.
    if let Some(p) = a.rrd.as_ref().filter(|_| !a.no_rrd) {
        if p.is_dir() {
            bail!(
                "--rrd {}: is a directory; give the recording's file name, ending in `.rrd` (nothing was run or written)",
                p.display()
            );
        }
        if p.extension().and_then(|e| e.to_str()) != Some("rrd") {
            bail!(
                "--rrd {}: the recording's file name must end in `.rrd` (nothing was run or written)",
                p.display()
            );
        }
    }
    let (sc, world) = load_with(&a.scenario, &a.set)?;
    let dir = a
        .out
        .unwrap_or_else(|| PathBuf::from("runs").join(&sc.name));
    let sinks = Sinks {
        rrd: if a.no_rrd {
            None
        } else {
            Some(
                a.rrd
                    .unwrap_or_else(|| dir.join(crate::report::output::RECORDING)),
            )
        },
        spawn: a.spawn,
        connect: a.connect,
    };
    let (_res, summary) = run_into(&sc, &world, &dir, &sinks, crate::report::Show::Bar)?;
    outln!("{}", serde_json::to_string(&summary.to_json())?)?;
    eprintln!("outputs in {}", dir.display());
    Ok(ExitCode::SUCCESS)
}
