//! What the command-line tests share: the binary run in a scratch directory.
// Each test crate uses its own part of this.
#![allow(dead_code)]

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn host_sim(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run host-sim")
}

/// An empty directory of its own for a test.
pub fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

pub fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs a command that must succeed; its standard output.
pub fn ok(args: &[&str], d: &Path) -> String {
    let o = host_sim(args, d);
    assert!(o.status.success(), "{args:?}: {}", err(&o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Runs a command that must be refused (exit 1); its standard error.
pub fn refused(args: &[&str], d: &Path) -> String {
    let o = host_sim(args, d);
    assert_eq!(o.status.code(), Some(1), "{args:?} was not refused");
    err(&o)
}

/// [`ok`] of a command written as one line (words split at spaces).
pub fn ok_line(line: &str, d: &Path) -> String {
    ok(&line.split_whitespace().collect::<Vec<_>>(), d)
}

/// [`refused`] of a command written as one line.
pub fn refused_line(line: &str, d: &Path) -> String {
    refused(&line.split_whitespace().collect::<Vec<_>>(), d)
}
