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

/// A number as an error message shows it: as written for ordinary sizes,
/// in scientific notation when huge or tiny (`1e308`, not 309 digits).
#[derive(Clone, Copy, Debug)]
pub struct Shown(pub f64);

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v != 0.0 && v.is_finite() && !(1e-4..1e7).contains(&v.abs()) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}
pub use schema::*;

impl Scenario {
    /// The files this scenario was read from: the scenario file, its world
    /// file and the world's heightmap image, if it has one. Outputs must not
    /// land on them.
    pub fn input_files(&self) -> Vec<std::path::PathBuf> {
        let mut inputs = vec![self.path.clone(), self.world_path.clone()];
        let heightmap = std::fs::read_to_string(&self.world_path)
            .ok()
            .and_then(|t| t.parse::<toml::Table>().ok())
            .and_then(|t| {
                t.get("heightmap")?.get("path")?.as_str().map(|p| {
                    self.world_path
                        .parent()
                        .unwrap_or(std::path::Path::new("."))
                        .join(p)
                })
            });
        inputs.extend(heightmap);
        inputs
    }
}
