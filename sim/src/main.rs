//! The `sim` binary (being written).
fn main() {}
