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
        /// Write the trace as MDF4 (CANape, INCA, asammdf).
        #[arg(long)]
        mdf: Option<PathBuf>,
        /// Run it on plant sample N of `robust`'s and `adapt`'s draw (--samples, --seed)
        /// instead of the nominal unit.
        #[arg(long)]
        unit: Option<usize>,
        /// With --unit: the draw's size [default: 64].
        #[arg(long)]
        samples: Option<usize>,
        /// With --unit: the draw's seed [default: 1].
        #[arg(long)]
        seed: Option<u64>,
        /// Run it after this many learning shifts, each on a fresh start with the region the
        /// last wrote: the shift of `adapt`'s cycle K + 1 (0: unadapted).
        #[arg(long, default_value_t = 0)]
        adapted: usize,
        /// The sequence the wear is spread over (default: --adapted + 1, the traced shift its
        /// last; `adapt`'s --shifts to trace one of its middle shifts).
        #[arg(long)]
        shifts: Option<usize>,
        /// With --adapted or --shifts: wear over that sequence (%), friction down and fill
        /// volume up by this much [default: 5, as `adapt`'s].
        #[arg(long, allow_negative_numbers = true)]
        wear: Option<f64>,
    },
    /// Step-size convergence: the same shift at plant steps of 1, 0.5, 0.25 and 0.1 ms, every
    /// indicator against the finest.
    Converge {
        /// D1D2, D2D3, D3D4, D4D5 or D5D6.
        shift: String,
        #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
        throttle: f64,
        #[arg(long)]
        values: Option<PathBuf>,
        #[arg(long)]
        json: bool,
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
        /// Write the trace as MDF4 (CANape, INCA, asammdf).
        #[arg(long)]
        mdf: Option<PathBuf>,
        /// Start the controller on this adaptation image (Intel HEX; default: erased flash).
        #[arg(long)]
        adapt_in: Option<PathBuf>,
        /// Write the adaptation region after the drive cycle (Intel HEX).
        #[arg(long)]
        adapt_out: Option<PathBuf>,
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
    /// One-at-a-time sweep of a Table 2 parameter (paper §5).
    Sweep {
        #[command(flatten)]
        grid: SweepGrid,
        /// Tendency plot (SVG).
        #[arg(long)]
        plot: Option<PathBuf>,
        #[command(flatten)]
        common: CommonArgs,
    },
    /// Joint search over all eight Table 2 parameters, written as a values file.
    Optimize {
        #[arg(long)]
        shift: Option<String>,
        /// Every upshift at 15, 30 and 50 % throttle, into one values file.
        #[arg(long)]
        all: bool,
        #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
        throttle: f64,
        /// Points to evaluate per upshift (each costs one run per throttle/plant sample).
        #[arg(long, default_value_t = 400)]
        budget: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Optimise the worst case over plant samples instead of the nominal plant.
        #[arg(long)]
        robust: bool,
        /// Plant samples for --robust.
        #[arg(long, default_value_t = 8)]
        samples: usize,
        #[arg(long)]
        values: Option<PathBuf>,
        /// Search box: `NAME = [lo, hi]` per line, replacing Table 6's interval or adding a
        /// parameter (short names for every shift, full names for one).
        #[arg(long = "box")]
        box_file: Option<PathBuf>,
        /// Values file of the best calibration (accepted by `cargo xtask calib hex`).
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        common: CommonArgs,
    },
    /// One calibration over plant variation: worst case and share meeting every goal.
    Robust {
        #[arg(long)]
        shift: String,
        #[command(flatten)]
        pop: PopulationArgs,
        /// Judge each sample on its shift after this many learning shifts (0: unadapted).
        #[arg(long, default_value_t = 0)]
        adapted: usize,
        /// With --adapted: learn at this throttle (%), judged at --throttle (on the offsets of
        /// --throttle's load cell: in another cell, nothing learned reaches it).
        #[arg(long, allow_negative_numbers = true)]
        learned_at: Option<f64>,
        #[command(flatten)]
        common: CommonArgs,
    },
    /// What adaptation could reach: per plant sample, a calibration of its own (the joint
    /// search on that sample alone, the on-coming's torque gain and kiss pressure among the
    /// knobs within the adaptation's limits); the share of samples it brings to the goals.
    Ceiling {
        #[arg(long)]
        shift: String,
        #[command(flatten)]
        pop: PopulationArgs,
        /// Points to evaluate per sample.
        #[arg(long, default_value_t = 300)]
        budget: usize,
        /// Search box: `NAME = [lo, hi]` per line, replacing Table 6's interval or adding a
        /// parameter (short names for every shift, full names for one).
        #[arg(long = "box")]
        box_file: Option<PathBuf>,
        #[command(flatten)]
        common: CommonArgs,
    },
    /// Adaptation over a population: per plant sample, one upshift per drive cycle with the
    /// learned offsets carried over; the share meeting every goal by shift.
    Adapt {
        #[arg(long)]
        shift: String,
        #[command(flatten)]
        pop: PopulationArgs,
        /// Drive cycles (one upshift each) per sample.
        #[arg(long, default_value_t = 20)]
        shifts: usize,
        /// Wear over the sequence (%): friction down and fill volume up by this much.
        #[arg(long, default_value_t = 5.0, allow_negative_numbers = true)]
        wear: f64,
        /// Judge each shift at this throttle (%) instead, on the offsets learned so far (a
        /// shift that writes nothing back).
        #[arg(long, allow_negative_numbers = true)]
        judged_at: Option<f64>,
        /// Each drive cycle drives the upshift at this throttle (%) too, first, and learns
        /// from it: a unit driven at two loads (its indicators are --throttle's).
        #[arg(long, allow_negative_numbers = true)]
        also_at: Option<f64>,
        /// Convergence plot (SVG): goals met and indicators against shift number.
        #[arg(long)]
        plot: Option<PathBuf>,
        #[command(flatten)]
        common: CommonArgs,
    },
    /// Adaptation of every power-on upshift at each throttle (`adapt` per cell), one table: the
    /// share meeting Table 5 by shift, units worse than at shift 1 and than the same shift
    /// unadapted, offsets settled; and the targets read off it
    AdaptTable {
        // Each cell forces one upshift at one of the throttles.
        #[command(flatten)]
        throttles: ThrottlesArg,
        #[command(flatten)]
        units: UnitsArgs,
        /// Drive cycles (one upshift each) per sample.
        #[arg(long, default_value_t = 20)]
        shifts: usize,
        /// Wear over the sequence (%): friction down and fill volume up by this much.
        #[arg(long, default_value_t = 5.0, allow_negative_numbers = true)]
        wear: f64,
        /// The shift at which each cell's share is held against the target (95 %).
        #[arg(long, default_value_t = 10)]
        at: usize,
        #[command(flatten)]
        common: CommonArgs,
    },
    /// Adaptation in whole drives: per plant sample, drives NP→D and up through D6 on the
    /// schedule at one throttle, every power-on upshift teaching, the region carried from drive
    /// to drive; per upshift, the share meeting every goal by drive
    AdaptDrive {
        #[command(flatten)]
        pop: PopulationArgs,
        /// Drives per sample.
        #[arg(long, default_value_t = 10)]
        cycles: usize,
        /// Wear over the sequence (%): friction down and fill volume up by this much.
        #[arg(long, default_value_t = 5.0, allow_negative_numbers = true)]
        wear: f64,
        #[command(flatten)]
        common: CommonArgs,
    },
    /// Write a campaign as a plan of independent cases (to run in shards with `exec`).
    Plan {
        #[command(subcommand)]
        kind: PlanKind,
    },
    /// Run exactly the cases of one shard of a plan (K of N, 1-based).
    Exec {
        plan: PathBuf,
        #[arg(long)]
        shard: String,
        /// The part's file (default: beside the plan, PLAN.part-K-of-N.jsonl).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (0: every core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Merge the parts of a plan into its runs file: every case exactly once.
    Merge {
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
        /// Also write the best record's values file (needs --plan: its base calibration).
        #[arg(long, requires = "plan")]
        best: Option<PathBuf>,
        #[arg(long)]
        plan: Option<PathBuf>,
    },
    /// One self-contained HTML page of a campaign from its runs files: tendencies and refined
    /// intervals (sweeps), the optimum against Table 5 and its sensitivity (optimize), the
    /// robustness distribution (robust).
    Report {
        /// Runs files (JSON Lines) written by sweep, optimize or robust (`--runs`).
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
    /// The MIL loop as a virtual ECU over XCP on Ethernet (UDP): a calibration tool reads and
    /// changes the working page while it runs.
    Serve {
        /// Address to serve on (e.g. 127.0.0.1:5555; port 0: any free port).
        #[arg(long, default_value = "127.0.0.1:5555")]
        xcp: std::net::SocketAddr,
        #[arg(long)]
        values: Option<PathBuf>,
        /// Scenario to run (default: the built-in D2D3 upshift at 30 %).
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Simulated seconds per second (1: real time; 0: as fast as possible).
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Keep serving this long (s) after the scenario has ended.
        #[arg(long, default_value_t = 0.0)]
        linger: f64,
    },
    /// The fault matrix: every injected fault in D2D3, D4D5, a kickdown and a coast-down at
    /// 15 and 50 % throttle, with the safety figures from the plant.
    Faults {
        #[arg(long)]
        json: bool,
        /// Worker threads (0: every core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
    /// Speed figures (key: value lines).
    Bench {
        /// Shorter measurements (for CI smoke runs).
        #[arg(long)]
        quick: bool,
    },
}

/// What a sweep sweeps: one parameter of one upshift over an interval.
#[derive(clap::Args, Debug)]
struct SweepGrid {
    #[arg(long)]
    shift: String,
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    throttle: f64,
    /// FP, FT, KP, KT, DP5, DP6, DP8, T5, or a full name.
    #[arg(long)]
    param: String,
    /// Interval and step (defaults: Table 6 and the paper's steps).
    #[arg(long, allow_negative_numbers = true)]
    from: Option<f64>,
    #[arg(long, allow_negative_numbers = true)]
    to: Option<f64>,
    #[arg(long, allow_negative_numbers = true)]
    step: Option<f64>,
    #[arg(long)]
    values: Option<PathBuf>,
}

impl SweepGrid {
    fn spec(&self) -> host_sim::cli_search::SweepSpec<'_> {
        host_sim::cli_search::SweepSpec {
            shift: &self.shift,
            throttle: self.throttle,
            param: &self.param,
            from: self.from,
            to: self.to,
            step: self.step,
            values: self.values.as_deref(),
        }
    }
}

/// The campaigns a plan can hold.
#[derive(Subcommand, Debug)]
enum PlanKind {
    /// A one-at-a-time sweep's grid (as `sweep`, without its refinement).
    Sweep {
        #[command(flatten)]
        grid: SweepGrid,
        #[arg(long)]
        out: PathBuf,
    },
    /// Independent optimiser starts (seeds SEED, SEED+1, …), a case each: the multi-start
    /// search; the best is taken at the merge (`merge --best`).
    Optimize {
        #[command(flatten)]
        search: PlanBox,
        /// Evaluations per start.
        #[arg(long, default_value_t = 400)]
        budget: usize,
        #[arg(long, default_value_t = 8)]
        starts: usize,
    },
    /// A space-filling design (Latin hypercube over Table 6's box, or --box), a point per
    /// case: the design `optimize --seed` starts from; the merged runs give the sensitivity.
    Design {
        #[command(flatten)]
        search: PlanBox,
        #[arg(long, default_value_t = 200)]
        points: usize,
    },
    /// The whole campaign: every power-on upshift at every throttle — its design (the same
    /// points at each throttle), its plant variants and, with --sweeps, the paper's sweeps.
    All {
        #[command(flatten)]
        throttles: ThrottlesArg,
        /// Design points per upshift (0: no design).
        #[arg(long, default_value_t = 200)]
        points: usize,
        /// Plant variants per upshift and throttle (0: none).
        #[arg(long, default_value_t = 64)]
        samples: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Also every Table 2 parameter's one-at-a-time sweep (Table 6's intervals and steps).
        #[arg(long)]
        sweeps: bool,
        #[arg(long)]
        values: Option<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
    /// The plant variants of `robust`, one case each.
    Robust {
        #[arg(long)]
        shift: String,
        #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
        throttle: f64,
        #[arg(long, default_value_t = 64)]
        samples: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long)]
        values: Option<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
}

/// What a plan of optimiser starts or of a design searches.
#[derive(clap::Args, Debug)]
struct PlanBox {
    #[arg(long)]
    shift: String,
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    throttle: f64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Search box (as `optimize --box`).
    #[arg(long = "box")]
    box_file: Option<PathBuf>,
    #[arg(long)]
    values: Option<PathBuf>,
    #[arg(long)]
    out: PathBuf,
}

impl PlanBox {
    fn spec(&self) -> host_sim::cli_search::BoxPlan<'_> {
        host_sim::cli_search::BoxPlan {
            shift: &self.shift,
            throttle: self.throttle,
            seed: self.seed,
            box_file: self.box_file.as_deref(),
            values: self.values.as_deref(),
            out: &self.out,
        }
    }
}

/// The plant population of `robust`, `adapt` and `adapt-drive`: a throttle and its units.
#[derive(clap::Args)]
struct PopulationArgs {
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    throttle: f64,
    #[command(flatten)]
    units: UnitsArgs,
}

/// The units of a population: the base calibration, how many plant samples, their seed.
#[derive(clap::Args, Debug)]
struct UnitsArgs {
    #[arg(long)]
    values: Option<PathBuf>,
    #[arg(long, default_value_t = 64)]
    samples: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

impl PopulationArgs {
    fn population(&self) -> host_sim::cli_search::Population<'_> {
        host_sim::cli_search::Population {
            throttle: self.throttle,
            values: self.units.values.as_deref(),
            samples: self.units.samples,
            seed: self.units.seed,
        }
    }
}

/// `--throttles` (%), comma-separated; checked by the command (range, none twice).
#[derive(clap::Args, Debug)]
struct ThrottlesArg {
    /// Throttles (%), comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "15,30,50",
        allow_negative_numbers = true
    )]
    throttles: Vec<f64>,
}

#[derive(clap::Args)]
struct CommonArgs {
    /// Worker threads (0: every core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    #[arg(long)]
    json: bool,
    /// Where every run is saved as JSON Lines (default: runs/<command>-….jsonl).
    #[arg(long)]
    runs: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

impl CommonArgs {
    fn common(&self) -> host_sim::cli_search::Common {
        host_sim::cli_search::Common {
            threads: self.threads,
            json: self.json,
            runs: self.runs.clone(),
            progress: !self.quiet,
        }
    }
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
            mdf,
            unit,
            samples,
            seed,
            adapted,
            shifts,
            wear,
        } => {
            let files = cli::TraceFiles {
                plot: plot.as_deref(),
                csv: csv.as_deref(),
                mdf: mdf.as_deref(),
            };
            let w = host_sim::cli_search::UnitShift {
                unit,
                samples,
                seed,
                adapted,
                shifts,
                wear_pct: wear,
            };
            if !w.asked() {
                cli::shift(&shift, throttle, values.as_deref(), period_ms, json, files)
            } else if period_ms != 1 {
                Err(format!(
                    "--period-ms {period_ms}: must be 1 with --unit, --adapted or --shifts (a unit's learning shifts run at the 1 ms task, as `adapt`'s)"
                ))
            } else {
                host_sim::cli_search::unit_shift(
                    &shift,
                    throttle,
                    values.as_deref(),
                    json,
                    files,
                    w,
                )
            }
        }
        Command::Converge {
            shift,
            throttle,
            values,
            json,
        } => cli::converge(&shift, throttle, values.as_deref(), json),
        Command::Run {
            scenario,
            values,
            json,
            plot,
            csv,
            mdf,
            adapt_in,
            adapt_out,
        } => cli::run(
            &scenario,
            values.as_deref(),
            json,
            cli::TraceFiles {
                plot: plot.as_deref(),
                csv: csv.as_deref(),
                mdf: mdf.as_deref(),
            },
            adapt_in.as_deref(),
            adapt_out.as_deref(),
        ),
        Command::Ahp { matrix, json } => cli::ahp(Path::new(&matrix), json),
        Command::Gears { json } => cli::gears(json),
        Command::Sweep { grid, plot, common } => {
            host_sim::cli_search::sweep_cmd(&grid.spec(), plot.as_deref(), &common.common())
        }
        Command::Optimize {
            shift,
            all,
            throttle,
            budget,
            seed,
            robust,
            samples,
            values,
            box_file,
            out,
            common,
        } => host_sim::cli_search::optimize_cmd(
            shift.as_deref(),
            all,
            throttle,
            budget,
            seed,
            robust,
            samples,
            values.as_deref(),
            box_file.as_deref(),
            out.as_deref(),
            &common.common(),
        ),
        Command::Robust {
            shift,
            pop,
            adapted,
            learned_at,
            common,
        } => host_sim::cli_search::robust_cmd(
            &shift,
            &pop.population(),
            adapted,
            learned_at,
            &common.common(),
        ),
        Command::Ceiling {
            shift,
            pop,
            budget,
            box_file,
            common,
        } => host_sim::cli_search::ceiling_cmd(
            &shift,
            &pop.population(),
            budget,
            box_file.as_deref(),
            &common.common(),
        ),
        Command::Adapt {
            shift,
            pop,
            shifts,
            wear,
            judged_at,
            also_at,
            plot,
            common,
        } => host_sim::cli_search::adapt_cmd(
            &shift,
            &pop.population(),
            shifts,
            wear,
            judged_at,
            also_at,
            plot.as_deref(),
            &common.common(),
        ),
        Command::AdaptTable {
            throttles,
            units,
            shifts,
            wear,
            at,
            common,
        } => host_sim::cli_search::adapt_table_cmd(
            &host_sim::cli_search::AdaptTable {
                throttles: &throttles.throttles,
                values: units.values.as_deref(),
                samples: units.samples,
                seed: units.seed,
                shifts,
                wear_pct: wear,
                at_shift: at,
            },
            &common.common(),
        ),
        Command::AdaptDrive {
            pop,
            cycles,
            wear,
            common,
        } => {
            host_sim::cli_search::adapt_drive_cmd(&pop.population(), cycles, wear, &common.common())
        }
        Command::Faults { json, threads } => cli::faults(json, threads),
        Command::Serve {
            xcp,
            values,
            scenario,
            speed,
            linger,
        } => cli::serve(xcp, values.as_deref(), scenario.as_deref(), speed, linger),
        Command::Report { runs, out } => cli::report(&runs, &out),
        Command::Plan { kind } => match kind {
            PlanKind::Sweep { grid, out } => host_sim::cli_search::plan_sweep(&grid.spec(), &out),
            PlanKind::Optimize {
                search,
                budget,
                starts,
            } => host_sim::cli_search::plan_optimize(&search.spec(), budget, starts),
            PlanKind::Design { search, points } => {
                host_sim::cli_search::plan_design(&search.spec(), points)
            }
            PlanKind::All {
                throttles,
                points,
                samples,
                seed,
                sweeps,
                values,
                out,
            } => host_sim::cli_search::plan_all(
                &host_sim::plan::AllSpec {
                    throttles: throttles.throttles,
                    points,
                    samples,
                    seed,
                    sweeps,
                },
                values.as_deref(),
                &out,
            ),
            PlanKind::Robust {
                shift,
                throttle,
                samples,
                seed,
                values,
                out,
            } => host_sim::cli_search::plan_robust(
                &shift,
                throttle,
                samples,
                seed,
                values.as_deref(),
                &out,
            ),
        },
        Command::Exec {
            plan,
            shard,
            out,
            threads,
            quiet,
        } => host_sim::cli_search::exec(
            &plan,
            &shard,
            out.as_deref(),
            &host_sim::cli_search::Common {
                threads,
                json: false,
                runs: None,
                progress: !quiet,
            },
        ),
        Command::Merge {
            parts,
            out,
            best,
            plan,
        } => host_sim::cli_search::merge(
            &parts,
            &out,
            best.as_deref().zip(plan.as_deref()).map(|(b, p)| (p, b)),
        ),
        Command::Bench { quick } => host_sim::bench::report(quick),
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
