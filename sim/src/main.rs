//! The `sim` binary: parse the command line, run it, print the error chain.
//!
//! All the work is in [`sim::cli`]; this file only maps errors to a message
//! on stderr and a non-zero exit code (as ripgrep's `main.rs` does).

use std::process::ExitCode;

fn main() -> ExitCode {
    match sim::cli::run() {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {}", sim::cli::error_text(&err));
            ExitCode::from(2)
        }
    }
}
