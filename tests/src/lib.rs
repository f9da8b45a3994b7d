//! End-to-end regression tests over whole `sim` runs live in `tests/tests/`;
//! this library only holds helpers they share (reading CSV and JSON outputs).
