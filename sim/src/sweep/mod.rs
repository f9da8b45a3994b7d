//! Campaigns: grid and Monte-Carlo sweeps over a scenario's keys, sharded
//! for cluster job arrays, resumable, merged into one table, a report and
//! plots (`sim sweep SPEC.toml`, `sim sweep merge DIR`; `docs/sweeps.md`).
//!
//! [`spec`] reads the campaign file, [`plan`] expands it into runs with
//! stable ids and splits them into shards, [`scenario`] applies a run's
//! overrides to the base scenario (the `--set` machinery), [`exec`] runs a
//! shard through the same entry as `sim run`, [`campaign`] records the plan
//! in the campaign folder, [`table`] and [`merge`] turn the run folders into
//! `results.csv` and `report.md`, and [`plots`] draws the PNGs. A run's
//! results depend only on its scenario and seed, never on the shard, the
//! thread count or an interruption. The command line (`sim sweep`) is
//! `crate::cli`'s.

pub mod campaign;
pub mod exec;
pub mod merge;
pub mod plan;
pub mod plots;
pub mod scenario;
pub mod spec;
pub mod table;

pub use exec::Keep;
pub use plan::Shard;
