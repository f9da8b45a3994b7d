//! The accuracy study (issue 6): error of both slope estimators against
//! ground truth by slope magnitude, image row, heading relative to the
//! striations, roll-sensor noise and pixel noise. Being written.

use std::path::Path;

/// Runs the study from a base scenario into `dir`.
pub fn run_study(_scenario: &Path, _dir: &Path) -> anyhow::Result<()> {
    anyhow::bail!("sim study is not implemented yet")
}
