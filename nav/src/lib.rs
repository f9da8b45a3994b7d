//! `nav`: the fuzzy-logic navigation controller of Williams & Howard (ICRA 2008,
//! Sec. V) on a small Mamdani engine, with its rule base as FLL data.
//!
//! Inputs: a [`SlopeGrid`] of terrain slopes in **degrees**, global frame
//! (after the roll correction), positive when the terrain rises to the RIGHT
//! of the view direction; row 0 is the top (far) row of the image grid.
//! Output: a [`Decision`] with a yaw-rate command in **deg/s**, positive =
//! turn LEFT (counter-clockwise, ENU), and the rules that fired.
//!
//! Pipeline: the `rows × cols` grid (both divisible by 4; the paper's 8×8)
//! is averaged into 4×4 blocks using only the cells that have an estimate;
//! the top (far) block row is dropped; the 12 blocks, far row first and left
//! to right, are the inputs `s_r{row}_c{col}` (row 0 = far … 2 = near, col 0 =
//! left … 3 = right). Each input has five terms (NegativeSteep,
//! NegativeSloped, Flat, PositiveSloped, PositiveSteep) that must form a
//! partition of unity. Seven rules come from `rules/paper.fll`; their mirrors
//! (columns swapped, slope signs flipped, turn flipped) are generated here,
//! giving 14. Inference: min AND, max OR, min implication, max aggregation,
//! centroid with fuzzylite's midpoint rule (resolution 1000 by default), and
//! the output variable's explicit `default` when nothing fires.
//!
//! **Mirror convention** (how `rules/paper.fll` marks the mapping: by names).
//! The mirror of a rule swaps columns (`s_r{R}_c{C}` → `s_r{R}_c{3−C}`),
//! flips slope signs (input term `Positive<X>` ↔ `Negative<X>`, `Flat` fixed)
//! and flips the turn (output term `<X>Left` ↔ `<X>Right`, `Straight` fixed).
//! Loading checks that the sets really are mirror images (`Positive<X>(x)`
//! equals `Negative<X>(−x)` bit for bit) and that the output range is
//! symmetric, and rejects a rule that is its own mirror or whose mirror is
//! already present (so the 14 rules are distinct). File rule `i` keeps index
//! `i`; its mirror is `i + 7`. With symmetric midpoint sampling in the
//! centroid (see [`engine`]) mirrored inputs give exactly the negated output.
//!
//! **The seven rules** (each turns left; the mirrors turn right): 1 hill on
//! the right seen far/mid → Left; 2 near right half gently rising → Left;
//! 3 steep rise close ahead on the right → HardLeft; 4 fall line: the near
//! row rises to the right across the left half too (on a hillside) →
//! HardLeft, downhill; 5 near edge: centre-left level or rising, right half
//! falling away → HardLeft; 6 hilltop apex: middle level, right column falls
//! away further out → Left; 7 near right half level → Straight.
//!
//! **Missing estimates.** A 4×4 block with no estimate in any of its cells is
//! a missing input (`None`). A missing input has membership 0 in every term:
//! it takes no part in inference — a rule that needs it (through AND) does
//! not fire, an OR simply ignores it. This is the safe choice: imputing Flat
//! would invent evidence of level ground, firing "go straight" rules that
//! dilute the warnings coming from the cells that do see a slope; with no
//! evidence the controller adds none. When no rule can fire at all (e.g. an
//! empty grid), the command is the explicit default, 0 deg/s (hold the
//! heading). fuzzylite has no notion of a missing input (a NaN input makes its
//! whole output NaN → default), so the fuzzylite check covers complete inputs
//! and, for lock-previous, frames on which every input is missing.
//!
//! **Blind frames** (`lock-previous: true` on the output variable, fuzzylite's
//! semantics). When no rule fires — every input a rule needs is missing, as
//! when the bands are seen end-on, the view is untextured or masked out —
//! the output holds its previous value instead of dropping to the default
//! 0 deg/s: a rover that was turning keeps turning through the blind
//! interval instead of locking onto whatever heading it went blind at. The
//! state this needs is one number, the previous output, kept by the caller
//! in a [`Memory`] ([`Controller::evaluate_with`]); [`Controller::evaluate`]
//! stays stateless (a fresh memory: the default).
//!
//! Does not do: any image processing, file IO, state between calls other
//! than the [`Memory`] the caller passes, or more than the FLL subset
//! described in [`fll`].
//! References: the paper; fuzzylite 8 (`pyfuzzylite`) for FLL and semantics.
//!
//! Modules: [`engine`] (terms, rule expressions, centroid) and [`fll`] (the
//! FLL parser and number format) are public; the controller itself is split
//! into `controller` (the type, inference, evaluation, coverage), `load`
//! (FLL to controller and back), `mirror` (the mirror convention), `sets`
//! (the five slope sets and the partition check) and `grid` (the slope grid
//! and its reduction to the 12 inputs). Everything is re-exported here.

pub mod engine;
pub mod fll;

mod controller;
mod grid;
mod load;
mod mirror;
mod sets;

pub use controller::{Controller, Decision, FiredRule, Memory, Rule};
pub use grid::{input_name, SlopeGrid};
pub use mirror::{mirror_input, mirror_input_term_name, mirror_output_term_name};
pub use sets::SlopeSetParams;

#[cfg(test)]
use grid::input_index;

/// The paper's rule base, in FLL: 7 rules, mirrors generated on load.
pub const PAPER_FLL: &str = include_str!("../rules/paper.fll");

/// Number of controller inputs (3 block rows × 4 block columns).
pub const N_INPUTS: usize = 12;
/// Block rows kept after dropping the far one.
pub const N_ROWS: usize = 3;
/// Block columns.
pub const N_COLS: usize = 4;

/// Errors from loading a controller or reducing a grid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NavError {
    /// FLL syntax or content error, with its 1-based line.
    #[error("FLL line {line}: {message}")]
    Parse {
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A well-formed FLL engine that this controller cannot use.
    #[error("invalid controller: {0}")]
    Invalid(String),
    /// Grid dimensions not positive multiples of 4, or wrong cell count.
    #[error("slope grid {rows}x{cols} with {len} cells: rows and cols must be positive multiples of 4 and len = rows*cols")]
    GridShape {
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
        /// Cells given.
        len: usize,
    },
    /// A present grid cell that is not finite.
    #[error("slope grid cell (row {row}, col {col}) is not finite: {value}")]
    NonFiniteSlope {
        /// Cell row.
        row: usize,
        /// Cell column.
        col: usize,
        /// The value found.
        value: f64,
    },
    /// Bad [`SlopeSetParams`].
    #[error("slope set breakpoints must be finite with 0 <= flat_full < sloped_full <= steep_start < steep_full, got {0:?}")]
    BadBreakpoints(SlopeSetParams),
}

/// A [`NavError::Invalid`] with `msg`.
pub(crate) fn invalid(msg: impl Into<String>) -> NavError {
    NavError::Invalid(msg.into())
}

#[cfg(test)]
mod tests;
