//! A campaign run's scenario: the base scenario file with the run's
//! overrides, through the same machinery as `sim run --set KEY=VALUE`.
//!
//! [`check`] asks only whether the keys exist and the values have the right
//! types (the scenario's deserialisation); a failure there is a mistake in
//! the spec and stops the campaign before anything is written. [`load`] also
//! runs every check of a scenario file (ranges, start pose inside the world,
//! the world file); a failure there belongs to one run and is recorded as
//! that run's error.

use std::path::Path;

use anyhow::Result;

use crate::scenario::{Override, Scenario};

/// The overrides as `--set` values.
fn to_overrides(overrides: &[(String, toml::Value)]) -> Vec<Override> {
    overrides
        .iter()
        .map(|(k, v)| Override {
            key: k.clone(),
            value: v.clone(),
        })
        .collect()
}

/// Fails when an override names an unknown key or has the wrong type.
pub fn check(base: &Path, overrides: &[(String, toml::Value)]) -> Result<()> {
    crate::scenario::check_overrides(base, &to_overrides(overrides))
}

/// The fully validated scenario of a run.
pub fn load(base: &Path, overrides: &[(String, toml::Value)]) -> Result<Scenario> {
    crate::scenario::load_scenario_with(base, &to_overrides(overrides))
}
