//! Helpers shared by the integration tests: each test file declares `mod common;` and uses
//! what it needs.
#![allow(dead_code)]

use fibersph::case::{self, Case};
use std::path::PathBuf;
use std::process::{Command, Output};

/// The built-in case `name` with the `--set` overrides `set`.
pub fn builtin(name: &str, set: &[&str]) -> Case {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    case::parse(case::builtin(name).unwrap(), name, &set).unwrap()
}

/// `fibersph-<file>-<tag>-<pid>` in the temporary directory, removed if it was there (not
/// created): one per test and process, so that test binaries running side by side do not meet.
pub fn tmpdir(file: &str, tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fibersph-{file}-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The `fibersph` binary of this build, as a command to add arguments to.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fibersph"))
}

/// Runs `cmd` and asserts that it exits with success (its stderr in the message); its output.
pub fn succeeds(cmd: &mut Command) -> Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
