//! vision crate (being written).
