//! `sim`: the glue of the single-camera slope-estimation simulator.
//!
//! It ties the leaf crates (`worlds`, `vision`, `nav`) together, in rooms
//! whose dependencies point one way:
//!
//! ```text
//! cli → sweep → report → closed_loop → {render → model} → scenario
//!                  photo ──────────────────────────────→ (vision only)
//! ```
//!
//! - [`scenario`]: scenario and world files in, validated values out
//!   (schema, loading, `--set` overrides, heightmaps, input limits);
//! - [`model`]: the camera, the rover and its attitude sensor, the seeded
//!   noise streams and the parry ground truth;
//! - [`render`]: the ray-cast renderer, its parry peer and test fixtures;
//! - [`closed_loop`]: the closed loop itself (world → frame → estimates →
//!   controller → rover), its rows, sinks and observers;
//! - [`report`]: a run into an output folder (CSV, `summary.json`, PNG
//!   figures, Rerun recordings), the trial behaviours and the accuracy study;
//! - [`photo`]: photographs read at a capped resolution and estimated on;
//! - [`sweep`]: campaigns (grids and random sweeps, shards, merges);
//! - [`cli`]: the command line, one file per command; nothing imports it.
//!
//! Only this crate does file IO.

pub mod cli;
pub mod closed_loop;
pub mod model;
pub mod photo;
pub mod render;
pub mod report;
pub mod scenario;
pub mod sweep;
