//! Helpers shared by the CLI's integration tests: run the built binary and check its exit.
#![allow(dead_code)] // without the `face` feature the face tests, and some helpers, are left out

use std::path::{Path, PathBuf};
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

/// `idtrack export RUN --bag BAG --ros2-mcap MCAP`, asserted to succeed.
pub fn export(run: &std::path::Path, bag: &std::path::Path, mcap: &std::path::Path) -> Output {
    succeeded(
        idtrack()
            .arg("export")
            .arg(run)
            .arg("--bag")
            .arg(bag)
            .arg("--ros2-mcap")
            .arg(mcap)
            .output()
            .unwrap(),
        "idtrack export",
    )
}

/// Asserts the command failed and returns its stderr, which the test then checks for the file or
/// field the error must name.
pub fn failed(out: Output) -> String {
    assert!(!out.status.success(), "expected a failure, it succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The installed face `models` (`idtrack models install`, as scripts/test.sh does), or None after
/// a message, so the test skips; with `CI=true` a missing model fails instead.
#[cfg(feature = "face")]
pub fn face_models_or_skip(models: &[idtrack_face::models::ModelFile]) -> Option<()> {
    let store = idtrack_face::ModelStore::new(None);
    for m in models {
        if let Err(e) = store.require(m) {
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("face models missing in CI: {e:#}");
            }
            eprintln!("skipping: {e:#}");
            return None;
        }
    }
    Some(())
}

/// The Python of a test's peer from the environment variable `var` (which scripts/test.sh sets
/// to a venv it installs), checked by importing `module`; or None after a message, so the test
/// skips. With `CI=true` a missing peer fails instead.
pub fn peer_python(var: &str, module: &str, peer: &str) -> Option<PathBuf> {
    let why = match std::env::var_os(var) {
        None => format!("{var} is not set (scripts/test.sh installs the {peer} peer)"),
        Some(p) => {
            let ok = Command::new(&p)
                .args(["-c", &format!("import {module}")])
                .status()
                .is_ok_and(|s| s.success());
            if ok {
                return Some(p.into());
            }
            format!("{}: cannot import {module}", Path::new(&p).display())
        }
    };
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("the {peer} peer is missing in CI: {why}");
    }
    eprintln!("skipping the {peer} interop test: {why}");
    None
}
