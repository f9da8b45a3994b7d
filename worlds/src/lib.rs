//! worlds crate (being written).
