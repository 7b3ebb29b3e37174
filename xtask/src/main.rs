//! `cargo xtask <command>`: see `cargo xtask --help`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use xtask::calib;

#[derive(Parser)]
#[command(
    name = "cargo xtask",
    about = "Calibration pipeline, target builds and benchmarks"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Calibration images, A2L and checks.
    #[command(subcommand)]
    Calib(Calib),
    /// The controller as a Cortex-M4F program.
    #[command(subcommand)]
    Firmware(Firmware),
    /// Processor in the loop: the controller on the Cortex-M4F (QEMU), on the flashed image,
    /// closed against the plant; compared with MIL.
    Pil(xtask::pil::Options),
    /// The long runs (not in every CI run): every proptest with 100 000 cases, each fuzz target
    /// for 10 M executions (nightly and cargo-fuzz); prints the figures.
    LongRuns {
        /// Cases per proptest.
        #[arg(long, default_value_t = 100_000)]
        cases: u64,
        /// Executions per fuzz target.
        #[arg(long, default_value_t = 10_000_000)]
        fuzz_runs: u64,
        /// Only "properties" or one fuzz target.
        #[arg(long)]
        only: Option<String>,
    },
    /// Speed figures of plant, loop and search (release build) and of one PIL shift, as
    /// key: value lines.
    Bench {
        /// Shorter measurements.
        #[arg(long)]
        quick: bool,
    },
}

#[derive(Subcommand)]
enum Firmware {
    /// Record a drive on the host and build the thumbv7em-none-eabihf program (plain and defmt).
    Build,
    /// Build, replay the drive under QEMU mps2-an386, and compare checksums with the host.
    Qemu,
}

#[derive(Subcommand)]
enum Calib {
    /// Build the Intel HEX image of the whole calibration region from a values file.
    Hex {
        /// Values file (TOML, `name = value`, only what differs from defaults).
        #[arg(long)]
        values: PathBuf,
        /// Output .hex (written atomically; untouched on error).
        #[arg(long)]
        out: PathBuf,
    },
    /// Write the ASAM MCD-2 MC (A2L 1.71) description of the region.
    A2l {
        #[arg(long)]
        out: PathBuf,
        /// Where the ECU answers XCP on UDP (the IF_DATA's address and port; default
        /// 127.0.0.1:5555).
        #[arg(long)]
        xcp: Option<std::net::SocketAddr>,
    },
    /// Write the calibration of a values file (TOML or DCM) as DCM (DAMOS format 2.0).
    Dcm {
        #[arg(long)]
        values: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Write the calibration of a values file (TOML or DCM) as ASAM CDF 2.0 (CDF-X).
    Cdfx {
        #[arg(long)]
        values: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Print an image's values as a values file.
    Read {
        hex: PathBuf,
        /// Only the parameters that differ from the defaults.
        #[arg(long)]
        changed: bool,
    },
    /// Run the firmware's validation on an image and say why it is refused.
    Verify { hex: PathBuf },
    /// List the parameters that differ between two images.
    Diff { a: PathBuf, b: PathBuf },
    /// Regenerate docs/calibration-parameters.md (or check it is current).
    Docs {
        #[arg(long)]
        check: bool,
    },
}

fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(PathBuf::from)
        .unwrap_or_default()
}

/// Runs the release build of `host-sim bench` (benchmarks in a debug build would mislead).
fn bench(quick: bool) -> Result<String, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = std::process::Command::new(cargo);
    cmd.current_dir(workspace_root()).args([
        "run",
        "--release",
        "--quiet",
        "-p",
        "host-sim",
        "--",
        "bench",
    ]);
    if quick {
        cmd.arg("--quick");
    }
    let out = cmd.output().map_err(|e| format!("cargo: {e}"))?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    let mut text = String::from_utf8_lossy(&out.stdout).into_owned();
    // One shift with the controller on the target (beside MIL's shift_ms above).
    match xtask::pil::bench_shift() {
        Ok(s) => text.push_str(&format!("pil_shift_s: {s:.2}\n")),
        Err(e) => text.push_str(&format!(
            "pil_shift_s: not measured ({})\n",
            e.lines().next().unwrap_or("")
        )),
    }
    Ok(text)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Calib(c) => match c {
            Calib::Hex { values, out } => calib::hex(&values, &out),
            Calib::A2l { out, xcp } => calib::a2l(&out, xcp),
            Calib::Dcm { values, out } => calib::dcm(&values, &out),
            Calib::Cdfx { values, out } => calib::cdfx(&values, &out),
            Calib::Read { hex, changed } => calib::read(&hex, changed),
            Calib::Verify { hex } => calib::verify(&hex),
            Calib::Diff { a, b } => calib::diff(&a, &b),
            Calib::Docs { check } => calib::docs(&workspace_root(), check),
        },
        Command::Bench { quick } => bench(quick),
        Command::Pil(o) => xtask::pil::pil(&o),
        Command::LongRuns {
            cases,
            fuzz_runs,
            only,
        } => xtask::long_runs::run(&workspace_root(), cases, fuzz_runs, only.as_deref()),
        Command::Firmware(f) => match f {
            Firmware::Build => xtask::firmware::build().map(|(_, _, msg)| msg),
            Firmware::Qemu => xtask::firmware::qemu_run(),
        },
    };
    match result {
        Ok(msg) => {
            println!("{}", msg.trim_end());
            ExitCode::SUCCESS
        }
        Err(msg) => {
            eprintln!("error: {msg}");
            ExitCode::FAILURE
        }
    }
}
