//! Scenario and world files: TOML in, validated Rust values out.
//!
//! - [`schema`]: the parsed, typed scenario and its parameter tables;
//! - [`mod@load`]: reading scenario and world files, `--set` overrides, and the
//!   checks that name the file and the key;
//! - [`heightmap`]: 16-bit PNG heightmaps;
//! - [`limits`]: bounds on what a run may ask for (steps, speeds, sizes).
//!
//! This room depends on no other room of the crate: it reads and checks,
//! and runs nothing.

pub mod heightmap;
pub mod limits;
pub mod load;
pub mod schema;

pub use load::{check_overrides, load, load_scenario, load_scenario_with, load_with, load_world};
pub use schema::*;
