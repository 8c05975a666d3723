//! Helpers shared by the CLI's integration tests: run the built binary and check its exit.
#![allow(dead_code)] // each test crate uses its own subset

use std::process::{Command, Output};

/// The `idtrack` binary built for these tests.
pub fn idtrack() -> Command {
    Command::new(env!("CARGO_BIN_EXE_idtrack"))
}

/// Asserts the command succeeded (printing its stdout and stderr when not) and hands the output
/// back, for tests that read either stream.
pub fn succeeded(out: Output, what: &str) -> Output {
    assert!(
        out.status.success(),
        "{what} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Asserts the command failed and returns its stderr, which the test then checks for the file or
/// field the error must name.
pub fn failed(out: Output) -> String {
    assert!(!out.status.success(), "expected a failure, it succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}
