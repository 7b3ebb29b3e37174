//! `firmware` and `calibration-map` stay `no_std`: a `no_std` static library with its own panic
//! handler links them; with std leaked in on purpose, the same build must fail.
use std::path::PathBuf;
use std::process::Command;

fn build_probe(features: &[&str]) -> (bool, String) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let manifest = root.join("no-std-probe").join("Cargo.toml");
    let target_dir = root.parent().unwrap().join("target").join("no-std-probe");
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cmd.arg("build")
        .arg("--quiet")
        .arg("--manifest-path")
        .arg(&manifest)
        .arg("--target-dir")
        .arg(&target_dir);
    if !features.is_empty() {
        cmd.arg("--features").arg(features.join(","));
    }
    let out = cmd.output().expect("run cargo");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn firmware_and_calibration_map_build_without_std() {
    let (ok, err) = build_probe(&[]);
    assert!(ok, "the no_std probe failed to build:\n{err}");
}

#[test]
fn the_probe_fails_when_std_leaks_in() {
    let (ok, err) = build_probe(&["leak-std"]);
    assert!(
        !ok,
        "the probe built with std in it: it cannot detect a leak"
    );
    assert!(
        err.contains("panic_impl") || err.contains("duplicate lang item"),
        "{err}"
    );
}
