//! Bounds on what a command accepts, each with a message that names it: a typo of a few
//! digits must not become a run of days or an allocation that aborts the process.

use std::io::Read;
use std::path::Path;

/// Largest input file read (bytes): values, scenario, box and matrix files are kilobytes.
pub const MAX_INPUT_BYTES: u64 = 1 << 20;
/// Most points an optimiser may evaluate per upshift (≈ 15 min on two cores at 30 % throttle).
pub const MAX_BUDGET: usize = 100_000;
/// Most plant samples of a robustness study or a robust optimum.
pub const MAX_SAMPLES: usize = 10_000;
/// Most points of one sweep.
pub const MAX_SWEEP_POINTS: usize = 10_000;
/// Longest scenario (s): at a 1 ms step its log is ≈ 0.2 GB.
pub const MAX_DURATION_S: f64 = 600.0;
/// Most worker threads a command starts.
pub const MAX_THREADS: usize = 256;
/// Most driver events and faults in one scenario.
pub const MAX_EVENTS: usize = 10_000;

/// Largest plan, part or runs file (bytes): a million cases' records.
pub const MAX_CAMPAIGN_BYTES: u64 = 1 << 30;

/// Reads a text input, refusing one larger than [`MAX_INPUT_BYTES`] before reading it.
pub fn read_input(path: &Path) -> Result<String, String> {
    read_limited(path, MAX_INPUT_BYTES, "MAX_INPUT_BYTES")
}

/// Reads a plan, a shard's part or a runs file, up to [`MAX_CAMPAIGN_BYTES`].
pub fn read_campaign_file(path: &Path) -> Result<String, String> {
    read_limited(path, MAX_CAMPAIGN_BYTES, "MAX_CAMPAIGN_BYTES")
}

fn read_limited(path: &Path, max: u64, name: &str) -> Result<String, String> {
    let f = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut text = String::new();
    f.take(max + 1)
        .read_to_string(&mut text)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if text.len() as u64 > max {
        return Err(format!(
            "{}: larger than {max} bytes, the limit for an input file ({name}); nothing was read",
            path.display()
        ));
    }
    Ok(text)
}

/// Checks a count against its limit: `flag` names the option.
pub fn at_most(flag: &str, n: usize, max: usize, what: &str) -> Result<(), String> {
    if n > max {
        Err(format!(
            "{flag} {n}: at most {max} {what} (the limit keeps a run within hours and memory)"
        ))
    } else {
        Ok(())
    }
}
