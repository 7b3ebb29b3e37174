//! `host-sim`: run shifts and scenarios in the loop, evaluate them, and report.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use host_sim::cli;

#[derive(Parser)]
#[command(
    name = "host-sim",
    about = "Model-in-the-loop shift calibration for a six-speed automatic"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one power-on upshift in the loop and evaluate it against Table 5.
    Shift {
        /// D1D2, D2D3, D3D4, D4D5 or D5D6.
        shift: String,
        /// Throttle, 0–100 %.
        #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
        throttle: f64,
        /// Values file (same format as `cargo xtask calib hex`) on top of the defaults.
        #[arg(long)]
        values: Option<PathBuf>,
        /// Controller task period (ms).
        #[arg(long, default_value_t = 1)]
        period_ms: u32,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
        /// Write a Fig. 15-style plot (SVG).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Write the trace as CSV.
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Run a scenario file and evaluate every shift in it.
    Run {
        scenario: PathBuf,
        #[arg(long)]
        values: Option<PathBuf>,
        #[arg(long)]
        json: bool,
        #[arg(long)]
        plot: Option<PathBuf>,
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Weights and consistency of an AHP judgment matrix.
    Ahp {
        /// TOML with `matrix = [[1, 1, 3, 5], …]` and optional `labels = [...]`.
        #[arg(long)]
        matrix: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// The gears: engaged elements, kinematic and simulated ratio.
    Gears {
        #[arg(long)]
        json: bool,
    },
}

fn main() -> ExitCode {
    let args = Cli::parse();
    let result = match args.command {
        Command::Shift {
            shift,
            throttle,
            values,
            period_ms,
            json,
            plot,
            csv,
        } => cli::shift(
            &shift,
            throttle,
            values.as_deref(),
            period_ms,
            json,
            plot.as_deref(),
            csv.as_deref(),
        ),
        Command::Run {
            scenario,
            values,
            json,
            plot,
            csv,
        } => cli::run(
            &scenario,
            values.as_deref(),
            json,
            plot.as_deref(),
            csv.as_deref(),
        ),
        Command::Ahp { matrix, json } => cli::ahp(Path::new(&matrix), json),
        Command::Gears { json } => cli::gears(json),
    };
    match result {
        Ok(text) => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
