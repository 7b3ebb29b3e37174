//! `cargo xtask long-runs`: the properties and fuzz targets run long, as a command (not in
//! every CI run): every proptest with `PROPTEST_CASES` cases (100 000 by default) in a release
//! build, then each fuzz target for a number of executions (10 M by default) on the nightly
//! toolchain with cargo-fuzz. Prints the figures: cases, executions, time, rate.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// The fuzz targets, in `fuzz/fuzz_targets/`.
pub const FUZZ_TARGETS: [&str; 6] = [
    "image_region",
    "hex_file",
    "values_file",
    "dcm_file",
    "scenario_file",
    "campaign_files",
];

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".into())
}

/// Runs every proptest of the workspace with `cases` cases each.
pub fn properties(root: &Path, cases: u64) -> Result<String, String> {
    let t = Instant::now();
    let out = Command::new(cargo())
        .current_dir(root)
        .env("PROPTEST_CASES", cases.to_string())
        .args(["test", "--release", "--workspace", "--quiet"])
        .output()
        .map_err(|e| format!("cargo: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    if !out.status.success() {
        return Err(format!(
            "the tests failed with PROPTEST_CASES={cases}:\n{text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let passed: u64 = text
        .lines()
        .filter_map(|l| l.strip_prefix("test result: ok. "))
        .filter_map(|l| l.split_whitespace().next()?.parse::<u64>().ok())
        .sum();
    Ok(format!(
        "properties: every proptest with {cases} cases, {passed} tests passed in {:.0} s\n",
        t.elapsed().as_secs_f64()
    ))
}

/// Runs one fuzz target for `runs` executions; returns its line of figures.
pub fn fuzz(root: &Path, target: &str, runs: u64) -> Result<String, String> {
    let dir = root.join("fuzz");
    let corpus = dir.join("corpus").join(target);
    std::fs::create_dir_all(&corpus).map_err(|e| format!("{}: {e}", corpus.display()))?;
    let t = Instant::now();
    let out = Command::new(cargo())
        .current_dir(&dir)
        .args(["+nightly", "fuzz", "run", "-O", target])
        .arg(&corpus)
        .arg(dir.join("seeds").join(target))
        .args(["--", &format!("-runs={runs}"), "-print_final_stats=1"])
        .output()
        .map_err(|e| format!("cargo +nightly fuzz: {e} (cargo install cargo-fuzz)"))?;
    let log = String::from_utf8_lossy(&out.stderr).into_owned();
    if !out.status.success() {
        let tail: Vec<&str> = log.lines().rev().take(30).collect();
        return Err(format!(
            "fuzz target {target} failed:\n{}",
            tail.into_iter().rev().collect::<Vec<_>>().join("\n")
        ));
    }
    let stat = |key: &str| {
        log.lines()
            .find_map(|l| l.strip_prefix(key)?.trim().parse::<u64>().ok())
    };
    let done = stat("stat::number_of_executed_units:").unwrap_or(0);
    let secs = t.elapsed().as_secs_f64();
    Ok(format!(
        "fuzz {target}: {done} executions in {secs:.0} s ({:.0}/s), no crash; corpus {} files\n",
        done as f64 / secs.max(1e-9),
        std::fs::read_dir(&corpus).map(|d| d.count()).unwrap_or(0)
    ))
}

/// The whole long run.
pub fn run(root: &Path, cases: u64, runs: u64, only: Option<&str>) -> Result<String, String> {
    let mut s = String::new();
    if only.is_none() || only == Some("properties") {
        s.push_str(&properties(root, cases)?);
    }
    for target in FUZZ_TARGETS {
        if only.is_none() || only == Some(target) {
            let line = fuzz(root, target, runs)?;
            print!("{line}");
            s.push_str(&line);
        }
    }
    Ok(s)
}
