//! nav crate (being written).
